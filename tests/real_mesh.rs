//! The real architectural quad mesh (1,633 quads laid along a conjugate network of a freeform
//! roof, max planarity 0.0137 as given), used as its own design surface.

mod common;
use common::*;
use panelize::quality::{self, Stats};
use panelize::surfaces::MeshSurface;

/// The bar: max planarity ≤ 1e-5 with mean closeness ≤ 1e-3, convex panels kept convex.
/// Not met yet. With the default solver settings the run ends at max planarity 1.1e-4 and mean
/// closeness 2.2e-3 (exit 1); without closeness the mesh reaches planarity 5e-9 in 9 iterations
/// but bends 1.7e-3 of the diagonal away from the surface, and stronger or slower-decaying
/// closeness weights fold interior panels. Ignored until the solver meets it.
#[test]
#[ignore = "open: the solver does not yet reach planarity 1e-5 with mean closeness 1e-3 here"]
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
