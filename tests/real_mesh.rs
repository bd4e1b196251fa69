//! The real architectural quad mesh (1,633 quads laid along a conjugate network of a freeform
//! roof, max planarity 0.0137 as given), used as its own design surface.

mod common;
use common::*;
use panelize::quality::{self, Stats};
use panelize::surfaces::MeshSurface;

/// The bar: max planarity ≤ 1e-5 with mean closeness ≤ 1e-3, convex panels kept convex.
/// Re-measured from the written files; the solve time is printed, not asserted.
#[test]
fn real_roof_mesh_becomes_planar_and_stays_close() {
    let dir = tempfile::tempdir().unwrap();
    let job = root().join("tests/fixtures/real-roof.toml");
    let o = panelize(
        dir.path(),
        &["run", job.to_str().unwrap(), "--out", "out", "--quiet"],
    );
    assert_eq!(code(&o), 0, "{}", text(&o));
    let out = dir.path().join("out");
    let model = read_obj(&out.join("model.obj"));
    let surface = read_obj(&out.join("surface.obj"));
    let planarity = Stats::of(&quality::planarity(&model));
    let closeness = Stats::of(&quality::closeness(
        &model,
        &MeshSurface::new(&surface).unwrap(),
    ));
    let defects = Stats::of(&quality::angle_defects(&model));
    let report = std::fs::read_to_string(out.join("report.json")).unwrap();
    let report: serde_json::Value = serde_json::from_str(&report).unwrap();
    eprintln!(
        "real roof: max planarity {:.3e}, closeness mean {:.3e} max {:.3e}, solve {:.2} s",
        planarity.max, closeness.mean, closeness.max, report["timings"]["solve_s"]
    );
    assert!(planarity.max <= 1e-5, "max planarity {:.3e}", planarity.max);
    assert!(
        closeness.mean <= 1e-3,
        "mean closeness {:.3e}",
        closeness.mean
    );
    assert!(
        defects.max <= 1e-2,
        "panels folded: max angle-sum defect {:.3e}",
        defects.max
    );
}
