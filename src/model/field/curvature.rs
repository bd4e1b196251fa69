//! Curvature on a triangle mesh: per vertex a tangent frame and the second fundamental form
//! fitted to the vertex's neighbourhood, so the layout needs no smooth chart of the surface.

use super::Prepared;
use crate::math::{Real, Vec3};
use nalgebra::{Matrix5, Vector5};

/// A unit tangent perpendicular to `n`: the world axis least aligned with it, projected.
pub fn tangent_of(n: &Vec3) -> Vec3 {
    let a = if n.x.abs() < 0.6 {
        Vec3::x()
    } else if n.y.abs() < 0.6 {
        Vec3::y()
    } else {
        Vec3::z()
    };
    (a - n * n.dot(&a)).normalize()
}

/// The second fundamental form `[l, m, n]` (the matrix `[[l, m], [m, n]]` in the vertex's
/// frame `(t, n × t)`) of every vertex, from a weighted least-squares quadric
/// `z = a x² + b x y + c y² + d x + e y` over the vertices within two rings (three where two
/// give fewer than twelve): wide enough to average out triangulation noise at a vertex, narrow
/// enough to keep the shape at the scale of a panel.
pub fn second_forms(mesh: &Prepared) -> Vec<[Real; 3]> {
    let n = mesh.points.len();
    let mut out = vec![[0.0; 3]; n];
    let mut mark = vec![usize::MAX; n];
    let mut ring: Vec<usize> = Vec::new();
    for i in 0..n {
        ring.clear();
        mark[i] = i;
        let mut frontier = vec![i];
        for depth in 0..3 {
            let mut next = Vec::new();
            for &v in &frontier {
                for &w in &mesh.neighbours[v] {
                    if mark[w] != i {
                        mark[w] = i;
                        ring.push(w);
                        next.push(w);
                    }
                }
            }
            frontier = next;
            if depth >= 1 && ring.len() >= 12 {
                break;
            }
        }
        if ring.len() < 5 {
            continue;
        }
        let p = mesh.points[i];
        let nrm = mesh.normals[i];
        let t = mesh.tangents[i];
        let b = nrm.cross(&t);
        let scale = ring
            .iter()
            .map(|&w| (mesh.points[w] - p).norm_squared())
            .fold(0.0, Real::max)
            .max(Real::MIN_POSITIVE);
        let mut ata = Matrix5::<Real>::zeros();
        let mut atz = Vector5::<Real>::zeros();
        for &w in &ring {
            let d = mesh.points[w] - p;
            let (x, y, z) = (d.dot(&t), d.dot(&b), d.dot(&nrm));
            let weight = (-(x * x + y * y) / scale).exp();
            let row = Vector5::new(x * x, x * y, y * y, x, y);
            ata += row * row.transpose() * weight;
            atz += row * (z * weight);
        }
        // Scaled so the normal equations are well conditioned at any unit.
        let Some(sol) = ata.cholesky().map(|c| c.solve(&atz)) else {
            continue;
        };
        let (a, bb, c, dx, dy) = (sol[0], sol[1], sol[2], sol[3], sol[4]);
        let g = (1.0 + dx * dx + dy * dy).powf(1.5);
        if a.is_finite() && bb.is_finite() && c.is_finite() {
            out[i] = [2.0 * a / g, bb / g, 2.0 * c / g];
        }
    }
    out
}
