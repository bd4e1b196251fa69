//! The real architectural quad mesh (1,633 quads laid along a conjugate network of a freeform
//! roof, max planarity 0.0137 as given), used as its own design surface with nothing but the
//! mesh and its unit in the job: the defaults must do.

mod common;
use common::*;
use panelize::math::{Real, Vec3};
use panelize::mesh::PolyMesh;
use panelize::quality::{self, Stats};
use panelize::surfaces::MeshSurface;
use std::fmt::Write;
use std::path::Path;

/// The roof as given in `samples/inspired-roof.off` (metres), in millimetres.
fn roof_mm() -> PolyMesh {
    let text = std::fs::read_to_string(root().join("samples/inspired-roof.off")).unwrap();
    let mut words = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .flat_map(|l| l.split_whitespace())
        .skip(1);
    let mut next = || words.next().unwrap().parse::<Real>().unwrap();
    let (nv, nf) = (next() as usize, next() as usize);
    next();
    let vertices = (0..nv)
        .map(|_| Vec3::new(next(), next(), next()) * 1000.0)
        .collect();
    let faces = (0..nf)
        .map(|_| {
            let n = next() as usize;
            (0..n).map(|_| next() as usize).collect()
        })
        .collect();
    PolyMesh {
        vertices,
        faces,
        grid: None,
    }
}

fn write_off(path: &Path, m: &PolyMesh) {
    let mut s = format!("OFF\n{} {} 0\n", m.vertices.len(), m.faces.len());
    for v in &m.vertices {
        writeln!(s, "{:.6} {:.6} {:.6}", v.x, v.y, v.z).unwrap();
    }
    for f in &m.faces {
        let idx: Vec<String> = f.iter().map(|i| i.to_string()).collect();
        writeln!(s, "{} {}", f.len(), idx.join(" ")).unwrap();
    }
    std::fs::write(path, s).unwrap();
}

/// Runs the job `[surface] mesh = "roof.off"` (plus `unit`) on `given` (millimetres) and checks
/// the bars from the written files against the given mesh: max planarity ≤ 1e-5, mean
/// closeness ≤ 1e-3 and max ≤ 5e-3 of the bbox diagonal, no folded panel, exit 0.
fn passes_with_defaults(name: &str, given: &PolyMesh, unit: &str) {
    let dir = tempfile::tempdir().unwrap();
    let scale = if unit == "m" { 1e-3 } else { 1.0 };
    let mut file = given.clone();
    file.vertices.iter_mut().for_each(|v| *v *= scale);
    write_off(&dir.path().join("roof.off"), &file);
    let job = dir.path().join("roof.toml");
    std::fs::write(
        &job,
        format!("[surface]\nmesh = \"roof.off\"\nunit = \"{unit}\"\n"),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run_job(dir.path(), &job, &out);
    assert_eq!(code(&o), 0, "{name}: {}", text(&o));
    let model = read_obj(&out.join("model.obj"));
    assert_eq!(model.faces.len(), given.faces.len(), "{name}");
    let planarity = Stats::of(&quality::planarity(&model));
    let closeness = Stats::of(&quality::closeness(
        &model,
        &MeshSurface::new(given).unwrap(),
    ));
    let defects = Stats::of(&quality::angle_defects(&model));
    let report = read_report(&out);
    eprintln!(
        "{name}: max planarity {:.3e}, closeness mean {:.3e} max {:.3e}, angle-sum defect \
         {:.1e}, solve {:.2} s",
        planarity.max, closeness.mean, closeness.max, defects.max, report["timings"]["solve_s"]
    );
    assert!(
        planarity.max <= 1e-5,
        "{name}: planarity {:.3e}",
        planarity.max
    );
    assert!(
        closeness.mean <= 1e-3 && closeness.max <= 5e-3,
        "{name}: closeness {closeness:?}"
    );
    assert!(
        defects.max <= 1e-2,
        "{name}: panels folded, max angle-sum defect {:.3e}",
        defects.max
    );
}

#[test]
fn real_roof_mesh_becomes_planar_and_stays_close_with_the_defaults() {
    passes_with_defaults("real roof (metres)", &roof_mm(), "m");
}

/// The same roof as another office would hand it over: in millimetres, turned 30° about the
/// vertical and moved off the origin, with CAD round-off noise of 1e-4 of its diagonal on every
/// vertex.
#[test]
fn real_roof_moved_and_noisy_in_millimetres_passes_with_the_defaults() {
    let mut m = roof_mm();
    let diagonal = m.bbox().diagonal();
    let (s, c) = 30f64.to_radians().sin_cos();
    let mut seed = 7u64;
    let mut noise = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as Real / (1u64 << 53) as Real - 0.5) * 2e-4 * diagonal
    };
    for v in &mut m.vertices {
        let (x, y) = (c * v.x - s * v.y, s * v.x + c * v.y);
        *v = Vec3::new(
            x + 52_000.0 + noise(),
            y - 17_000.0 + noise(),
            v.z + 3_500.0 + noise(),
        );
    }
    passes_with_defaults("real roof (mm, moved, noisy)", &m, "mm");
}
