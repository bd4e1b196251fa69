//! A tiny single-stroke vector font (0-9, A-Z, '-', space) so part IDs can be engraved as
//! polylines by machines that ignore text entities.
//!
//! Glyphs live on a grid 4 units wide and [`CAP_UNITS`] high; each character advances
//! [`ADVANCE_UNITS`]. Lower-case letters are drawn as capitals; other characters leave a blank.

use crate::math::{Real, Vec2};

/// Capital height in grid units.
pub const CAP_UNITS: Real = 6.0;
/// Horizontal advance per character in grid units (glyph width 4 plus 1 space).
pub const ADVANCE_UNITS: Real = 5.0;
/// Glyph width in grid units.
const GLYPH_UNITS: Real = 4.0;

type Stroke = &'static [(i8, i8)];

const RING_O: Stroke = &[
    (1, 0),
    (3, 0),
    (4, 1),
    (4, 5),
    (3, 6),
    (1, 6),
    (0, 5),
    (0, 1),
    (1, 0),
];
const BOWL_P: Stroke = &[(0, 0), (0, 6), (3, 6), (4, 5), (4, 4), (3, 3), (0, 3)];

/// Strokes of one character in grid units; `None` for characters the font lacks.
fn glyph(c: char) -> Option<&'static [Stroke]> {
    let g: &'static [Stroke] = match c.to_ascii_uppercase() {
        '0' => &[&[(0, 0), (4, 0), (4, 6), (0, 6), (0, 0), (4, 6)]],
        '1' => &[&[(1, 5), (2, 6), (2, 0)], &[(1, 0), (3, 0)]],
        '2' => &[&[(0, 5), (1, 6), (3, 6), (4, 5), (4, 4), (0, 0), (4, 0)]],
        '3' => &[&[
            (0, 6),
            (4, 6),
            (2, 4),
            (3, 4),
            (4, 3),
            (4, 1),
            (3, 0),
            (1, 0),
            (0, 1),
        ]],
        '4' => &[&[(3, 0), (3, 6), (0, 2), (4, 2)]],
        '5' => &[&[
            (4, 6),
            (0, 6),
            (0, 3),
            (3, 3),
            (4, 2),
            (4, 1),
            (3, 0),
            (0, 0),
        ]],
        '6' => &[&[
            (3, 6),
            (1, 6),
            (0, 5),
            (0, 1),
            (1, 0),
            (3, 0),
            (4, 1),
            (4, 2),
            (3, 3),
            (0, 3),
        ]],
        '7' => &[&[(0, 6), (4, 6), (1, 0)]],
        '8' => &[&[
            (1, 3),
            (0, 4),
            (0, 5),
            (1, 6),
            (3, 6),
            (4, 5),
            (4, 4),
            (3, 3),
            (1, 3),
            (0, 2),
            (0, 1),
            (1, 0),
            (3, 0),
            (4, 1),
            (4, 2),
            (3, 3),
        ]],
        '9' => &[&[
            (4, 3),
            (1, 3),
            (0, 4),
            (0, 5),
            (1, 6),
            (3, 6),
            (4, 5),
            (4, 1),
            (3, 0),
            (1, 0),
        ]],
        'A' => &[&[(0, 0), (0, 4), (2, 6), (4, 4), (4, 0)], &[(0, 3), (4, 3)]],
        'B' => &[
            &[(0, 0), (0, 6), (3, 6), (4, 5), (4, 4), (3, 3), (0, 3)],
            &[(3, 3), (4, 2), (4, 1), (3, 0), (0, 0)],
        ],
        'C' => &[&[
            (4, 5),
            (3, 6),
            (1, 6),
            (0, 5),
            (0, 1),
            (1, 0),
            (3, 0),
            (4, 1),
        ]],
        'D' => &[&[(0, 0), (0, 6), (2, 6), (4, 4), (4, 2), (2, 0), (0, 0)]],
        'E' => &[&[(4, 6), (0, 6), (0, 0), (4, 0)], &[(0, 3), (3, 3)]],
        'F' => &[&[(4, 6), (0, 6), (0, 0)], &[(0, 3), (3, 3)]],
        'G' => &[&[
            (4, 5),
            (3, 6),
            (1, 6),
            (0, 5),
            (0, 1),
            (1, 0),
            (3, 0),
            (4, 1),
            (4, 3),
            (2, 3),
        ]],
        'H' => &[&[(0, 0), (0, 6)], &[(4, 0), (4, 6)], &[(0, 3), (4, 3)]],
        'I' => &[&[(1, 6), (3, 6)], &[(2, 6), (2, 0)], &[(1, 0), (3, 0)]],
        'J' => &[&[(4, 6), (4, 1), (3, 0), (1, 0), (0, 1)]],
        'K' => &[&[(0, 0), (0, 6)], &[(4, 6), (0, 2)], &[(1, 3), (4, 0)]],
        'L' => &[&[(0, 6), (0, 0), (4, 0)]],
        'M' => &[&[(0, 0), (0, 6), (2, 3), (4, 6), (4, 0)]],
        'N' => &[&[(0, 0), (0, 6), (4, 0), (4, 6)]],
        'O' => &[RING_O],
        'P' => &[BOWL_P],
        'Q' => &[RING_O, &[(2, 2), (4, 0)]],
        'R' => &[BOWL_P, &[(2, 3), (4, 0)]],
        'S' => &[&[
            (4, 5),
            (3, 6),
            (1, 6),
            (0, 5),
            (0, 4),
            (1, 3),
            (3, 3),
            (4, 2),
            (4, 1),
            (3, 0),
            (1, 0),
            (0, 1),
        ]],
        'T' => &[&[(0, 6), (4, 6)], &[(2, 6), (2, 0)]],
        'U' => &[&[(0, 6), (0, 1), (1, 0), (3, 0), (4, 1), (4, 6)]],
        'V' => &[&[(0, 6), (2, 0), (4, 6)]],
        'W' => &[&[(0, 6), (1, 0), (2, 3), (3, 0), (4, 6)]],
        'X' => &[&[(0, 0), (4, 6)], &[(0, 6), (4, 0)]],
        'Y' => &[&[(0, 6), (2, 3), (4, 6)], &[(2, 3), (2, 0)]],
        'Z' => &[&[(0, 6), (4, 6), (0, 0), (4, 0)]],
        '-' => &[&[(1, 3), (3, 3)]],
        ' ' => &[],
        _ => return None,
    };
    Some(g)
}

