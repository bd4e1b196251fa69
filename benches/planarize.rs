//! Planarisation benchmark: damped Gauss-Newton (guided projection) against a local-global
//! baseline on the same inputs. Prints size, iterations, residuals, time and peak memory.

mod common;
use common::peak_memory_mb;
use panelize::math::Real;
use panelize::mesh::PolyMesh;
use panelize::model::{PrincipalOptions, principal_grid};
use panelize::quality;
use panelize::solver::testing::{Patch, Torus, jitter, local_global};
use panelize::solver::{IterationRecord, Observer, SolverSettings, planarize};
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

/// Wall time from the solver call (setup and symbolic analysis included) to the first iteration
/// whose max planarity is within each bar.
struct BarClock<const N: usize> {
    start: Instant,
    bars: [Real; N],
    reached: [Option<Real>; N],
}

impl<const N: usize> Observer for BarClock<N> {
    fn on_iteration(&mut self, record: &IterationRecord) {
        for (bar, reached) in self.bars.iter().zip(&mut self.reached) {
            if reached.is_none() && record.max_planarity() <= *bar {
                *reached = Some(self.start.elapsed().as_secs_f64());
            }
        }
    }
}

fn run(name: &str, mesh: &PolyMesh, surface: &dyn Surface, settings: &SolverSettings) {
    let settings = settings.clone();
    let p0 = quality::planarity(mesh).into_iter().fold(0.0, Real::max);
    let t = Instant::now();
    let mut clock = BarClock {
        start: t,
        bars: [PLANARITY_BAR, BASELINE_TARGET],
        reached: [None; 2],
    };
    let out = match planarize(mesh, surface, &settings, &mut clock) {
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
    let [to_bar, ours_to_baseline_target] = clock.reached;
    // Setup (frame, projection, symbolic analysis) is what the iterations do not account for.
    let iterating: Real = out.history.iter().map(|r| r.seconds).sum();
    println!(
        "{name}: V={} F={} start_planarity={p0:.3e} iterations={iters} termination={:?} max_planarity={:.3e} closeness mean={:.3e} max={:.3e} time={secs:.3}s time_to_1e-5={} setup={:.3}s per_iteration={:.4}s peak_mem={:.0}MB non_convex_panels={nonconvex} max_angle_sum_defect={:.2e}",
        mesh.vertices.len(),
        mesh.faces.len(),
        out.termination,
        pl.max,
        cl.mean,
        cl.max,
        to_bar.map(|s| format!("{s:.3}s")).unwrap_or("-".into()),
        secs - iterating,
        iterating / iters.max(1) as Real,
        peak_memory_mb(),
        defects.iter().copied().fold(0.0, Real::max),
    );
    if std::env::args().any(|a| a == "--no-baseline") {
        return;
    }
    // The baseline runs toward the same bar; its history gives its time to the looser target.
    match local_global(
        mesh,
        surface,
        settings.closeness_weight,
        settings.fairness_weight,
        PLANARITY_BAR,
        BASELINE_MAX_ITERATIONS,
    ) {
        Ok(b) => {
            let time_to = |bar: Real| b.history.iter().find(|h| h.0 <= bar).map(|h| h.1);
            let (last_planarity, total) = b.history.last().copied().unwrap_or((Real::NAN, 0.0));
            let show = |t: Option<Real>| t.map_or("not reached".into(), |s| format!("{s:.3}s"));
            let ratio = |base: Option<Real>, ours: Option<Real>| match (base, ours) {
                (Some(b), Some(o)) => format!("{:.1}x", b / o),
                (None, Some(o)) => format!("> {:.1}x", total / o),
                _ => "-".into(),
            };
            println!(
                "  local-global baseline ({} iterations, {total:.3}s, ends at max planarity {last_planarity:.3e}): to {BASELINE_TARGET:.0e} {} vs {} (ratio {}); to {PLANARITY_BAR:.0e} {} vs {} (ratio {})",
                b.history.len(),
                show(time_to(BASELINE_TARGET)),
                show(ours_to_baseline_target),
                ratio(time_to(BASELINE_TARGET), ours_to_baseline_target),
                show(time_to(PLANARITY_BAR)),
                show(to_bar),
                ratio(time_to(PLANARITY_BAR), to_bar),
            );
        }
        Err(e) => println!("  local-global baseline failed: {e}"),
    }
}

/// The built-in wave surface of `form` on an `n`·1500 mm square with an `n`×`n` parameter
/// grid, jittered. The product form's grid is far from conjugate (a stress case: it becomes
/// planar only by folding panels); the translational form's grid is a conjugate network.
fn wave(n: usize, form: &str) -> (PolyMesh, panelize::pipeline::Design) {
    let side = n as Real * EDGE_MM;
    let wavelength = if form == "product" { side / 1.5 } else { side };
    let toml = format!(
        "[surface]\nbuiltin = \"wave\"\n[surface.wave]\nform = \"{form}\"\nspan_x = {side}\nspan_y = {side}\namplitude = {}\nwavelength_x = {wavelength}\nwavelength_y = {wavelength}\n",
        0.08 * side
    );
    let job = panelize::job::Job::parse(&toml, Path::new("bench.toml"), Path::new("."))
        .expect("bench job");
    let design = panelize::pipeline::design_surface(&job).expect("wave surface");
    let param = design.surface.parametric().expect("analytic");
    let mut m = panelize::model::param_grid(param, n, n);
    jitter(&mut m, JITTER, n as u64);
    (m, design)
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
        for form in ["translational", "product"] {
            let name = format!("{form} wave {n}x{n}");
            if want(&name) {
                let (m, design) = wave(n, form);
                run(
                    &name,
                    &m,
                    design.surface.surface(),
                    &SolverSettings::default(),
                );
            }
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
                    // The pipeline's defaults for a designer's layout that is no rectangular
                    // grid (the `Closeness::Anchored` settings of src/pipeline.rs).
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
