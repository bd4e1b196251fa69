//! Trimming boundary panels to the design boundary: prints the panels cut, the faces in the
//! net, the time and the largest planarity a cut gave a flat panel.
//!
//! - The built-in wave canopy (vertical curtain) under a flat-panel net turned 20° in plan
//!   and reaching past the boundary, sized so that about 1,000 panels cross it (the bar:
//!   under 0.1 s).
//! - The dome (curtain along the surface normals, found by closest points) with about as
//!   many boundary panels.

use panelize::math::Real;
use panelize::mesh::PolyMesh;
use panelize::model::trim::{design_curtain, trim};
use panelize::quality::polygon_planarity;
use panelize::surfaces::{
    Analytic, Builtin, Dome, DomeParams, Grown, ParametricSurface, Wave, WaveParams,
};
use std::time::Instant;

/// Runs per case; the best time is printed (the machine is shared).
const RUNS: usize = 5;

/// A net of flat panels over the grown domain: a `rows × cols` grid turned `angle` in the
/// parameter plane around the domain's centre (reaching its corners), each quad made flat by
/// moving its third corner onto the plane of the other three, so the bench measures the cut
/// and not the input.
fn turned_grid(s: &dyn ParametricSurface, rows: usize, cols: usize, angle: Real) -> PolyMesh {
    let ([u0, u1], [v0, v1]) = s.domain();
    let (cu, cv) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
    let (hu, hv) = (0.5 * (u1 - u0), 0.5 * (v1 - v0));
    let (sa, ca) = angle.sin_cos();
    // The turned grid's half sizes that still cover the domain's corners.
    let (au, av) = (hu * ca + hv * sa, hu * sa + hv * ca);
    let grid = PolyMesh::from_grid(rows, cols, |r, c| {
        let a = -au + 2.0 * au * c as Real / cols as Real;
        let b = -av + 2.0 * av * r as Real / rows as Real;
        s.eval(cu + ca * a - sa * b, cv + sa * a + ca * b)
    });
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for f in 0..grid.faces.len() {
        let p = grid.face_points(f);
        let Some(n) = (p[1] - p[0]).cross(&(p[3] - p[0])).try_normalize(1e-12) else {
            continue;
        };
        let q = p[2] - n * n.dot(&(p[2] - p[0]));
        let base = vertices.len();
        vertices.extend([p[0], p[1], q, p[3]]);
        faces.push((base..base + 4).collect());
    }
    PolyMesh::new(vertices, faces)
}

fn case(name: &str, builtin: Builtin, margin_mm: Real, (rows, cols): (usize, usize), angle: Real) {
    let design = Analytic::new(builtin.clone());
    let closed = design.periodic();
    let limits = builtin.regular_limits();
    let grown = Analytic::new(Grown::new(builtin.clone(), margin_mm, closed, limits));
    let net = turned_grid(grown.parametric(), rows, cols, angle);
    let curtain = design_curtain(&builtin, &grown, closed);
    let mut best = Real::INFINITY;
    let mut result = None;
    for _ in 0..RUNS {
        let t = Instant::now();
        let trimmed = trim(&net, &curtain, 0.0);
        best = best.min(t.elapsed().as_secs_f64());
        result = Some(trimmed);
    }
    let trimmed = result.expect("at least one run");
    let cut_planarity = (0..trimmed.mesh.faces.len())
        .filter(|&f| trimmed.cut[f])
        .map(|f| polygon_planarity(&trimmed.mesh.face_points(f)))
        .fold(0.0, Real::max);
    println!(
        "{name:<24} net {:>6} faces  cut {:>5}  outside {:>6}  time {:>7.4} s  max planarity of cut panels {:.1e}",
        net.faces.len(),
        trimmed.cut.iter().filter(|&&c| c).count(),
        trimmed.outside,
        best,
        cut_planarity
    );
}

fn main() {
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let run = |name: &str| filter.is_empty() || filter.iter().any(|f| name.contains(f.as_str()));
    let wave = Builtin::Wave(Wave::new(WaveParams::default()).expect("default wave"));
    let dome = Builtin::Dome(Dome::new(DomeParams::default()).expect("default dome"));
    if run("wave") {
        // Cells of about 150 mm over the 30 m x 20 m canopy: about 1,000 cross its edge.
        case(
            "wave, vertical curtain",
            wave,
            180.0,
            (215, 292),
            20f64.to_radians(),
        );
    }
    if run("dome") {
        // 500 azimuth columns: 500 panels cross each of the two rims.
        case("dome, normal curtain", dome, 1500.0, (500, 40), 0.0);
    }
}
