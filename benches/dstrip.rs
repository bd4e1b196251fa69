//! D-strip solve: a 100-curve model with 64 control points per curve, from floor-slab
//! sections of a freeform tower (the default surface of revolution, half a turn), control
//! points jittered by 2 % of their spacing, optimised to max strip developability 0.001° with
//! the sections held in their slab planes. Prints the problem size, iterations, the figures,
//! time and peak memory (the bar: under 5 s to max developability ≤ 0.01° and mean closeness
//! ≤ 1e-3 of the bbox diagonal).

#[path = "common/mod.rs"]
mod common;

use panelize::math::{Real, Vec3};
use panelize::model::dstrip::{self, StripSettings, init::from_sections};
use panelize::surfaces::{Analytic, Builtin, BuiltinParams, RevolutionParams, Surface};
use std::time::Instant;

fn main() {
    let params = BuiltinParams {
        revolution: RevolutionParams::default(),
        ..Default::default()
    };
    let surface = Analytic::new(Builtin::from_name("revolution", &params).expect("built-in"));
    let (curves, control) = (100, 64);
    let (z0, z1) = (300.0, 17700.0);
    let heights: Vec<Real> = (0..curves)
        .map(|k| z0 + (z1 - z0) * k as Real / (curves - 1) as Real)
        .collect();
    let t = Instant::now();
    let (mut model, planes) =
        from_sections(surface.parametric(), Vec3::z(), &heights, control).expect("sections");
    let init_s = t.elapsed().as_secs_f64();
    let spacing = (model.curves[0][1] - model.curves[0][0]).norm();
    let mut seed: u64 = 7;
    for c in &mut model.curves {
        for p in c.iter_mut() {
            for k in 0..3 {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let r = (seed >> 11) as Real / (1u64 << 53) as Real - 0.5;
                p[k] += 0.04 * spacing * r;
            }
        }
    }
    let settings = StripSettings::default();
    let us = model.sample_parameters(5);
    let start = model
        .developability_deg(&us)
        .concat()
        .into_iter()
        .fold(0.0, Real::max);
    let t = Instant::now();
    let out = dstrip::solve(&model, &surface, &planes, &settings).expect("solve");
    let solve_s = t.elapsed().as_secs_f64();
    let figures = out.model.figures(&surface, 5);
    let get = |name: &str| {
        figures
            .iter()
            .find(|f| f.0 == name)
            .map(|f| f.1)
            .unwrap_or_default()
    };
    let (dev, close) = (get("strip_developability_deg"), get("closeness"));
    println!(
        "dstrip tower: curves={curves} control_points={control} unknowns={} strips={} \
         start_developability={start:.2e}deg iterations={} converged={} \
         developability max={:.2e}deg mean={:.2e}deg closeness mean={:.2e} max={:.2e} \
         fairness mean={:.2e} init={init_s:.3}s solve={solve_s:.3}s peak_mem={:.0}MB \
         (bbox diagonal {:.0} mm)",
        3 * curves * control,
        out.model.strips(),
        out.history.len(),
        out.converged,
        dev.max,
        dev.mean,
        close.mean,
        close.max,
        get("strip_fairness").mean,
        common::peak_memory_mb(),
        surface.bbox().diagonal(),
    );
}