/// True when every character of `text` has a glyph (space included).
pub fn supports(text: &str) -> bool {
    text.chars().all(|c| glyph(c).is_some())
}

/// Width of `text` drawn with capital height `height` (no trailing space).
pub fn text_width(text: &str, height: Real) -> Real {
    let n = text.chars().count();
    if n == 0 {
        return 0.0;
    }
    ((n - 1) as Real * ADVANCE_UNITS + GLYPH_UNITS) * height / CAP_UNITS
}

/// Open polylines drawing `text` with its lower-left corner at `origin`.
pub fn text_strokes(text: &str, origin: Vec2, height: Real) -> Vec<Vec<Vec2>> {
    let s = height / CAP_UNITS;
    let mut out = Vec::new();
    for (k, c) in text.chars().enumerate() {
        let x0 = origin.x + k as Real * ADVANCE_UNITS * s;
        for stroke in glyph(c).unwrap_or(&[]) {
            out.push(
                stroke
                    .iter()
                    .map(|&(x, y)| Vec2::new(x0 + Real::from(x) * s, origin.y + Real::from(y) * s))
                    .collect(),
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_covered_and_scaled() {
        assert!(supports("P-12-7 NOT FOR FABRICATION"));
        assert!(!supports("P_1"));
        let st = text_strokes("P-1", Vec2::new(10.0, 20.0), 60.0);
        assert_eq!(st.len(), 4);
        let max_y = st.iter().flatten().map(|p| p.y).fold(f64::MIN, f64::max);
        assert!((max_y - 80.0).abs() < 1e-12);
        assert!((text_width("P-1", 60.0) - 140.0).abs() < 1e-12);
    }
}
