//! DSTV NC1 files for CNC beam lines: one file per beam (or per group of identical beams), a
//! header block (`ST`) and a marking block (`SI`) with the piece mark.
//!
//! Each beam is a rectangular hollow section (profile code `M`) cut to length with a skew cut
//! at each end in the web view; the part is fully described by the header, so no contour block
//! is written (DSTV: AK must not be used when the header describes the part). Every data line
//! starts with two spaces, empty text fields included. Field meanings and the sign convention
//! are in `docs/beams.md`.

use crate::export::marking;
use crate::fabricate::beams::BeamGroup;
use crate::fabricate::{Beam, BeamLayout};
use crate::math::Real;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Identification written into every NC1 header: the job file's `[nc1]` table.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct Nc1Options {
    /// Order (project) identification.
    pub order: String,
    /// Drawing identification; empty writes each beam's ID.
    pub drawing: String,
    /// Phase (assembly stage) identification.
    pub phase: String,
    /// One file per beam (`beam`, quantity 1, marked with the beam ID) or one per group of
    /// identical beams (`group`, the group's quantity, marked with the group mark).
    pub grouping: Nc1Grouping,
}

/// What one NC1 file describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Nc1Grouping {
    /// One file per beam, `nc1/B-<k>.nc1`, quantity 1, piece mark the beam ID.
    #[default]
    Beam,
    /// One file per group of identical beams, `nc1/G-<k>.nc1`, quantity the group's size,
    /// piece mark the group mark (`beam_groups.csv` lists its beams).
    Group,
}

impl Default for Nc1Options {
    fn default() -> Self {
        Nc1Options {
            order: "1".to_string(),
            drawing: String::new(),
            phase: "1".to_string(),
            grouping: Nc1Grouping::Beam,
        }
    }
}

/// Errors writing NC1 files.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Nc1Error {
    /// A header text is unusable on a beam line.
    #[error("[nc1] {key} = {value:?}: must be printable ASCII without spaces{empty}")]
    InvalidText {
        key: &'static str,
        value: String,
        empty: &'static str,
    },
    /// A number in the header is NaN or infinite.
    #[error("beam {beam}: cannot write a non-finite {field} into its NC1 file")]
    NonFinite { beam: String, field: &'static str },
}

impl Nc1Options {
    /// Rejects texts a beam line could misread (spaces, non-ASCII, line breaks).
    pub fn validate(&self) -> Result<(), Nc1Error> {
        for (key, value, may_be_empty) in [
            ("order", &self.order, false),
            ("drawing", &self.drawing, true),
            ("phase", &self.phase, false),
        ] {
            let empty = value.is_empty();
            if (empty && !may_be_empty) || !value.chars().all(|c| c.is_ascii_graphic()) {
                return Err(Nc1Error::InvalidText {
                    key,
                    value: value.clone(),
                    empty: if may_be_empty { "" } else { ", and not empty" },
                });
            }
        }
        Ok(())
    }
}

/// Text written into the first free text field of every header when the run is not for
/// fabrication (one word: text fields hold no spaces); a comment below `ST` gives the
/// warning in full ([`marking::WARNING`]).
pub const NOT_FOR_FABRICATION_TEXT: &str = marking::TOKEN;

/// File name of a beam's NC1 file: `<beam id>.nc1`.
pub fn nc1_file_name(beam: &Beam) -> String {
    format!("{}.nc1", beam.id)
}

/// Letter height (mm) of the piece mark in the `SI` block, at most a third of the web.
pub const MARK_HEIGHT_MM: Real = 10.0;

/// One piece as an NC1 file: what is written into its identification fields.
struct Piece<'a> {
    beam: &'a Beam,
    mark: &'a str,
    quantity: usize,
    text: String,
}

/// The NC1 text of one beam of `layout` (one file per beam: quantity 1, marked with its ID).
pub fn beam_nc1(
    layout: &BeamLayout,
    beam: &Beam,
    options: &Nc1Options,
    for_fabrication: bool,
) -> Result<String, Nc1Error> {
    let node = |v: usize| layout.nodes.get(v).map(|n| n.id.as_str()).unwrap_or("");
    let piece = Piece {
        beam,
        mark: &beam.id,
        quantity: 1,
        text: format!("{}/{}", node(beam.start), node(beam.end)),
    };
    piece_nc1(layout, &piece, options, for_fabrication)
}

/// The NC1 text of a group of identical beams: the group's first beam, its quantity, marked
/// with the group mark; the first text field lists the beams (shortened past 60 characters).
pub fn group_nc1(
    layout: &BeamLayout,
    group: &BeamGroup,
    options: &Nc1Options,
    for_fabrication: bool,
) -> Result<String, Nc1Error> {
    let mut text = String::new();
    for &k in &group.beams {
        let id = &layout.beams[k].id;
        if text.len() + id.len() > 60 {
            text.push_str("/...");
            break;
        }
        if !text.is_empty() {
            text.push('/');
        }
        text.push_str(id);
    }
    let piece = Piece {
        beam: &layout.beams[group.beams[0]],
        mark: &group.mark,
        quantity: group.beams.len(),
        text,
    };
    piece_nc1(layout, &piece, options, for_fabrication)
}

