//! Cut sheets printed by LibreCAD's console tool (needs `librecad` and `xvfb-run`; run with
//! `cargo test --release -- --ignored`).

use panelize::export::dxf::{DxfOptions, DxfVersion, write_panels_dxf};
use panelize::fabricate::{FabricationSettings, layout_panels};
use panelize::math::Vec3;
use panelize::mesh::{Grid, PolyMesh};
use std::process::Command;

#[test]
#[ignore = "needs librecad and xvfb-run"]
fn librecad_prints_both_versions() {
    let v = (0..3)
        .flat_map(|r| (0..4).map(move |c| Vec3::new(c as f64 * 900.0, r as f64 * 700.0, 0.0)))
        .collect();
    let f = (0..2)
        .flat_map(|r| {
            (0..3).map(move |c| vec![r * 4 + c, r * 4 + c + 1, r * 4 + c + 5, r * 4 + c + 4])
        })
        .collect();
    let m = PolyMesh {
        vertices: v,
        faces: f,
        grid: Some(Grid { rows: 2, cols: 3 }),
    };
    let layout = layout_panels(&m, &FabricationSettings::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for version in [DxfVersion::R2000, DxfVersion::R12] {
        let dxf = dir.path().join(format!("{version:?}.dxf"));
        let pdf = dir.path().join(format!("{version:?}.pdf"));
        write_panels_dxf(
            &layout,
            &DxfOptions {
                version,
                ..Default::default()
            },
            &dxf,
        )
        .unwrap();
        let status = Command::new("xvfb-run")
            .args(["-a", "librecad", "dxf2pdf", "-a", "-o"])
            .arg(&pdf)
            .arg(&dxf)
            .output()
            .expect("xvfb-run and librecad are installed");
        assert!(
            status.status.success(),
            "librecad failed: {}",
            String::from_utf8_lossy(&status.stderr)
        );
        let size = std::fs::metadata(&pdf).map(|m| m.len()).unwrap_or(0);
        assert!(size > 1000, "librecad wrote no drawing for {version:?}");
    }
}
