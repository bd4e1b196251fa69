//! The field layout (`model.layout = "field"`) on real design meshes nobody here made, which
//! the layouts traced on a fitted chart refuse or leave bare. Measured from what the run wrote
//! (`model.obj` against the mesh itself, `report.json`).
//!
//! `tests/fixtures/halftunnel.off` is a vault-like mesh with three boundary loops (the outer
//! edge and two openings), not a height field, from the libigl tutorial data;
//! `tests/fixtures/lilium.obj`, a freeform shell from the same data, scaled to 40 m.

mod common;
use common::*;

/// Runs a field layout on `mesh` (metres) and returns the design mesh, the written net and
/// the report.
fn run_field(
    file: &str,
    scale: f64,
    extra: &str,
) -> (
    panelize::mesh::PolyMesh,
    panelize::mesh::PolyMesh,
    serde_json::Value,
    std::process::Output,
) {
    let dir = tempfile::tempdir().unwrap();
    let design = write_scaled(
        &root().join("tests/fixtures").join(file),
        &dir.path().join("design.obj"),
        scale,
    );
    let job = dir.path().join("job.toml");
    std::fs::write(
        &job,
        format!(
            "[surface]\nmesh = \"design.obj\"\nunit = \"m\"\n[model]\nlayout = \"field\"\n{extra}"
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run_job(dir.path(), &job, &out);
    assert!(code(&o) == 0 || code(&o) == 1, "{}", text(&o));
    let net = read_obj(&out.join("model.obj"));
    (design, net, read_report(&out), o)
}

/// Three boundary loops, steep and overhanging: refused by the fitted layouts (no height
/// field, no disc with four corners); with `layout = "field"` its quads are not taken as the
/// layout, a layout is generated on it and covers it up to all three loops with planar
/// panels, none folded. Measured: 92 % covered (a miss of the default coverage, so exit 1),
/// max planarity 4.6e-7.
#[test]
fn a_mesh_with_three_boundary_loops_gets_a_planar_layout() {
    let (design, net, report, o) =
        run_field("halftunnel.off", 1.0, "[tolerances]\nplanarity = 1e-4\n");
    let covered = net.area() / (design.area() * 1e6);
    assert!(covered > 0.9 && covered < 1.005, "covered {covered}");
    let reported = report["coverage"].as_f64().unwrap();
    assert!((reported - covered).abs() < 0.02, "{reported} vs {covered}");
    let planarity = report["figures"]["planarity"]["max"].as_f64().unwrap();
    assert!(planarity <= 1e-4, "max planarity {planarity}");
    let (written, folded) = worst_panels(&net);
    assert!(
        written <= 1e-4,
        "max planarity {written} of the written net"
    );
    assert_eq!(folded, 0, "folded panels: {}", text(&o));
    // Below the default coverage of a generated layout: a miss, named, exit 1.
    if covered < 0.995 {
        assert_eq!(code(&o), 1, "{}", text(&o));
        let missed = report["misses"].as_array().unwrap();
        assert!(
            missed.iter().any(|m| m["figure"] == "coverage"),
            "{}",
            text(&o)
        );
    }
}

/// The panels of a written net: each face's planarity (DESIGN.md's definition) and whether
/// it is convex (angle-sum defect within the default tolerance), so it cuts as designed.
fn worst_panels(net: &panelize::mesh::PolyMesh) -> (f64, usize) {
    let planarity = panelize::quality::planarity(net)
        .into_iter()
        .fold(0.0, f64::max);
    let folded = panelize::quality::angle_defects(net)
        .iter()
        .filter(|&&d| d > 1e-2)
        .count();
    (planarity, folded)
}

/// The shell's panels beside the field's irregular vertices become planar without folding:
/// a face of the lattice with a corner turned inward is cut into triangles, and convexity
/// rows keep every corner from straightening while the net flattens (before, the
/// optimisation stalled at max planarity 1e-2 with four folded pentagons). Measured: max
/// planarity 3.3e-7, every panel convex.
#[test]
fn a_real_shell_gets_planar_convex_panels() {
    let (_, net, report, o) = run_field("lilium.obj", 20.0, "[tolerances]\nplanarity = 1e-4\n");
    let (planarity, folded) = worst_panels(&net);
    assert!(
        planarity <= 1e-4,
        "max planarity {planarity} of the written net"
    );
    assert_eq!(folded, 0, "folded panels: {}", text(&o));
    let missed = report["misses"].as_array().unwrap();
    for figure in ["planarity", "panels_folded", "angle_sum_defect"] {
        assert!(
            !missed.iter().any(|m| m["figure"] == figure),
            "{figure}: {}",
            text(&o)
        );
    }
    // Whatever is still missed is named.
    assert_eq!(code(&o) == 1, !missed.is_empty(), "{report}");
}

/// A 40 m freeform shell: the parameter-line layout over its fit covers about 72 % of it (see
/// `tests/outcomes.rs`); the field layout on the mesh itself covers at least 95 %.
#[test]
fn a_real_shell_is_covered_by_the_field_layout() {
    let (design, net, _, _) = run_field("lilium.obj", 20.0, "");
    let covered = net.area() / (design.area() * 1e6);
    assert!(covered > 0.95 && covered < 1.005, "covered {covered}");
    net.validate().unwrap();
}