/// A number cell: `decimals` places, right-aligned in 10, never `-0.000`.
fn number(value: Real, decimals: usize) -> String {
    let mut cell = String::new();
    let _ = write!(cell, "{value:.decimals$}");
    if cell
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        cell = cell.trim_start_matches('-').to_string();
    }
    format!("{cell:>10}")
}

fn piece_nc1(
    layout: &BeamLayout,
    piece: &Piece,
    options: &Nc1Options,
    for_fabrication: bool,
) -> Result<String, Nc1Error> {
    options.validate()?;
    let (s, beam) = (&layout.settings, piece.beam);
    let numbers: [(&'static str, Real, usize); 12] = [
        ("length", beam.overall_length, 2),
        ("profile height", s.h, 2),
        ("flange width", s.w, 2),
        ("flange thickness", s.wall_thickness, 2),
        ("web thickness", s.wall_thickness, 2),
        ("radius", s.corner_radius, 2),
        ("weight per metre", s.weight_per_m(), 3),
        ("painting surface per metre", s.paint_surface_per_m(), 3),
        ("web start cut", beam.start_miter.to_degrees(), 3),
        ("web end cut", beam.end_miter.to_degrees(), 3),
        ("flange start cut", 0.0, 3),
        ("flange end cut", 0.0, 3),
    ];
    let drawing = if options.drawing.is_empty() {
        piece.mark
    } else {
        options.drawing.as_str()
    };
    let mut out = String::new();
    let mut line = |text: &str| {
        out.push_str(text);
        out.push('\n');
    };
    line("ST");
    line(&format!("** {}.nc1", piece.mark));
    if !for_fabrication {
        line(&format!("** {}", marking::WARNING));
    }
    let profile = nc1_profile(s);
    let quantity = piece.quantity.to_string();
    for text in [
        options.order.as_str(),
        drawing,
        options.phase.as_str(),
        piece.mark,
        s.steel_grade.trim(),
        quantity.as_str(),
        profile.as_str(),
        "M",
    ] {
        line(&format!("  {text}"));
    }
    for (field, value, decimals) in numbers {
        if !value.is_finite() {
            return Err(Nc1Error::NonFinite {
                beam: beam.id.clone(),
                field,
            });
        }
        line(&format!("  {}", number(value, decimals)));
    }
    let warning = if for_fabrication {
        ""
    } else {
        NOT_FOR_FABRICATION_TEXT
    };
    // Empty text fields too start with the two spaces of every data line.
    for text in [piece.text.as_str(), warning, "", ""] {
        line(&format!("  {text}"));
    }
    // The piece mark on the web (side face `v`), half-way along the part at mid-height: face,
    // x, y, angle, letter height and text, each cell apart by spaces, as published readers
    // split the line.
    let height = MARK_HEIGHT_MM.min(s.h / 3.0);
    line("SI");
    line(&format!(
        "  v{}{}{}{} {}",
        number(0.5 * beam.overall_length, 2),
        number(0.5 * s.h, 2),
        number(0.0, 2),
        number(height, 2),
        piece.mark
    ));
    line("EN");
    Ok(out)
}

/// The profile as written in field 7: [`BeamSettings::profile`](crate::fabricate::BeamSettings::profile)
/// without its space, `RHS120x60x5`.
pub fn nc1_profile(s: &crate::fabricate::BeamSettings) -> String {
    s.profile().replace(' ', "")
}

/// The NC1 files of a layout, `(file name, contents)`: one per beam in beam order, or one per
/// group in group order (`options.grouping`).
pub fn nc1_files(
    layout: &BeamLayout,
    groups: &[BeamGroup],
    options: &Nc1Options,
    for_fabrication: bool,
) -> Result<Vec<(String, Vec<u8>)>, Nc1Error> {
    match options.grouping {
        Nc1Grouping::Beam => layout
            .beams
            .iter()
            .map(|b| {
                beam_nc1(layout, b, options, for_fabrication)
                    .map(|text| (nc1_file_name(b), text.into_bytes()))
            })
            .collect(),
        Nc1Grouping::Group => groups
            .iter()
            .map(|g| {
                group_nc1(layout, g, options, for_fabrication)
                    .map(|text| (format!("{}.nc1", g.mark), text.into_bytes()))
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fabricate::panels::tests::flat_grid;
    use crate::fabricate::{BeamSettings, layout_beams};
    use crate::math::Vec3;

    /// The header fields after `ST`, comments skipped, leading spaces removed.
    fn fields(text: &str) -> Vec<String> {
        text.lines()
            .skip(1)
            .filter(|l| !l.starts_with("**"))
            .map(|l| l.trim().to_string())
            .collect()
    }

    fn tilted() -> BeamLayout {
        tilted_with(&BeamSettings {
            setback: crate::fabricate::SetbackRule::Clearance,
            ..Default::default()
        })
    }

    fn tilted_with(settings: &BeamSettings) -> BeamLayout {
        let lean = Vec3::new(
            -(30.0_f64).to_radians().sin(),
            0.0,
            30.0_f64.to_radians().cos(),
        );
        let m = flat_grid(1, 1, 1000.0, 800.0);
        let axes = vec![lean, Vec3::z(), Vec3::z(), Vec3::z()];
        layout_beams(&m, &axes, settings).unwrap()
    }

    #[test]
    fn header_fields_in_dstv_order() {
        let layout = tilted();
        let b = &layout.beams[0];
        let text = beam_nc1(&layout, b, &Nc1Options::default(), true).unwrap();
        assert!(text.is_ascii());
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!((lines[0], lines[1]), ("ST", "** B-0.nc1"));
        assert_eq!(lines.last(), Some(&"EN"));
        // Every data line, empty text fields included, starts with two spaces.
        assert!(
            lines[2..lines.len() - 1]
                .iter()
                .all(|l| *l == "SI" || l.starts_with("  "))
        );
        let f = fields(&text);
        assert_eq!(f.len(), 27);
        assert_eq!(
            &f[..8],
            ["1", "B-0", "1", "B-0", "S355", "1", "RHS120x60x5", "M"]
        );
        let expect_len = 1000.0 + 120.0 * 30.0_f64.to_radians().tan();
        assert_eq!(f[8], format!("{expect_len:.2}"));
        assert_eq!(&f[9..14], ["120.00", "60.00", "5.00", "5.00", "10.00"]);
        let s = &layout.settings;
        assert_eq!(f[14], format!("{:.3}", s.weight_per_m()));
        assert_eq!(f[15], format!("{:.3}", s.paint_surface_per_m()));
        assert_eq!(&f[16..20], ["-30.000", "0.000", "0.000", "0.000"]);
        assert_eq!(&f[20..25], ["N-0/N-1", "", "", "", "SI"]);
        let mark: Vec<&str> = f[25].split_whitespace().collect();
        let half = format!("{:.2}", 0.5 * expect_len);
        assert_eq!(mark, ["v", half.as_str(), "60.00", "0.00", "10.00", "B-0"]);
        assert_eq!(f[26], "EN");
        // Set back clear of the neighbouring beams, the part is shorter by both setbacks.
        let clear = tilted_with(&BeamSettings::default());
        let b = &clear.beams[0];
        assert!(b.start_setback > 30.0 && b.end_setback > 30.0);
        let text = beam_nc1(&clear, b, &Nc1Options::default(), true).unwrap();
        let shorter = expect_len - b.start_setback - b.end_setback;
        assert_eq!(fields(&text)[8], format!("{shorter:.2}"));
    }

    #[test]
    fn one_file_per_beam_and_fabrication_mark() {
        let layout = tilted();
        let groups = layout.groups();
        let files = nc1_files(&layout, &groups, &Nc1Options::default(), true).unwrap();
        assert_eq!(files.len(), 4);
        assert_eq!(files[3].0, "B-3.nc1");
        // Grouped, the quantities add up to the beam count.
        let by_group = Nc1Options {
            grouping: Nc1Grouping::Group,
            ..Default::default()
        };
        let files = nc1_files(&layout, &groups, &by_group, true).unwrap();
        let quantities: usize = files
            .iter()
            .map(|(_, b)| {
                fields(std::str::from_utf8(b).unwrap())[5]
                    .parse::<usize>()
                    .unwrap()
            })
            .sum();
        assert_eq!(quantities, 4);
        assert_eq!(files[0].0, "G-0.nc1");
        let opts = Nc1Options {
            order: "P-2031".into(),
            drawing: "D7".into(),
            phase: "2".into(),
            ..Default::default()
        };
        let text = beam_nc1(&layout, &layout.beams[1], &opts, false).unwrap();
        assert!(text.contains(&format!("\n** {}\n", marking::WARNING)));
        let f = fields(&text);
        assert_eq!(&f[..4], ["P-2031", "D7", "2", "B-1"]);
        assert_eq!(f[21], NOT_FOR_FABRICATION_TEXT);
        for bad in [
            Nc1Options {
                order: "my order".into(),
                ..Default::default()
            },
            Nc1Options {
                phase: String::new(),
                ..Default::default()
            },
            Nc1Options {
                drawing: "Zeichnung-Ä".into(),
                ..Default::default()
            },
        ] {
            assert!(matches!(
                nc1_files(&layout, &groups, &bad, true),
                Err(Nc1Error::InvalidText { .. })
            ));
        }
    }
}
