//! Conical meshes and node axes: prints size, iterations, residuals, time and peak memory.
//!
//! - Conical optimisation of a principal-line mesh of about 100 x 100 quads on the freeform
//!   wave, and of a jittered 100 x 100 torus grid (its parameter lines are principal), each
//!   followed by cone axes, the exact offset and the beam layout.
//! - Node-axis optimisation of a 20,000-triangle mesh.

mod common;
use common::peak_memory_mb;
use panelize::fabricate::{self, axes};
use panelize::job::Job;
use panelize::math::{Real, Vec3};
use panelize::mesh::PolyMesh;
use panelize::model::{PrincipalOptions, principal_grid};
use panelize::pipeline::design_surface;
use panelize::quality::{self, Stats};
use panelize::solver::testing::{Patch, Rng, Torus, jitter};
use panelize::solver::{Silent, SolverSettings, axes::AxisSettings, optimise};
use panelize::surfaces::Surface;
use std::path::Path;
use std::time::Instant;

/// Face distance of the offsets (mm).
const OFFSET_MM: Real = 150.0;

fn max_of(v: impl IntoIterator<Item = Real>) -> Real {
    v.into_iter().fold(0.0, Real::max)
}

fn conical(name: &str, mesh: &PolyMesh, surface: &dyn Surface) {
    let settings = SolverSettings::default();
    let c0 = max_of(quality::conical_defects(mesh).iter().map(|d| d.1));
    let t = Instant::now();
    let out = match optimise(
        mesh,
        surface,
        &settings,
        panelize::solver::conical::conical_problem(mesh, &settings),
        &mut Silent,
    ) {
        Ok(o) => o,
        Err(e) => {
            println!("{name}: solver error: {e}");
            return;
        }
    };
    let solve = t.elapsed().as_secs_f64();
    let m = &out.mesh;
    let t = Instant::now();
    let a = axes::cone_axes(m);
    let offset = axes::offset_mesh(m, &a, OFFSET_MM);
    let layers = t.elapsed().as_secs_f64();
    let t = Instant::now();
    // Cut at the clearance: this benchmark times the layout and measures twist; whether the
    // default section fits this mesh's shortest boundary beams is the clash figure's business.
    let settings = fabricate::BeamSettings {
        setback: fabricate::SetbackRule::Clearance,
        ..Default::default()
    };
    let beams = fabricate::layout_beams(m, &a, &settings);
    let beam_s = t.elapsed().as_secs_f64();
    let planarity = max_of(quality::planarity(m));
    let cone = max_of(quality::conical_defects(m).iter().map(|d| d.1));
    let closeness = Stats::of(&quality::closeness(m, surface));
    let (off_err, off_angle) = match &offset {
        Ok(o) => {
            let e = quality::offset_errors(m, o, OFFSET_MM);
            (max_of(e.iter().map(|x| x.0)), max_of(e.iter().map(|x| x.1)))
        }
        Err(_) => (Real::NAN, Real::NAN),
    };
    // A layout the beams do not fit (setbacks longer than a short boundary beam) is said, not
    // printed as a NaN twist.
    let twist = match &beams {
        Ok(b) => b
            .figures()
            .first()
            .map_or("none".to_string(), |f| format!("{:.2e}deg", f.1.max)),
        Err(e) => format!("(no beam layout: {e})"),
    };
    println!(
        "{name}: V={} F={} start_conical={c0:.2e} iterations={} termination={:?} max_planarity={planarity:.2e} max_conical={cone:.2e}rad closeness mean={:.2e} max={:.2e} offset_error={off_err:.2e} normal_angle={off_angle:.2e}rad beam_twist_interior={twist} solve={solve:.3}s axes+offset={layers:.3}s beams={beam_s:.3}s total={:.3}s peak_mem={:.0}MB",
        m.vertices.len(),
        m.faces.len(),
        out.history.len(),
        out.termination,
        closeness.mean,
        closeness.max,
        solve + layers + beam_s,
        peak_memory_mb()
    );
}

fn wave_principal() {
    let toml = "[surface]\nbuiltin = \"wave\"\n[surface.wave]\namplitude = 2500.0\nwavelength_x = 40000.0\nwavelength_y = 80000.0\n";
    let job = Job::parse(toml, Path::new("bench.toml"), Path::new(".")).unwrap();
    let design = design_surface(&job).unwrap();
    let param = design.surface.parametric().unwrap();
    let t = Instant::now();
    let init = principal_grid(
        param,
        &PrincipalOptions {
            edge_length: 250.0,
            ..Default::default()
        },
    )
    .unwrap();
    println!(
        "wave principal net: {} faces traced in {:.3}s",
        init.mesh.faces.len(),
        t.elapsed().as_secs_f64()
    );
    conical(
        "conical wave principal",
        &init.mesh,
        design.surface.surface(),
    );
}

fn torus_grid(n: usize) {
    let s = Torus::patch(30.0 * n as Real, 12.0 * n as Real, 1.2);
    let mut m = s.grid(n, n);
    jitter(&mut m, 0.01, 77);
    conical(&format!("conical torus {n}x{n} jittered 1%"), &m, &s);
}

/// A triangulated height field, `n` x `n` cells of two triangles, plan jittered by 10 %.
fn triangle_mesh(n: usize) -> PolyMesh {
    let h = 1500.0;
    let side = h * n as Real;
    let rng = std::cell::RefCell::new(Rng::new(5));
    let r = || 2.0 * rng.borrow_mut().next_f64() - 1.0;
    let z = |x: Real, y: Real| {
        0.12 * side
            * (std::f64::consts::PI * x / side).sin()
            * (std::f64::consts::PI * y / side).sin()
            + 0.03 * side * (5.0 * x / side).cos()
    };
    let mut m = PolyMesh::from_grid(n, n, |i, j| {
        let (mut x, mut y) = (i as Real * h, j as Real * h);
        if i > 0 && i < n && j > 0 && j < n {
            x += 0.1 * h * r();
            y += 0.1 * h * r();
        }
        Vec3::new(x, y, z(x, y))
    });
    m.faces = m
        .faces
        .iter()
        .enumerate()
        .flat_map(|(k, f)| {
            if k % 2 == 0 {
                [vec![f[0], f[1], f[2]], vec![f[0], f[2], f[3]]]
            } else {
                [vec![f[0], f[1], f[3]], vec![f[1], f[2], f[3]]]
            }
        })
        .collect();
    m.grid = None;
    m
}

fn node_axes(n: usize) {
    let m = triangle_mesh(n);
    let naive = axes::area_weighted_normals(&m);
    let twist = |a: &[Vec3]| {
        max_of(m.edges().iter().map(|&(i, j)| {
            quality::beam_twist(&m.vertices[i], &m.vertices[j], &a[i], &a[j]).to_degrees()
        }))
    };
    let t = Instant::now();
    match panelize::solver::axes::optimise_node_axes(&m, &naive, &AxisSettings::default()) {
        Ok(out) => println!(
            "node axes on {} triangles ({} nodes, {} beams): max twist {:.3}deg with vertex normals -> {:.3}deg optimised ({:.2}x), {} iterations, {:.3}s, peak_mem={:.0}MB",
            m.faces.len(),
            m.vertices.len(),
            m.edges().len(),
            twist(&naive),
            twist(&out.axes),
            twist(&naive) / twist(&out.axes),
            out.iterations,
            t.elapsed().as_secs_f64(),
            peak_memory_mb()
        ),
        Err(e) => println!("node axes: {e}"),
    }
}

fn main() {
    wave_principal();
    torus_grid(100);
    node_axes(100);
}
