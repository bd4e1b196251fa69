//! Unrolling, certifying, splitting and nesting 1,000 strips with 101 rulings each (half on
//! cylinders, half on cones, a tenth of them longer than the sheet so they are split), then
//! writing `strips.dxf` and `strips.csv` into memory. Prints the size, the best time of a few
//! runs (the machine is shared) as wall and CPU time, the figures and the peak memory. The bar: under 1 s for the
//! fabrication stage.

use panelize::export::dxf::DxfOptions;
use panelize::export::strips::{strips_csv, strips_dxf_string};
use panelize::fabricate::unroll::{StripInput, StripSettings, fabricate_strips};
use panelize::math::{Real, Vec3};
use std::time::Instant;

#[path = "common/mod.rs"]
mod common;

const STRIPS: usize = 1000;
const RULINGS: usize = 101;
const RUNS: usize = 3;

/// CPU time of this process so far (user + system), seconds: on a shared machine the wall
/// time also counts the time other processes held the cores.
fn cpu_seconds() -> Real {
    // SAFETY: getrusage only writes into the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return Real::NAN;
    }
    let t = |v: libc::timeval| v.tv_sec as Real + v.tv_usec as Real * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

/// Strip `k`: on a cylinder (even `k`) or a cone (odd `k`), 250-400 mm wide, 1.5-3.5 m long;
/// every tenth one 7 m long, more than the 4 m sheet.
fn strip(k: usize) -> StripInput {
    let n = RULINGS - 1;
    let f = (k % 17) as Real / 17.0;
    let long = k % 10 == 3;
    let length = if long { 7000.0 } else { 1500.0 + 2000.0 * f };
    let width = 250.0 + 150.0 * f;
    let (a, b): (Vec<Vec3>, Vec<Vec3>) = if k.is_multiple_of(2) {
        let r = 3000.0 + 100.0 * (k % 13) as Real;
        (0..=n)
            .map(|i| {
                let t = length / r * i as Real / n as Real;
                let p = Vec3::new(r * t.cos(), r * t.sin(), 0.0);
                (p, p + Vec3::new(0.0, 0.0, width))
            })
            .unzip()
    } else {
        // Cone with apex at the origin, half-angle 40°, strip between slant distances.
        let alpha: Real = 40f64.to_radians();
        let rho = 6000.0 + 50.0 * (k % 11) as Real;
        let sweep = length / (rho * alpha.sin());
        (0..=n)
            .map(|i| {
                let t = sweep * i as Real / n as Real;
                let g = Vec3::new(alpha.sin() * t.cos(), alpha.sin() * t.sin(), -alpha.cos());
                (g * rho, g * (rho + width))
            })
            .unzip()
    };
    StripInput {
        id: format!("S-{k}"),
        a,
        b,
        marks: None,
    }
}

fn main() {
    let strips: Vec<StripInput> = (0..STRIPS).map(strip).collect();
    let settings = StripSettings::default();
    let (mut best, mut best_cpu) = (Real::INFINITY, Real::INFINITY);
    let mut fab = None;
    for _ in 0..RUNS {
        let (t, c) = (Instant::now(), cpu_seconds());
        let f = fabricate_strips(&strips, &settings).expect("strips fabricate");
        best = best.min(t.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(cpu_seconds() - c);
        fab = Some(f);
    }
    let fab = fab.expect("at least one run");
    let t = Instant::now();
    let dxf = strips_dxf_string(&fab, &DxfOptions::default()).expect("dxf");
    let csv = strips_csv(&fab, true);
    let write = t.elapsed().as_secs_f64();
    let max = |f: fn(&panelize::fabricate::unroll::UnrolledStrip) -> Real| {
        fab.strips.iter().map(f).fold(0.0, Real::max)
    };
    println!(
        "strips: {} strips x {} rulings -> {} pieces on {} sheets ({:.1} % used)",
        STRIPS,
        RULINGS,
        fab.pieces.len(),
        fab.layout.sheets.len(),
        100.0 * fab.layout.utilisation()
    );
    println!(
        "unroll + certify + split + nest: {best:.3} s wall, {best_cpu:.3} s CPU (best of {RUNS}; bar 1 s); write DXF {:.1} MB + CSV {:.1} kB: {write:.3} s",
        dxf.len() as Real / 1e6,
        csv.len() as Real / 1e3
    );
    println!(
        "max unroll distortion {:.2e}, max development mismatch {:.2e} mm, max developability {:.2e} deg",
        max(|s| s.unroll_distortion_max),
        max(|s| s.development_mismatch),
        max(|s| s.developability_max_deg)
    );
    println!("peak memory: {:.1} MB", common::peak_memory_mb());
}
