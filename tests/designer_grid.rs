//! A designer's plain x/y grid over a spherical cap, in metres, given as `model.init` with the
//! cap as a triangle design mesh: not conjugate, so the net must slide along the surface as a
//! whole. Re-measured from the written files against the given mesh.

mod common;
use common::*;
use panelize::quality::{self, Stats};
use panelize::surfaces::MeshSurface;
use std::fmt::Write;
use std::path::Path;

/// Sphere radius and half the plan width, metres: a deep cap (its corners 26° from the top).
const RADIUS: f64 = 18.0;
const HALF: f64 = 12.0;

fn cap_z(x: f64, y: f64) -> f64 {
    (RADIUS * RADIUS - x * x - y * y).sqrt() - (RADIUS * RADIUS - 2.0 * HALF * HALF).sqrt()
}

/// An `n × n` x/y grid on the cap as OBJ, quads or split into triangles.
fn cap_obj(path: &Path, n: usize, triangles: bool) {
    let mut s = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (
                -HALF + 2.0 * HALF * i as f64 / n as f64,
                -HALF + 2.0 * HALF * j as f64 / n as f64,
            );
            writeln!(s, "v {x:.9} {y:.9} {:.9}", cap_z(x, y)).unwrap();
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i + 1;
            let (b, c, d) = (a + 1, a + n + 2, a + n + 1);
            if triangles {
                writeln!(s, "f {a} {b} {c}\nf {a} {c} {d}").unwrap();
            } else {
                writeln!(s, "f {a} {b} {c} {d}").unwrap();
            }
        }
    }
    std::fs::write(path, s).unwrap();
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
