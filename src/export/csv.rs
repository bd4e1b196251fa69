//! CSV schedules: a header row, one row per part, units in the column names.

use crate::fabricate::PanelLayout;
use crate::math::Real;

/// Marker line written first when the outputs are not for fabrication.
pub const NOT_FOR_FABRICATION: &str = "# NOT FOR FABRICATION: tolerances missed, see report.html";

/// The panel schedule. `angle_defects` is per face (same order as the layout's panels).
pub fn panels_csv(layout: &PanelLayout, angle_defects: &[Real], for_fabrication: bool) -> Vec<u8> {
    let mut out = Vec::new();
    if !for_fabrication {
        out.extend_from_slice(NOT_FOR_FABRICATION.as_bytes());
        out.push(b'\n');
    }
    let mut w = csv::Writer::from_writer(out);
    let header = [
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
    ];
    // Writing into a Vec cannot fail.
    let _ = w.write_record(header);
    for (k, (panel, placement)) in layout.panels.iter().zip(&layout.placements).enumerate() {
        let sheet = layout.sheets.iter().find(|s| s.number == placement.sheet);
        let local = placement.translation - sheet.map(|s| s.origin).unwrap_or_default();
        let _ = w.write_record([
            panel.id.clone(),
            panel.face.to_string(),
            panel.outline.len().to_string(),
            format!("{:.2}", panel.area),
            format!("{:.3}", panel.perimeter),
            format!("{:.3e}", panel.planarity),
            format!("{:.3e}", angle_defects.get(k).copied().unwrap_or(0.0)),
            format!("{:.4}", panel.flatten_deviation),
            placement.sheet.to_string(),
            format!("{:.3}", local.x),
            format!("{:.3}", local.y),
            format!("{:.4}", placement.rotation.to_degrees()),
            panel.kind.as_str().to_string(),
            format!("{:.3}", panel.centroid.x),
            format!("{:.3}", panel.centroid.y),
            format!("{:.3}", panel.centroid.z),
            format!("{:.6}", panel.normal.x),
            format!("{:.6}", panel.normal.y),
            format!("{:.6}", panel.normal.z),
        ]);
    }
    w.into_inner().unwrap_or_default()
}
