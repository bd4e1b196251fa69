//! The NC1 files of a run read the way published DSTV readers read them.
//!
//! The layout facts below are those of two published, MIT-licensed readers of the DSTV
//! format and of the sample files they test against: DSTV.Net (github.com/Baseflow/DSTV.Net,
//! `HeaderReader`, `BodyReader`, `DstvNumeration`, `LocatedElement`) and the `dstv` crate
//! (github.com/tluijken/dstv, `header.rs`, `numeration.rs`, sample
//! `tests/data/0008-SE0004.nc1`). No code or file of theirs is copied; the facts are encoded
//! here as a reader of our own:
//!
//! - the file starts with a line `ST`; lines starting with `**` are comments, also between
//!   header fields;
//! - 24 header fields follow, one per line, each line two spaces and the value: text fields
//!   1–5 and 7, an integer quantity (6), a profile code (8) out of `I L U B RU RO M C T SO`,
//!   the length as `f[,f]` (9, with an optional saw length), numbers 10–20, texts 21–24 (a
//!   text may be empty: the sample writes such a line as just its two spaces; DSTV.Net also
//!   takes a bare empty line there, this reader is stricter and wants the two spaces);
//! - then blocks: a line of exactly two characters out of `A-Z0-9` names a block, its data
//!   lines start with white space; `EN` ends the piece;
//! - an `SI` data line splits on spaces into at least 6 cells: the face (`v`, `o`, `u`, `h`),
//!   x (a reference letter may follow the number), y, angle, letter height and the text (the
//!   remaining cells joined by spaces); the four numbers parse once letters are stripped.

mod common;
use common::*;
use std::path::Path;

/// Profile codes a published reader accepts in header field 8.
const PROFILE_CODES: [&str; 10] = ["I", "L", "U", "B", "RU", "RO", "M", "C", "T", "SO"];

/// What a published reader takes from one NC1 file.
#[derive(Debug)]
struct Piece {
    header: Vec<String>,
    /// (face, x, y, angle, letter height, text) of every SI line.
    marks: Vec<(String, f64, f64, f64, f64, String)>,
    blocks: Vec<String>,
}

/// A number cell as the published readers parse it: letters (a reference side) stripped.
fn number(cell: &str) -> Result<f64, String> {
    let digits: String = cell
        .chars()
        .filter(|c| c.is_ascii_digit() || *c == '.' || *c == '-')
        .collect();
    digits
        .parse()
        .map_err(|_| format!("{cell:?} is not a number"))
}

fn read_piece(text: &str) -> Result<Piece, String> {
    let mut lines = text.lines().peekable();
    if lines.next() != Some("ST") {
        return Err("the file does not start with ST".into());
    }
    let mut header = Vec::new();
    while header.len() < 24 {
        let line = lines.next().ok_or(format!(
            "the file ends in header field {}",
            header.len() + 1
        ))?;
        if line.starts_with("**") {
            continue;
        }
        let value = line.strip_prefix("  ").ok_or(format!(
            "header field {}: {line:?} does not start with two spaces",
            header.len() + 1
        ))?;
        header.push(value.trim().to_string());
    }
    let field = |k: usize| header[k - 1].as_str();
    for k in [1, 2, 3, 4, 5, 7] {
        if field(k).is_empty() {
            return Err(format!("header field {k} is empty"));
        }
    }
    field(6)
        .parse::<u32>()
        .map_err(|_| format!("quantity {:?} is not an integer", field(6)))?;
    if !PROFILE_CODES.contains(&field(8)) {
        return Err(format!("profile code {:?}", field(8)));
    }
    for length in field(9).split(',') {
        number(length)?;
    }
    for k in 10..=20 {
        field(k)
            .parse::<f64>()
            .map_err(|_| format!("header field {k}: {:?} is not a number", field(k)))?;
    }
    let mut marks = Vec::new();
    let mut blocks = Vec::new();
    let mut block = String::new();
    let mut ended = false;
    for line in lines {
        if ended {
            return Err(format!("{line:?} after EN"));
        }
        if line.starts_with("**") {
            continue;
        }
        if line.len() == 2
            && line
                .chars()
                .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit())
        {
            ended = line == "EN";
            block = line.to_string();
            blocks.push(block.clone());
            continue;
        }
        if !line.starts_with(char::is_whitespace) {
            return Err(format!(
                "data line {line:?} does not start with white space"
            ));
        }
        if block == "SI" {
            let cells: Vec<&str> = line.split(' ').filter(|c| !c.is_empty()).collect();
            if cells.len() < 6 {
                return Err(format!("SI line {line:?} has {} cells, not 6", cells.len()));
            }
            if !["v", "o", "u", "h"].contains(&cells[0]) {
                return Err(format!("SI face {:?}", cells[0]));
            }
            marks.push((
                cells[0].to_string(),
                number(cells[1])?,
                number(cells[2])?,
                number(cells[3])?,
                number(cells[4])?,
                cells[5..].join(" "),
            ));
        }
    }
    if !ended {
        return Err("no EN at the end".into());
    }
    Ok(Piece {
        header,
        marks,
        blocks,
    })
}

