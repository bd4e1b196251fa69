//! Whether a run's files may go to the workshop, said once for every file.
//!
//! A run that misses a tolerance, or leaves a part unfit to cut, still writes every file, and
//! each file a shop may open on its own is marked where its reader sees it, without breaking
//! its format: a first column `status` in every CSV (the header stays the first row), a layer
//! of its own with the warning in every DXF, `asset.extras` and the root node's name in the
//! glTF, a comment in OBJ and G-code files, a comment and a text field in NC1 files, and a
//! file named [`FILE_NAME`] in the output folder. A run that passes carries none of these.
//! The words are defined here, and every route and writer takes them from here.
//!
//! User text that goes into a file header (the job name) passes through [`header_text`]
//! first, so that no header line can be broken by it.

use crate::report::Report;

/// The warning, as every file writes it.
pub const NOT_FOR_FABRICATION: &str = "NOT FOR FABRICATION";

/// The warning as one word (no spaces): the DXF layer, the NC1 text field, the folder's file.
pub const TOKEN: &str = "NOT-FOR-FABRICATION";

/// Why, and where to look.
pub const REASON: &str = "the run missed a check, see report.html";

/// The warning with its reason, as one line (comments in OBJ, G-code and NC1 files).
pub const WARNING: &str = "NOT FOR FABRICATION: the run missed a check, see report.html";

/// The file written into the output folder of a run that is not for fabrication.
pub const FILE_NAME: &str = TOKEN;

/// The DXF layer of the warning and its colour: ACI 30 (orange), a colour no cutting or
/// marking convention of the drawings uses, so a CAM program that maps colours to
/// operations does not cut it.
pub const DXF_LAYER: (&str, u8) = (TOKEN, 30);

/// The first column of a marked CSV file.
pub const CSV_COLUMN: &str = "status";

/// The status line of a text file's header comment in a run that passes.
pub const FOR_FABRICATION: &str = "for fabrication";

/// Longest user text (characters) written into a header line; longer text is cut and ends
/// with `...`.
pub const MAX_HEADER_CHARS: usize = 120;

/// A run's verdict as the files carry it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marking {
    /// Every check passed: files carry no mark.
    #[default]
    ForFabrication,
    /// A tolerance was missed or a part is unfit to cut: every file is marked.
    NotForFabrication,
}

impl Marking {
    /// The marking of a run whose report says `for_fabrication`.
    pub fn of(for_fabrication: bool) -> Marking {
        if for_fabrication {
            Marking::ForFabrication
        } else {
            Marking::NotForFabrication
        }
    }

    /// True when the files may be used for fabrication (and carry no mark).
    pub fn for_fabrication(self) -> bool {
        self == Marking::ForFabrication
    }

    /// The status line of a text file's header comment.
    pub fn status_line(self) -> &'static str {
        match self {
            Marking::ForFabrication => FOR_FABRICATION,
            Marking::NotForFabrication => WARNING,
        }
    }

    /// A CSV file (header row first) with, when not for fabrication, a first column
    /// [`CSV_COLUMN`] that says [`NOT_FOR_FABRICATION`] in every row: the header stays the
    /// first row, every row keeps its cells, and a reader that selects columns by name reads
    /// the file as before. Records are found by their line ends outside quoted fields, so the
    /// cells are kept byte for byte.
    pub fn csv(self, csv: Vec<u8>) -> Vec<u8> {
        if self.for_fabrication() || csv.is_empty() {
            return csv;
        }
        let rows = csv.iter().filter(|&&b| b == b'\n').count() + 1;
        let mut out = Vec::with_capacity(csv.len() + rows * (NOT_FOR_FABRICATION.len() + 1));
        let (mut quoted, mut start) = (false, true);
        for (k, &b) in csv.iter().enumerate() {
            if start {
                out.extend_from_slice(if k == 0 {
                    CSV_COLUMN.as_bytes()
                } else {
                    NOT_FOR_FABRICATION.as_bytes()
                });
                out.push(b',');
                start = false;
            }
            out.push(b);
            match b {
                b'"' => quoted = !quoted,
                b'\n' if !quoted => start = k + 1 < csv.len(),
                _ => {}
            }
        }
        out
    }

    /// A G-code program with, when not for fabrication, the warning as its first line (a
    /// comment: no move changes).
    pub fn gcode(self, program: String) -> String {
        if self.for_fabrication() {
            return program;
        }
        format!("({WARNING})\n{program}")
    }

    /// The file [`FILE_NAME`] of a folder that is not for fabrication: the warning, the
    /// figures that missed their tolerance and the report's warnings. `None` for a run that
    /// passed.
    pub fn folder_file(self, report: &Report) -> Option<(String, Vec<u8>)> {
        if self.for_fabrication() {
            return None;
        }
        let mut text = format!(
            "{NOT_FOR_FABRICATION}\n\nThe files in this folder come from a run that missed a check: \
             do not cut, drill or build from them. report.html and report.json say what missed \
             and what to do.\n"
        );
        if !report.misses.is_empty() {
            text.push_str("\nMissed:\n");
            for m in &report.misses {
                text.push_str(&format!(
                    "- {} {} = {:.4e} (tolerance {:e})\n",
                    m.statistic, m.figure, m.value, m.tolerance
                ));
            }
        }
        if !report.warnings.is_empty() {
            text.push_str("\nWarnings:\n");
            for w in &report.warnings {
                text.push_str(&format!("- {}\n", header_text(w, usize::MAX)));
            }
        }
        Some((FILE_NAME.to_string(), text.into_bytes()))
    }
}

