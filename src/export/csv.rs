//! CSV schedules: a header row, one row per part, units in the column names.

use crate::export::dxf::IdPlacement;
use crate::fabricate::PanelLayout;
use crate::math::Real;
use std::fmt::Write as _;

/// Marker line written first when the outputs are not for fabrication.
pub const NOT_FOR_FABRICATION: &str = "# NOT FOR FABRICATION: tolerances missed, see report.html";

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
/// the order of the layout's panels.
pub fn panels_csv(
    layout: &PanelLayout,
    angle_defects: &[Real],
    ids: &[Option<IdPlacement>],
    for_fabrication: bool,
) -> Vec<u8> {
    // Rows are formatted straight into one buffer: with a string per field, a schedule of
    // 250,000 parts was a large share of a run's output time.
    let mut text = String::with_capacity(160 * (layout.panels.len() + 1));
    if !for_fabrication {
        text.push_str(NOT_FOR_FABRICATION);
        text.push('\n');
    }
    text.push_str(&HEADER.join(","));
    text.push('\n');
    let origins: std::collections::BTreeMap<usize, crate::math::Vec2> =
        layout.sheets.iter().map(|s| (s.number, s.origin)).collect();
    for (k, (panel, placement)) in layout.panels.iter().zip(&layout.placements).enumerate() {
        let origin = origins.get(&placement.sheet).copied().unwrap_or_default();
        let local = placement.translation - origin;
        push_field(&mut text, &panel.id);
        let (c, n) = (&panel.centroid, &panel.normal);
        let _ = writeln!(
            text,
            ",{},{},{:.2},{:.3},{:.3e},{:.3e},{:.4},{},{:.3},{:.3},{:.4},{},{:.3},{:.3},{:.3},{:.6},{:.6},{:.6},",
            panel.face,
            panel.outline.len(),
            panel.area,
            panel.perimeter,
            panel.planarity,
            angle_defects.get(k).copied().unwrap_or(0.0),
            panel.flatten_deviation,
            placement.sheet,
            local.x,
            local.y,
            placement.rotation.to_degrees(),
            panel.kind.as_str(),
            c.x,
            c.y,
            c.z,
            n.x,
            n.y,
            n.z,
        );
        // The letter height, or an empty field for a part left without its ID.
        if let Some(Some(id)) = ids.get(k) {
            text.pop();
            let _ = writeln!(text, "{:.2}", id.height);
        }
    }
    text.into_bytes()
}

/// Appends a CSV field, quoted when it holds a comma, a quote or a line break.
fn push_field(text: &mut String, field: &str) {
    if field.contains([',', '"', '\n', '\r']) {
        text.push('"');
        text.push_str(&field.replace('"', "\"\""));
        text.push('"');
    } else {
        text.push_str(field);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn awkward_fields_are_quoted() {
        let mut t = String::new();
        push_field(&mut t, "P-1");
        push_field(&mut t, "a,\"b\"");
        assert_eq!(t, "P-1\"a,\"\"b\"\"\"");
    }
}