/// Every NC1 file of a run: its header as a published reader takes it, one SI mark with the
/// piece identification on the part, and nothing a reader would stop at.
fn check_run(out: &Path) -> usize {
    let mut files = 0;
    for entry in std::fs::read_dir(out.join("nc1")).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.is_ascii(), "{}: not ASCII", path.display());
        let piece = read_piece(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let f = |k: usize| piece.header[k - 1].as_str();
        assert_eq!(piece.blocks, ["SI", "EN"], "{}", path.display());
        assert_eq!(piece.marks.len(), 1, "{}: one SI mark", path.display());
        let (face, x, y, angle, height, mark) = &piece.marks[0];
        let length: f64 = f(9).parse().unwrap();
        let profile_height: f64 = f(10).parse().unwrap();
        assert_eq!(face, "v", "{}: marked on the web", path.display());
        assert_eq!(mark, f(4), "{}: the mark is the piece", path.display());
        assert!(
            *x > 0.0 && *x < length && *y > 0.0 && *y < profile_height,
            "{}: mark at {x}, {y} off the {length} x {profile_height} web",
            path.display()
        );
        assert!(*height > 0.0 && *height <= profile_height / 3.0 && angle.abs() < 360.0);
        // Every line but ST, block names and comments starts with two spaces, empty text
        // fields included.
        for line in text.lines().skip(1) {
            let name = line.len() == 2 && line.chars().all(|c| c.is_ascii_alphanumeric());
            assert!(
                name || line.starts_with("**") || line.starts_with("  "),
                "{}: {line:?}",
                path.display()
            );
        }
        files += 1;
    }
    files
}

#[test]
fn nc1_files_read_as_published_readers_read_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("conical-roof");
    let o = run_job(dir.path(), &root().join("samples/conical-roof.toml"), &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let beams = std::fs::read_to_string(out.join("beams.csv")).unwrap();
    let rows = beams.lines().filter(|l| l.starts_with("B-")).count();
    assert_eq!(check_run(&out), rows, "one NC1 file per beam row");
}

#[test]
fn the_reader_refuses_broken_layouts() {
    let good = "ST\n** c\n  1\n  D\n  1\n  B-0\n  S355\n  1\n  RHS120x60x5\n  M\n  1000.00\n  \
                120.00\n  60.00\n  5.00\n  5.00\n  10.00\n  13.530\n  0.343\n  0.000\n  \
                0.000\n  0.000\n  0.000\n  N-0/N-1\n  \n  \n  \nSI\n  v    500.00     \
                60.00      0.00     10.00 B-0\nEN\n";
    let piece = read_piece(good).unwrap();
    assert_eq!(piece.marks[0].5, "B-0");
    for (bad, why) in [
        (
            good.replace("  \n  \nSI", "\n\nSI"),
            "empty text without its two spaces (stricter than DSTV.Net)",
        ),
        (
            good.replace("10.00 B-0", "10.00rB-0"),
            "text run into the height",
        ),
        (good.replace("  M\n", "  RHS\n"), "unknown profile code"),
        (good.replace("\nEN\n", "\n"), "no EN"),
        (
            good.replace("  1\n  RHS", "  one\n  RHS"),
            "quantity not an integer",
        ),
    ] {
        assert!(read_piece(&bad).is_err(), "{why}: {bad}");
    }
}
