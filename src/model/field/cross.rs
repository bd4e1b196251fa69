//! A smooth cross field (four directions at right angles at every vertex), aligned with the
//! principal curvature directions where the surface is clearly anisotropic and smooth through
//! umbilic and flat regions, where it takes whatever its surroundings impose. Quads along a
//! principal cross field are conjugate, so they start nearly planar.
//!
//! A cross at angle `θ` in a vertex's frame is the complex number `u = e^{4iθ}`, which is the
//! same for all four of its directions. The field minimises
//! `Σ_edges |u_i − r_ij u_j|² + Σ_i λ_i |u_i − a_i|²`, where `r_ij` carries a cross from `j`'s
//! frame into `i`'s across the edge and `a_i` is the principal cross, weighted by the square of
//! the curvature anisotropy: one sparse Hermitian solve (the project's Cholesky), globally
//! optimal, with singularities wherever the field's turning forces them.

use super::Prepared;
use crate::math::{Real, Vec3};
use crate::solver::linsolve::SpdSolver;

/// How strongly the principal directions pull, against smoothness (one per edge), at a vertex
/// whose anisotropy is the reference one (the 75th percentile): as strong as one edge, so the
/// field follows the principal directions wherever they are clear and is smooth elsewhere.
const ALIGNMENT: Real = 1.0;
/// Pull of the principal directions at most, in reference units: a few sharp vertices do not
/// dominate.
const MAX_PULL: Real = 4.0;
/// A vanishing pull everywhere, so that a surface without any anisotropy still has one
/// solution.
const ANCHOR: Real = 1e-6;

/// The angle of a direction `d` in the frame `(t, n × t)`.
fn angle_in(d: &Vec3, n: &Vec3, t: &Vec3) -> Real {
    let b = n.cross(t);
    d.dot(&b).atan2(d.dot(t))
}

/// One representative direction of the cross at every vertex (the others are it turned by
/// right angles about the normal), unit and tangent.
pub fn cross_field(mesh: &Prepared, forms: &[[Real; 3]]) -> Result<Vec<Vec3>, String> {
    let n = mesh.points.len();
    // The principal cross of each vertex as e^{4iφ} and the anisotropy |k1 − k2|.
    let mut target = vec![(1.0, 0.0); n];
    let mut anisotropy = vec![0.0; n];
    for (i, f) in forms.iter().enumerate() {
        let (x, y) = (f[0] - f[2], 2.0 * f[1]);
        let r = x.hypot(y);
        if r > 0.0 && r.is_finite() {
            let (c2, s2) = (x / r, y / r);
            target[i] = (c2 * c2 - s2 * s2, 2.0 * c2 * s2);
            anisotropy[i] = r;
        }
    }
    let mut sorted: Vec<Real> = anisotropy.iter().copied().filter(|a| *a > 0.0).collect();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let reference = sorted
        .get(sorted.len() * 3 / 4)
        .copied()
        .unwrap_or(1.0)
        .max(Real::MIN_POSITIVE);
    let pull: Vec<Real> = anisotropy
        .iter()
        .map(|a| ALIGNMENT * (a / reference).powi(2).min(MAX_PULL) + ANCHOR)
        .collect();
    // Lower-triangular pattern of the real form: unknowns (re, im) per vertex; the complex
    // entry c = x + iy of row i, column j is the block [[x, −y], [y, x]].
    let mut col_ptr = vec![0usize];
    let mut rows = Vec::new();
    let mut values = Vec::new();
    let mut rhs = vec![0.0; 2 * n];
    for j in 0..n {
        let mut later: Vec<usize> = mesh.neighbours[j]
            .iter()
            .copied()
            .filter(|&i| i > j)
            .collect();
        later.sort_unstable();
        let degree = mesh.neighbours[j].len() as Real;
        let diag = degree + pull[j];
        let blocks: Vec<(usize, Real, Real)> = later
            .iter()
            .map(|&i| {
                let e = mesh.points[j] - mesh.points[i];
                let ai = angle_in(&e, &mesh.normals[i], &mesh.tangents[i]);
                let aj = angle_in(&e, &mesh.normals[j], &mesh.tangents[j]);
                let phase = 4.0 * (ai - aj);
                (i, -phase.cos(), -phase.sin())
            })
            .collect();
        // Column 2j.
        rows.push(2 * j);
        values.push(diag);
        for &(i, x, y) in &blocks {
            rows.push(2 * i);
            values.push(x);
            rows.push(2 * i + 1);
            values.push(y);
        }
        col_ptr.push(rows.len());
        // Column 2j + 1.
        rows.push(2 * j + 1);
        values.push(diag);
        for &(i, x, y) in &blocks {
            rows.push(2 * i);
            values.push(-y);
            rows.push(2 * i + 1);
            values.push(x);
        }
        col_ptr.push(rows.len());
        rhs[2 * j] = pull[j] * target[j].0;
        rhs[2 * j + 1] = pull[j] * target[j].1;
    }
    let mut solver = SpdSolver::new(2 * n, col_ptr, rows)?;
    solver.factor(&values)?;
    if !solver.solve(&mut rhs) {
        return Err("the cross-field system could not be solved".into());
    }
    Ok((0..n)
        .map(|i| {
            let theta = rhs[2 * i + 1].atan2(rhs[2 * i]) / 4.0;
            let t = mesh.tangents[i];
            let b = mesh.normals[i].cross(&t);
            t * theta.cos() + b * theta.sin()
        })
        .collect())
}
