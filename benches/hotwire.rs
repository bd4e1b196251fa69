//! Hot-wire G-code for 100 moulds: hyperbolic-paraboloid strips of 101 rulings each, checked
//! against the design surface (17 closest points per ruling), planned for the LinuxCNC XYUV
//! profile and formatted as G-code, `rulings.csv` and `moulds.csv` in memory. Prints the size,
//! the best time of a few runs (the machine is shared), the figures and the peak memory. The
//! bar: under 1 s for the 100 moulds.

use panelize::export::gcode::{mould_gcode, moulds_csv, rulings_csv};
use panelize::fabricate::hotwire::{HotwireSettings, MachineProfile, RuledStripInput, plan_moulds};
use panelize::math::{Real, Vec3};
use panelize::surfaces::{Analytic, Hypar, HyparParams};
use std::time::Instant;

#[path = "common/mod.rs"]
mod common;

const MOULDS: usize = 100;
const RULINGS: usize = 101;
const RUNS: usize = 3;
/// `z = x·y / C` over 4 m × 0.5 m, cut in 100 strips along x.
const C: Real = 2000.0;
const HX: Real = 2000.0;
const HY: Real = 250.0;

fn strip(k: usize) -> RuledStripInput {
    let x0 = -HX + 2.0 * HX * k as Real / MOULDS as Real;
    let w = 2.0 * HX / MOULDS as Real;
    RuledStripInput {
        rulings: (0..RULINGS)
            .map(|i| {
                let x = x0 + w * i as Real / (RULINGS - 1) as Real;
                [Vec3::new(x, -HY, -x * HY / C), Vec3::new(x, HY, x * HY / C)]
            })
            .collect(),
    }
}

fn main() {
    let surface = Analytic::new(
        Hypar::new(HyparParams {
            span_x: 2.0 * HX,
            span_y: 2.0 * HY,
            rise: HX * HY / C,
            height: 0.0,
        })
        .unwrap(),
    );
    let strips: Vec<RuledStripInput> = (0..MOULDS).map(strip).collect();
    let profile = MachineProfile::builtin("linuxcnc-xyuv").unwrap();
    let settings = HotwireSettings::default();
    let mut best = Real::INFINITY;
    let mut bytes = 0;
    let mut plan = None;
    for _ in 0..RUNS {
        let t = Instant::now();
        let p = plan_moulds(&strips, Some(&surface), &profile, &settings).unwrap();
        let mut n = rulings_csv(&p).len() + moulds_csv(&p).len();
        for m in &p.moulds {
            n += mould_gcode(m, &profile).len();
        }
        best = best.min(t.elapsed().as_secs_f64());
        bytes = n;
        plan = Some(p);
    }
    let plan = plan.unwrap();
    let blocks: usize = plan.moulds.iter().map(|m| m.cut_count()).sum();
    let dev = plan
        .moulds
        .iter()
        .filter_map(|m| m.max_deviation_mm)
        .fold(0.0, Real::max);
    let rate = plan
        .moulds
        .iter()
        .map(|m| m.max_blocks_per_s)
        .fold(0.0, Real::max);
    println!(
        "hotwire: {MOULDS} moulds × {RULINGS} rulings, profile {}: {blocks} cutting blocks, {:.1} kB of G-code and CSV",
        profile.name,
        bytes as Real / 1024.0
    );
    println!(
        "  max wire deviation {dev:.3e} mm, at most {rate:.1} blocks/s at {} mm/min",
        profile.nominal_feed_mm_min
    );
    println!(
        "  time {best:.3} s (best of {RUNS}; bar < 1 s), peak memory {:.1} MB",
        common::peak_memory_mb()
    );
}
