//! A designer's plain x/y grid over a spherical cap, in metres, given as `model.init` with the
//! cap as a triangle design mesh: not conjugate, so the net must slide along the surface as a
//! whole. Re-measured from the written files against the given mesh.

mod common;
use common::*;
use panelize::quality::{self, Stats};
use panelize::surfaces::MeshSurface;
use std::path::Path;

/// Sphere radius and half the plan width, metres: a deep cap (its corners 26° from the top).
const RADIUS: f64 = 18.0;
const HALF: f64 = 12.0;

fn cap_z(x: f64, y: f64) -> f64 {
    (RADIUS * RADIUS - x * x - y * y).sqrt() - (RADIUS * RADIUS - 2.0 * HALF * HALF).sqrt()
}

/// An `n × n` x/y grid on the cap as OBJ, quads or split into triangles.
fn cap_obj(path: &Path, n: usize, triangles: bool) {
    grid_obj(path, n, (-HALF, HALF), cap_z, triangles);
}

#[test]
fn designer_grid_on_a_spherical_cap_becomes_planar_on_the_surface() {
    let d = tempfile::tempdir().unwrap();
    cap_obj(&d.path().join("cap.obj"), 150, true);
    cap_obj(&d.path().join("grid.obj"), 40, false);
    let job = d.path().join("cap.toml");
    std::fs::write(
        &job,
        "[surface]\nmesh = \"cap.obj\"\nunit = \"m\"\n[model]\nkind = \"pq\"\ninit = \"grid.obj\"\n",
    )
    .unwrap();
    let initial = read_obj(&d.path().join("grid.obj"));
    let before = Stats::of(&quality::planarity(&initial));
    let out = d.path().join("out");
    let o = run_job(d.path(), &job, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let model = read_obj(&out.join("model.obj"));
    assert_eq!(model.faces.len(), 1600);
    // Against the given design mesh (in the job's metres, like model.obj's millimetres / 1000).
    let mut given = read_obj(&d.path().join("cap.obj"));
    given.vertices.iter_mut().for_each(|v| *v *= 1000.0);
    let planarity = Stats::of(&quality::planarity(&model));
    let closeness = Stats::of(&quality::closeness(
        &model,
        &MeshSurface::new(&given).unwrap(),
    ));
    let folds = Stats::of(&quality::angle_defects(&model));
    let report = read_report(&out);
    eprintln!(
        "cap 40 × 40: planarity {:.2e} → {:.2e}, closeness mean {:.2e} max {:.2e}, \
         angle-sum defect {:.2e}, levels {}",
        before.max,
        planarity.max,
        closeness.mean,
        closeness.max,
        folds.max,
        report["levels"].as_array().unwrap().len()
    );
    assert!(before.max > 1e-2, "the grid starts far from planar");
    assert!(planarity.max <= 1e-5, "{planarity:?}");
    assert!(folds.max <= 1e-2, "folded panels: {folds:?}");
    assert!(closeness.mean <= 1e-3, "{closeness:?}");
    assert!(closeness.max <= 5e-3, "{closeness:?}");
    // Solved coarse-to-fine on the designer's own lines: 10 × 10, 20 × 20, 40 × 40.
    let faces: Vec<u64> = report["levels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["faces"].as_u64().unwrap())
        .collect();
    assert_eq!(faces, [100, 400, 1600]);
}

/// The same grid with `model.trim_init`: extended past the cap's square outline, optimised and
/// trimmed to it, so the whole cap is covered; re-measured from model.obj and panels.csv.
/// One sheet holds every panel, so the test's time is the layout's, not the nesting's.
#[test]
fn designer_grid_extended_and_trimmed_covers_the_cap() {
    let d = tempfile::tempdir().unwrap();
    cap_obj(&d.path().join("cap.obj"), 150, true);
    cap_obj(&d.path().join("grid.obj"), 40, false);
    let job = d.path().join("cap.toml");
    std::fs::write(
        &job,
        "[surface]\nmesh = \"cap.obj\"\nunit = \"m\"\n[model]\nkind = \"pq\"\ninit = \"grid.obj\"\n\
         trim_init = true\n[tolerances]\ncoverage = 0.995\n[fabrication]\n\
         sheet_width = 100000.0\nsheet_height = 100000.0\n",
    )
    .unwrap();
    let out = d.path().join("out");
    let o = run_job(d.path(), &job, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let model = read_obj(&out.join("model.obj"));
    let mut given = read_obj(&d.path().join("cap.obj"));
    given.vertices.iter_mut().for_each(|v| *v *= 1000.0);
    let planarity = Stats::of(&quality::planarity(&model));
    let closeness = Stats::of(&quality::closeness(
        &model,
        &MeshSurface::new(&given).unwrap(),
    ));
    let folds = Stats::of(&quality::angle_defects(&model));
    let coverage = model.area() / given.area();
    let diagonal = given.bbox().diagonal();
    // Cut by the vertical curtain through the square outline: nothing reaches past it.
    let reach = model
        .vertices
        .iter()
        .map(|p| p.x.abs().max(p.y.abs()) - HALF * 1000.0)
        .fold(f64::NEG_INFINITY, f64::max);
    let trimmed = model.faces.iter().filter(|f| f.len() != 4).count();
    eprintln!(
        "cap 40 × 40 trimmed: {} faces ({trimmed} not quads), coverage {coverage:.5}, planarity \
         {:.2e}, closeness mean {:.2e} max {:.2e}, angle-sum defect {:.2e}, reach past the \
         outline {reach:.3} mm",
        model.faces.len(),
        planarity.max,
        closeness.mean,
        closeness.max,
        folds.max
    );
    // Planar panels within the closeness band of the curved cap have a little more area than
    // the triangles inscribed in it; an overlap would show as more.
    assert!((0.995..=1.005).contains(&coverage), "{coverage}");
    assert!(reach <= 1e-6 * diagonal, "{reach}");
    assert!(trimmed > 0, "boundary panels are cut");
    assert!(planarity.max <= 1e-5, "{planarity:?}");
    assert!(folds.max <= 1e-2, "folded panels: {folds:?}");
    assert!(closeness.mean <= 1e-3, "{closeness:?}");
    assert!(closeness.max <= 5e-3, "{closeness:?}");
    // panels.csv: one row per face of model.obj, n_vertices as in the OBJ.
    let csv = std::fs::read_to_string(out.join("panels.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (face, n) = (col("face"), col("n_vertices"));
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), model.faces.len());
    for r in &rows {
        let f: usize = r[face].parse().unwrap();
        assert_eq!(r[n].parse::<usize>().unwrap(), model.faces[f].len());
    }
    let report = read_report(&out);
    assert_eq!(report["tolerances"]["coverage"], 0.995);
    assert!(report["trim"]["cut"].as_u64().unwrap() > 0);
}
