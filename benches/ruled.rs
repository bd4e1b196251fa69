//! Ruled strips on the freeform saddle roof (`samples/saddle-roof.toml`, an irregular triangle
//! mesh fitted with B-splines) with the strip count forced to 40 through `[model.ruled] strips`:
//! (1) the curvature analysis of the fitted surface (the Gaussian curvature grid, its negative
//! share and range, the positively curved regions) and (2) the initial model along the less
//! curved asymptotic family (which analyses the grid again and traces both families) and its
//! kink/closeness/fairness solve on the shared engine, as the ruled pipeline calls them. Prints
//! the mesh size, strip count, control points, iterations, max kink and max ruling deviation
//! before and after, the time per phase and peak memory. The bar: under 2 s for (1) + (2).

#[path = "common/mod.rs"]
mod common;

use panelize::job::Job;
use panelize::math::{Aabb, Real, Vec3};
use panelize::model::ruled::{self, init::RuledInit};
use panelize::pipeline::design_surface;
use panelize::surfaces::curvature::CurvatureGrid;
use std::path::Path;
use std::time::Instant;

const JOB: &str = "samples/saddle-roof.toml";
const STRIPS: i64 = 40;

/// The sample job with `[model.ruled] strips = STRIPS`, validated like any job file.
fn job() -> Job {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(JOB);
    let text = std::fs::read_to_string(&path).expect("sample job");
    let mut table: toml::Table = text.parse().expect("sample job parses");
    table["model"]["ruled"]
        .as_table_mut()
        .expect("[model.ruled]")
        .insert("strips".into(), toml::Value::Integer(STRIPS));
    let text = toml::to_string(&table).expect("job serialises");
    Job::parse(&text, &path, path.parent().expect("samples folder")).expect("job is valid")
}

fn main() {
    let job = job();
    let section = job.model.ruled.clone().unwrap_or_default();
    let tolerance = job.tolerances.ruling_deviation_mm.unwrap_or(1.0);

    let t = Instant::now();
    let design = design_surface(&job).expect("design surface");
    let fit_s = t.elapsed().as_secs_f64();
    let mesh = design.mesh.as_ref().expect("design mesh");
    let param = design.surface.parametric().expect("fitted surface");
    let surface = design.surface.surface();
    let init = RuledInit {
        tolerance_mm: tolerance,
        strips: section.strips,
        single_patch: section.single_patch,
        traced_curves: section.traced_curves,
        control_points: section.control_points,
        ..Default::default()
    };

    // (1) Curvature analysis, as `init::initial_model` starts it.
    let t = Instant::now();
    let grid = CurvatureGrid::sample(param, init.grid);
    let ([u0, u1], [v0, v1]) = param.domain();
    let pts: Vec<Vec3> = grid
        .samples
        .iter()
        .flatten()
        .map(|c| c.point)
        .chain([
            param.eval(u0, v0),
            param.eval(u1, v0),
            param.eval(u0, v1),
            param.eval(u1, v1),
        ])
        .collect();
    let diag = Aabb::from_points(&pts).map_or(0.0, |b| b.diagonal());
    let positive = grid.positive_regions(tolerance, diag);
    let negative = grid.negative_share();
    let [k_min, k_max] = grid
        .samples
        .iter()
        .flatten()
        .fold([Real::INFINITY, Real::NEG_INFINITY], |[a, b], c| {
            [a.min(c.gaussian), b.max(c.gaussian)]
        });
    let curvature_s = t.elapsed().as_secs_f64();

    // (2) Initial model and solve, as `pipeline/ruled.rs` calls them.
    let t = Instant::now();
    let (start, analysis) = ruled::init::initial_model(param, &init).expect("initial model");
    let init_s = t.elapsed().as_secs_f64();
    let settings = ruled::RuledSettings {
        max_iterations: job.solver.max_iterations,
        kink_target_deg: section.kink_target_deg,
        samples_per_span: section.samples_per_span,
        closeness_weight: section.closeness_weight,
        fairness_weight: section.fairness_weight,
        figure_samples_per_span: section.samples_per_span.max(5),
        figure_rulings: section.rulings,
        ..Default::default()
    };
    let t = Instant::now();
    let out = ruled::solve(&start, surface, &settings).expect("solve");
    let solve_s = t.elapsed().as_secs_f64();

    let us: Vec<Real> = (0..section.rulings)
        .map(|s| s as Real / (section.rulings - 1) as Real)
        .collect();
    let per_span = section.samples_per_span.max(5);
    let max = |m: &panelize::model::dstrip::StripModel, name: &str| {
        ruled::figures(m, surface, per_span, &us)
            .into_iter()
            .find(|f| f.0 == name)
            .map_or(Real::NAN, |f| f.1.max)
    };
    let solver_kink = |m: &panelize::model::dstrip::StripModel| {
        let samples = m.sample_parameters(settings.samples_per_span);
        ruled::kink_deg(m, &samples)
            .concat()
            .into_iter()
            .fold(0.0, Real::max)
    };
    let curves = out.model.curves.len();
    let control = out.model.control_count();
    println!(
        "ruled saddle-roof: mesh {} vertices, {} faces; fitted surface, curvature grid {n}×{n}: \
         K < 0 on {:.1} %, K in [{k_min:.3e}, {k_max:.3e}] /mm², {} positively curved regions",
        mesh.vertices.len(),
        mesh.faces.len(),
        100.0 * negative,
        positive.len(),
        n = grid.n,
    );
    println!(
        "  strips={} (forced by [model.ruled] strips = {STRIPS}; the tolerance {tolerance} mm \
         alone gives {}, lower bound {:.2}), rulings along family {}",
        out.model.strips(),
        (analysis.envelope_bound.max(analysis.lower_bound) - 1e-9)
            .ceil()
            .max(1.0),
        analysis.lower_bound,
        analysis.family,
    );
    println!(
        "  curves={curves} × control_points={control} = {} control points ({} unknowns), \
         iterations={} converged={} (solver's max kink at {} samples per span: {:.3e} deg -> \
         {:.3e} deg, target {:.0e} deg; iterate {} handed back)",
        curves * control,
        3 * curves * control,
        out.history.len(),
        out.converged,
        settings.samples_per_span,
        solver_kink(&start),
        solver_kink(&out.model),
        settings.kink_target_deg,
        out.chosen,
    );
    println!(
        "  max kink {:.3e} deg -> {:.3e} deg, max ruling deviation {:.3e} mm -> {:.3e} mm \
         ({} rulings per strip, 17 points each, against the design mesh)",
        max(&start, "ruled_kink_deg"),
        max(&out.model, "ruled_kink_deg"),
        max(&start, "ruling_deviation_mm"),
        max(&out.model, "ruling_deviation_mm"),
        section.rulings,
    );
    println!(
        "  time: fit {fit_s:.3} s (set-up, outside the bar); (1) curvature {curvature_s:.3} s; \
         (2) init {init_s:.3} s + solve {solve_s:.3} s; (1)+(2) {:.3} s (bar < 2 s); \
         peak memory {:.1} MB",
        curvature_s + init_s + solve_s,
        common::peak_memory_mb(),
    );
}
