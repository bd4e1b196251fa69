//! Fitting a smooth surface to a large design mesh and tracing a principal-line net on it:
//! prints mesh size, control grid, fit deviation, net size and planarity, time and peak memory.
//!
//! The mesh is an irregular tessellation (jittered grid, random diagonals) of the default
//! canopy wave with about 200,000 triangles; the net is traced at 240 mm for about 10,000
//! panels. `-- --faces N` changes the triangle count; `-- --facade` fits the torus patch
//! instead (steep, so over a harmonic parametrisation of the mesh).

mod common;
use common::peak_memory_mb;
use panelize::math::Real;
use panelize::mesh::PolyMesh;
use panelize::model::{PrincipalOptions, principal_grid};
use panelize::quality::{self, Stats};
use panelize::surfaces::{
    FitOptions, FittedSurface, ParametricSurface, Torus, TorusParams, Wave, WaveParams, curvature,
};
use std::time::Instant;

fn rnd(seed: &mut u64) -> Real {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as Real / (1u64 << 53) as Real
}

/// Jittered `n × m` grid of parameter points (a fifth of a cell at most), random diagonals.
fn irregular(s: &dyn ParametricSurface, n: usize, m: usize) -> PolyMesh {
    let mut seed = 1;
    let ([u0, u1], [v0, v1]) = s.domain();
    let mut vertices = Vec::with_capacity((n + 1) * (m + 1));
    for j in 0..=m {
        for i in 0..=n {
            let jit = |k: usize, max: usize, seed: &mut u64| {
                if k > 0 && k < max {
                    0.2 * (2.0 * rnd(seed) - 1.0)
                } else {
                    0.0
                }
            };
            let a = i as Real + jit(i, n, &mut seed);
            let b = j as Real + jit(j, m, &mut seed);
            vertices.push(s.eval(
                u0 + (u1 - u0) * a / n as Real,
                v0 + (v1 - v0) * b / m as Real,
            ));
        }
    }
    let id = |i: usize, j: usize| j * (n + 1) + i;
    let mut faces = Vec::with_capacity(2 * n * m);
    for j in 0..m {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if rnd(&mut seed) < 0.5 {
                faces.extend([vec![a, b, c], vec![a, c, d]]);
            } else {
                faces.extend([vec![a, b, d], vec![b, c, d]]);
            }
        }
    }
    PolyMesh::new(vertices, faces)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let faces: usize = args
        .iter()
        .position(|a| a == "--faces")
        .and_then(|k| args.get(k + 1)?.parse().ok())
        .unwrap_or(200_000);
    // `--facade`: the torus patch instead, steep enough for the harmonic parametrisation.
    let facade = args.iter().any(|a| a == "--facade");
    let wave: Box<dyn ParametricSurface> = if facade {
        Box::new(Torus::new(TorusParams::default()).unwrap())
    } else {
        Box::new(
            Wave::new(WaveParams {
                amplitude: 2500.0,
                wavelength_x: 40000.0,
                wavelength_y: 80000.0,
                ..Default::default()
            })
            .unwrap(),
        )
    };
    // 30 m × 20 m: cells in the same ratio.
    let m = ((faces as Real / 3.0).sqrt()).round() as usize;
    let n = (1.5 * m as Real).round() as usize;
    let mesh = irregular(wave.as_ref(), n, m);

    let t0 = Instant::now();
    let fit = FittedSurface::fit(&mesh, &FitOptions::default()).unwrap();
    let t_fit = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let opts = PrincipalOptions {
        edge_length: 240.0,
        seed: Some(fit.seed()),
        ..Default::default()
    };
    let net = fit.trim(&principal_grid(&fit, &opts).unwrap().mesh);
    let t_net = t1.elapsed().as_secs_f64();
    let s = fit.summary();
    let planarity = Stats::of(&quality::planarity(&net));
    // Curvature check at a few points: principal directions against the exact wave.
    let mut worst: Real = 0.0;
    let mut seed = 7;
    for _ in 0..1000 {
        let ([u0, u1], [v0, v1]) = wave.domain();
        let (u, v) = (
            u0 + (u1 - u0) * (0.02 + 0.96 * rnd(&mut seed)),
            v0 + (v1 - v0) * (0.02 + 0.96 * rnd(&mut seed)),
        );
        let t = curvature::at(wave.as_ref(), u, v).unwrap();
        let (a, b) = fit.uv_of(&t.point);
        let f = curvature::at(&fit, a, b).unwrap();
        if (t.k1 - t.k2).abs() > 0.1 * t.k1.abs().max(t.k2.abs()) {
            let fd = if t.normal.dot(&f.normal) < 0.0 {
                f.principal[1]
            } else {
                f.principal[0]
            };
            let c = t.principal[0].dot(&fd).abs().min(1.0);
            worst = worst.max(c.acos().to_degrees());
        }
    }
    println!(
        "fit: mesh V={} F={} -> {}x{} control spans over its {}, deviation max {:.2e} mean {:.2e} \
         of the diagonal, principal directions within {worst:.3}°; fit {t_fit:.3}s",
        mesh.vertices.len(),
        mesh.faces.len(),
        s.spans[0],
        s.spans[1],
        s.projection,
        s.max_relative(),
        s.mean_relative()
    );
    println!(
        "principal net on the fit: F={} max_planarity={:.2e} mean={:.2e}; trace {t_net:.3}s; \
         fit+trace {:.3}s peak_mem={:.0}MB",
        net.faces.len(),
        planarity.max,
        planarity.mean,
        t_fit + t_net,
        peak_memory_mb()
    );
}
