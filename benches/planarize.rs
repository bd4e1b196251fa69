//! Planarisation benchmark: damped Gauss-Newton (guided projection) against a local-global
//! baseline on the same inputs. Prints size, iterations, residuals, time and peak memory.

use panelize::math::Real;
use panelize::mesh::PolyMesh;
use panelize::model::{PrincipalOptions, principal_grid};
use panelize::quality;
use panelize::solver::testing::{HeightField, Patch, Torus, jitter, local_global};
use panelize::solver::{Silent, SolverSettings, planarize};
use panelize::surfaces::{MeshSurface, Surface};
use std::path::Path;
use std::time::Instant;

/// Planarity the baseline comparison is timed to (the baseline rarely gets much further).
const BASELINE_TARGET: Real = 5e-3;
/// The fabrication bar on max planarity.
const PLANARITY_BAR: Real = 1e-5;
/// Angle-sum defect (rad) above which a planar panel counts as folded or non-convex.
const NONCONVEX_DEFECT: Real = 1e-2;
/// Iteration cap of the baseline.
const BASELINE_MAX_ITERATIONS: usize = 300;
/// Jitter of the synthetic grids, as a fraction of the edge length.
const JITTER: Real = 0.02;
/// Edge length of the synthetic grids (mm).
const EDGE_MM: Real = 1500.0;

fn peak_memory_mb() -> Option<Real> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: Real = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn run(name: &str, mesh: &PolyMesh, surface: &dyn Surface, settings: &SolverSettings) {
    let settings = settings.clone();
    let p0 = quality::planarity(mesh).into_iter().fold(0.0, Real::max);
    let t = Instant::now();
    let out = match planarize(mesh, surface, &settings, &mut Silent) {
        Ok(o) => o,
        Err(e) => {
            println!("{name}: solver error: {e}");
            return;
        }
    };
    let secs = t.elapsed().as_secs_f64();
    let pl = quality::Stats::of(&quality::planarity(&out.mesh));
    let cl = quality::Stats::of(&quality::closeness(&out.mesh, surface));
    let iters = out.history.len();
    // Planar but folded or non-convex panels cannot be cut: count them.
    let defects = quality::angle_defects(&out.mesh);
    let nonconvex = defects.iter().filter(|&&d| d > NONCONVEX_DEFECT).count();
    let mut acc = 0.0;
    let to_bar = out.history.iter().find_map(|r| {
        acc += r.seconds;
        (r.max_planarity <= PLANARITY_BAR).then_some(acc)
    });
    let mut acc = 0.0;
    let ours_to_baseline_target = out.history.iter().find_map(|r| {
        acc += r.seconds;
        (r.max_planarity <= BASELINE_TARGET).then_some(acc)
    });
    println!(
        "{name}: V={} F={} start_planarity={p0:.3e} iterations={iters} termination={:?} max_planarity={:.3e} closeness mean={:.3e} max={:.3e} time={secs:.3}s time_to_1e-5={} per_iteration={:.4}s peak_mem={:.0}MB non_convex_panels={nonconvex} max_angle_sum_defect={:.2e}",
        mesh.vertices.len(),
        mesh.faces.len(),
        out.termination,
        pl.max,
        cl.mean,
        cl.max,
        to_bar.map(|s| format!("{s:.3}s")).unwrap_or("-".into()),
        secs / iters.max(1) as Real,
        peak_memory_mb().unwrap_or(Real::NAN),
        defects.iter().copied().fold(0.0, Real::max),
    );
    let t = Instant::now();
    match local_global(
        mesh,
        surface,
        settings.closeness_weight,
        settings.fairness_weight,
        BASELINE_TARGET,
        BASELINE_MAX_ITERATIONS,
    ) {
        Ok(b) => {
            let total = t.elapsed().as_secs_f64();
            let last = b.history.last().copied().unwrap_or((Real::NAN, total));
            let reached = (last.0 <= BASELINE_TARGET).then_some(last.1);
            let ours = ours_to_baseline_target
                .map(|s| format!("{s:.3}s"))
                .unwrap_or("-".into());
            match reached {
                Some(s) => println!(
                    "  local-global baseline: {BASELINE_TARGET:.0e} reached in {} iterations, {s:.3}s (guided projection: {ours}; ratio {:.1}x)",
                    b.history.len(),
                    ours_to_baseline_target.map(|o| s / o).unwrap_or(Real::NAN)
                ),
                None => println!(
                    "  local-global baseline: {BASELINE_TARGET:.0e} not reached in {} iterations ({total:.3}s, max planarity {:.3e}); guided projection reached it in {ours}",
                    b.history.len(),
                    last.0
                ),
            }
        }
        Err(e) => println!("  local-global baseline failed: {e}"),
    }
}

