//! A designer's x/y grid whose lines follow asymptotic directions, given as `model.init` with
//! the surface as a triangle design mesh (in metres): over the egg-crate surface
//! z = sin(2πx/10)·sin(2πy/10) the x and y directions are asymptotic along the lines x, y = 0,
//! 5, 10, … m, and over the hyperbolic paraboloid z = xy/10 everywhere. No planar-quad mesh
//! lies close to such a grid, so the run must end with exit 1 (the input is valid: never 2),
//! a report that names the cause and the panels, and no folded panel in what it wrote
//! (re-measured from `model.obj`), never exit 0 with a folded panel.

mod common;
use common::*;
use panelize::quality::{self, Stats};

fn egg_crate(x: f64, y: f64) -> f64 {
    let k = std::f64::consts::TAU / 10.0;
    (k * x).sin() * (k * y).sin()
}

fn hypar(x: f64, y: f64) -> f64 {
    x * y / 10.0
}

/// Runs the grid `n × n` over `z` as design mesh + `model.init` with the defaults (one sheet
/// holds every panel, so the time is the layout's, not the nesting's) and checks the outcome.
fn check_asymptotic_grid(name: &str, n: usize, range: (f64, f64), z: fn(f64, f64) -> f64) {
    let d = tempfile::tempdir().unwrap();
    grid_obj(&d.path().join("surface.obj"), 2 * n, range, z, true);
    grid_obj(&d.path().join("grid.obj"), n, range, z, false);
    let job = d.path().join("grid.toml");
    std::fs::write(
        &job,
        "[surface]\nmesh = \"surface.obj\"\nunit = \"m\"\n[model]\nkind = \"pq\"\n\
         init = \"grid.obj\"\n[fabrication]\nsheet_width = 100000.0\nsheet_height = 100000.0\n",
    )
    .unwrap();
    let out = d.path().join("out");
    // Not quiet: the message printed is checked too.
    let o = panelize(d.path(), &["run", job.to_str().unwrap(), "--out", "out"]);
    let t = text(&o);
    assert_eq!(code(&o), 1, "{name}: {t}");
    assert!(t.contains("asymptotic directions"), "{name}: {t}");
    let report = read_report(&out);
    assert_eq!(report["ok"], false, "{name}");
    assert_eq!(report["for_fabrication"], false, "{name}");
    let misses = report["misses"].as_array().unwrap();
    assert!(
        misses.iter().any(|m| m["figure"] == "planarity"),
        "{name}: {misses:?}"
    );
    let diagnosis = report["diagnosis"].as_str().unwrap();
    assert!(
        diagnosis.contains("the layout follows asymptotic directions")
            && diagnosis.contains("P-")
            && diagnosis.contains("principal"),
        "{name}: {diagnosis}"
    );
    assert!(out.join("previews/conjugacy.png").is_file(), "{name}");
    // The panel schedule says so too.
    let csv = std::fs::read_to_string(out.join("panels.csv")).unwrap();
    assert!(
        csv.starts_with("status,") && csv.contains("\nNOT FOR FABRICATION,"),
        "{name}"
    );
    // Re-measured from the file: no corner of any panel turns against its normal, and no
    // angle-sum defect of a fold (folds of such grids measured 1.6 rad; the skew but unfolded
    // quads left here, planarity up to 5e-2, have up to 0.15 rad).
    let model = read_obj(&out.join("model.obj"));
    assert_eq!(model.faces.len(), n * n, "{name}");
    let folded = panelize::solver::convexity::folded_faces(&model.faces, &model.vertices);
    let defect = Stats::of(&quality::angle_defects(&model));
    let planarity = Stats::of(&quality::planarity(&model));
    eprintln!(
        "{name} {n} × {n}: exit 1, planarity max {:.2e}, angle-sum defect max {:.2e}, folded {folded}",
        planarity.max, defect.max
    );
    assert_eq!(folded, 0, "{name}: folded panels were written");
    assert!(defect.max < 0.5, "{name}: {defect:?}");
    let reported = report["figures"]["angle_sum_defect"]["max"]
        .as_f64()
        .unwrap();
    assert!(
        (reported - defect.max).abs() <= 1e-6 * (1.0 + defect.max),
        "{name}"
    );
}

#[test]
fn an_egg_crate_grid_ends_with_exit_1_naming_the_asymptotic_cause_and_no_fold() {
    check_asymptotic_grid("egg crate", 40, (0.0, 20.0), egg_crate);
}

#[test]
fn a_hypar_grid_along_its_rulings_ends_with_exit_1_and_no_fold() {
    check_asymptotic_grid("hypar", 40, (-10.0, 10.0), hypar);
}