/// The header lines of a text output (OBJ comments): the program, its version and the job
/// name made safe for one line ([`header_text`]), then the status line.
pub fn file_header(job: &str, marking: Marking) -> Vec<String> {
    vec![
        format!(
            "panelize {} job {}",
            env!("CARGO_PKG_VERSION"),
            job_line(job)
        ),
        marking.status_line().to_string(),
    ]
}

/// The job name as one line of at most [`MAX_HEADER_CHARS`] characters ([`header_text`]):
/// in file headers, the report page's title and the terminal summary, where a line break or
/// an escape sequence in the name would start a statement or rewrite the screen.
pub fn job_line(job: &str) -> String {
    header_text(job, MAX_HEADER_CHARS)
}

/// A user's text as it may appear inside one line of a file header: every control character
/// (line breaks, tabs, escapes), line and paragraph separator, byte order mark and
/// bidirectional control becomes a space, runs of spaces become one, the ends are trimmed,
/// and text longer than `max_chars` characters is cut to that length ending with `...`.
/// Other characters, `#` included, are kept: every format that takes such a line writes it
/// where they are plain text (a comment to the line end, a quoted CSV cell).
pub fn header_text(text: &str, max_chars: usize) -> String {
    let unsafe_char = |c: char| {
        c.is_control()
            || matches!(
                c,
                '\u{2028}' | '\u{2029}' | '\u{feff}' | '\u{200e}' | '\u{200f}'
                    | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}'
            )
    };
    let mut out = String::with_capacity(text.len().min(max_chars.saturating_mul(4)));
    let mut space = false;
    for c in text.chars() {
        if unsafe_char(c) || c.is_whitespace() {
            space = !out.is_empty();
        } else {
            if space {
                out.push(' ');
                space = false;
            }
            out.push(c);
        }
    }
    if out.chars().count() > max_chars {
        let keep = max_chars.saturating_sub(3);
        out = out
            .chars()
            .take(keep)
            .collect::<String>()
            .trim_end()
            .to_string();
        out.push_str("...");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_warning() {
        assert_eq!(WARNING, format!("{NOT_FOR_FABRICATION}: {REASON}"));
        assert_eq!(TOKEN, NOT_FOR_FABRICATION.replace(' ', "-"));
        assert_eq!(DXF_LAYER.0, TOKEN);
    }

    #[test]
    fn csv_gets_a_status_column_and_keeps_its_cells() {
        let csv = b"id,note,x_mm\nP-0,\"two\nlines, \"\"quoted\"\"\",1.5\r\nP-1,,2\n".to_vec();
        assert_eq!(Marking::ForFabrication.csv(csv.clone()), csv);
        let marked = Marking::NotForFabrication.csv(csv.clone());
        let mut r = ::csv::ReaderBuilder::new().from_reader(marked.as_slice());
        assert_eq!(
            r.headers().unwrap().iter().collect::<Vec<_>>(),
            ["status", "id", "note", "x_mm"]
        );
        let rows: Vec<::csv::StringRecord> = r.records().map(|r| r.unwrap()).collect();
        assert_eq!(rows.len(), 2);
        assert_eq!(&rows[0][0], NOT_FOR_FABRICATION);
        assert_eq!(&rows[0][2], "two\nlines, \"quoted\"");
        assert_eq!(
            rows[1].iter().collect::<Vec<_>>(),
            ["NOT FOR FABRICATION", "P-1", "", "2"]
        );
        assert!(marked.ends_with(b"P-1,,2\n"));
        // Without a final line end, the last row is marked once.
        let marked = Marking::NotForFabrication.csv(b"a\n1".to_vec());
        assert_eq!(marked, b"status,a\nNOT FOR FABRICATION,1");
    }

    #[test]
    fn header_text_is_one_safe_line() {
        assert_eq!(header_text("roof\nb\r\nc\td", 120), "roof b c d");
        assert_eq!(
            header_text("  a \u{1b}[31m #1 \u{2028} x\u{202e}y ", 120),
            "a [31m #1 x y"
        );
        let long = "x".repeat(500);
        let cut = header_text(&long, MAX_HEADER_CHARS);
        assert_eq!(cut.chars().count(), MAX_HEADER_CHARS);
        assert!(cut.ends_with("..."));
        assert_eq!(header_text("\n\n", 10), "");
        assert_eq!(header_text("ÉÉÉÉÉ", 4), "É...");
        let h = file_header("a\nb", Marking::NotForFabrication);
        assert!(h.iter().all(|l| !l.contains('\n')));
        assert_eq!(h[1], WARNING);
    }
}
