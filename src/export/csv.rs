//! CSV schedules: a header row, one row per part, units in the column names.

use crate::export::dxf::IdPlacement;
use crate::export::fmt;
use crate::export::marking::Marking;
use crate::fabricate::PanelLayout;
use crate::math::Real;

/// Columns of the panel schedule.
const HEADER: [&str; 20] = [
    "id",
    "face",
    "n_vertices",
    "area_mm2",
    "perimeter_mm",
    "planarity",
    "angle_sum_defect_rad",
    "flatten_deviation_mm",
    "sheet",
    "x_mm",
    "y_mm",
    "rotation_deg",
    "kind",
    "centroid_x_mm",
    "centroid_y_mm",
    "centroid_z_mm",
    "normal_x",
    "normal_y",
    "normal_z",
    "id_height_mm",
];

/// The panel schedule. `angle_defects` is per face and `ids` (where each part's ID is
/// engraved, `None` for a part too small to hold it at the set clearance) per part, both in
/// the order of the layout's panels. Not `for_fabrication`, every row says so in a first
/// column `status` ([`Marking::csv`]).
pub fn panels_csv(
    layout: &PanelLayout,
    angle_defects: &[Real],
    ids: &[Option<IdPlacement>],
    for_fabrication: bool,
) -> Vec<u8> {
    // Rows are formatted straight into one buffer: with a string per field, a schedule of
    // 250,000 parts was a large share of a run's output time.
    let mut text: Vec<u8> = Vec::with_capacity(160 * (layout.panels.len() + 1));
    text.extend_from_slice(HEADER.join(",").as_bytes());
    text.push(b'\n');
    let origins: std::collections::BTreeMap<usize, crate::math::Vec2> =
        layout.sheets.iter().map(|s| (s.number, s.origin)).collect();
    for (k, (panel, placement)) in layout.panels.iter().zip(&layout.placements).enumerate() {
        let origin = origins.get(&placement.sheet).copied().unwrap_or_default();
        let local = placement.translation - origin;
        push_field(&mut text, &panel.id);
        let (c, n) = (&panel.centroid, &panel.normal);
        // Each number as `{:.N}` / `{:.Ne}` would write it (see `export::fmt`).
        text.push(b',');
        fmt::push_uint(&mut text, panel.face as u64);
        text.push(b',');
        fmt::push_uint(&mut text, panel.outline.len() as u64);
        let fields: [(Real, usize, bool); 5] = [
            (panel.area, 2, false),
            (panel.perimeter, 3, false),
            (panel.planarity, 3, true),
            (angle_defects.get(k).copied().unwrap_or(0.0), 3, true),
            (panel.flatten_deviation, 4, false),
        ];
        for (v, d, sci) in fields {
            text.push(b',');
            if sci {
                fmt::push_sci(&mut text, v, d);
            } else {
                fmt::push_fixed(&mut text, v, d);
            }
        }
        text.push(b',');
        fmt::push_uint(&mut text, placement.sheet as u64);
        for (v, d) in [
            (local.x, 3),
            (local.y, 3),
            (placement.rotation.to_degrees(), 4),
        ] {
            text.push(b',');
            fmt::push_fixed(&mut text, v, d);
        }
        text.push(b',');
        text.extend_from_slice(panel.kind.as_str().as_bytes());
        for (v, d) in [(c.x, 3), (c.y, 3), (c.z, 3), (n.x, 6), (n.y, 6), (n.z, 6)] {
            text.push(b',');
            fmt::push_fixed(&mut text, v, d);
        }
        text.push(b',');
        // The letter height, or an empty field for a part left without its ID.
        if let Some(Some(id)) = ids.get(k) {
            fmt::push_fixed(&mut text, id.height, 2);
        }
        text.push(b'\n');
    }
    Marking::of(for_fabrication).csv(text)
}

/// Appends a CSV field, quoted when it holds a comma, a quote or a line break.
fn push_field(text: &mut Vec<u8>, field: &str) {
    if field.contains([',', '"', '\n', '\r']) {
        text.push(b'"');
        text.extend_from_slice(field.replace('"', "\"\"").as_bytes());
        text.push(b'"');
    } else {
        text.extend_from_slice(field.as_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn awkward_fields_are_quoted() {
        let mut t = Vec::new();
        push_field(&mut t, "P-1");
        push_field(&mut t, "a,\"b\"");
        assert_eq!(t, b"P-1\"a,\"\"b\"\"\"");
    }
}