fn wave(n: usize) -> (PolyMesh, impl Surface) {
    let side = n as Real * EDGE_MM;
    let s = HeightField::wave(side, side, 0.08 * side);
    let mut m = s.grid(n, n);
    jitter(&mut m, JITTER, n as u64);
    (m, s)
}

fn torus(n: usize) -> (PolyMesh, impl Surface) {
    // Sized so the edges are about EDGE_MM long.
    let minor = n as Real * EDGE_MM / std::f64::consts::PI;
    let major = 2.5 * minor;
    let s = Torus::patch(major, minor, n as Real * EDGE_MM / (major + 0.5 * minor));
    let mut m = s.grid(n, n);
    jitter(&mut m, JITTER, 1000 + n as u64);
    (m, s)
}

fn main() {
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let want = |name: &str| filter.is_empty() || filter.iter().any(|f| name.contains(f.as_str()));
    for n in [100, 200] {
        let name = format!("wave {n}x{n}");
        if want(&name) {
            let (m, s) = wave(n);
            run(&name, &m, &s, &SolverSettings::default());
        }
        let name = format!("torus {n}x{n}");
        if want(&name) {
            let (m, s) = torus(n);
            run(&name, &m, &s, &SolverSettings::default());
        }
    }
    // What a user's run starts from: the built-in wave canopy's principal-line net (not a
    // parameter grid), jittered like the grids above.
    if want("wave principal") {
        let toml = "[surface]\nbuiltin = \"wave\"\n[surface.wave]\namplitude = 2500.0\nwavelength_x = 40000.0\nwavelength_y = 80000.0\n";
        let job = panelize::job::Job::parse(toml, Path::new("bench.toml"), Path::new("."))
            .expect("bench job");
        let design = panelize::pipeline::design_surface(&job).expect("wave surface");
        let param = design.surface.parametric().expect("analytic");
        // Edge lengths giving about 10,000 and 40,000 faces on the 30 m x 20 m canopy.
        for edge_length in [240.0, 120.0] {
            let opts = PrincipalOptions {
                edge_length,
                ..Default::default()
            };
            let name = format!("wave principal net {edge_length} mm");
            match principal_grid(param, &opts) {
                Ok(init) => {
                    let mut m = init.mesh;
                    jitter(&mut m, JITTER, 7);
                    run(
                        &name,
                        &m,
                        design.surface.surface(),
                        &SolverSettings::default(),
                    );
                }
                Err(e) => println!("{name}: {e}"),
            }
        }
    }
    // The shared data folder sits next to the crate; PANELIZE_BENCH_DATA overrides it.
    let dir = std::env::var_os("PANELIZE_BENCH_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let path = dir.join("inspired_mesh_quads_Conjugate.off");
    if want("off") {
        match std::fs::read_to_string(&path) {
            Ok(text) => match panelize::input::parse_off(&text, &path) {
                Ok(parsed) => match MeshSurface::new(&parsed.mesh) {
                    // The settings of tests/fixtures/real-roof.toml: a designer's mesh used as
                    // its own surface.
                    Ok(s) => run(
                        "off inspired_mesh_quads_Conjugate",
                        &parsed.mesh,
                        &s,
                        &SolverSettings {
                            closeness_floor: 1e-3,
                            convexity_weight: 1.0,
                            ..Default::default()
                        },
                    ),
                    Err(e) => println!("off: unusable surface {}: {e}", path.display()),
                },
                Err(e) => println!("off: cannot parse {}: {e}", path.display()),
            },
            Err(_) => println!("off: skipped, {} not found", path.display()),
        }
    }
}
