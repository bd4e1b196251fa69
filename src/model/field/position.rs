//! A position field (Jakob et al. 2015, "Instant field-aligned meshes"): at every vertex the
//! nearest point of a square lattice of the panel size, the lattice turned with the cross field
//! and slid so that neighbouring vertices' lattices agree. Where two neighbours' lattice points
//! coincide they become one net vertex; where they are one lattice step apart, a net edge.

use super::Prepared;
use crate::math::{Real, Vec3};

/// The direction among `q`'s four turns about `n` nearest to `reference`.
pub fn turned_towards(q: &Vec3, n: &Vec3, reference: &Vec3) -> Vec3 {
    let t = n.cross(q);
    let (a, b) = (reference.dot(q), reference.dot(&t));
    if a.abs() >= b.abs() {
        if a >= 0.0 { *q } else { -q }
    } else if b >= 0.0 {
        t
    } else {
        -t
    }
}

/// The lattice point `o + h (i q + j t)` nearest `p` (in the tangent plane), and `(i, j)`.
pub fn nearest_lattice_point(o: &Vec3, q: &Vec3, t: &Vec3, h: Real, p: &Vec3) -> (Vec3, [i64; 2]) {
    let d = p - o;
    let i = (d.dot(q) / h).round();
    let j = (d.dot(t) / h).round();
    (o + q * (i * h) + t * (j * h), [i as i64, j as i64])
}

/// A point between two vertices on both tangent planes as nearly as possible: the midpoint
/// moved along each normal to lie on the other's plane, averaged.
pub fn middle(pi: &Vec3, ni: &Vec3, pj: &Vec3, nj: &Vec3) -> Vec3 {
    let m = (pi + pj) * 0.5;
    let a = m - ni * ni.dot(&(m - pi));
    let b = m - nj * nj.dot(&(m - pj));
    (a + b) * 0.5
}

/// The lattice points of `i` and `j` nearest their edge's middle, and the lattice steps from
/// `i`'s own point to that point, and from `j`'s (in `i`'s axes); `q_j` already turned to
/// agree with `q_i`.
#[allow(clippy::too_many_arguments)]
pub fn agreeing_points(
    pi: &Vec3,
    ni: &Vec3,
    qi: &Vec3,
    oi: &Vec3,
    pj: &Vec3,
    nj: &Vec3,
    qj: &Vec3,
    oj: &Vec3,
    h: Real,
) -> (Vec3, Vec3, [i64; 2], [i64; 2]) {
    let m = middle(pi, ni, pj, nj);
    let ti = ni.cross(qi);
    let tj = nj.cross(qj);
    let (a, si) = nearest_lattice_point(oi, qi, &ti, h, &m);
    // `j`'s point nearest `i`'s, not nearest the middle: where the middle lies half way
    // between lattice points the two would round apart.
    let (b, sj) = nearest_lattice_point(oj, qj, &tj, h, &a);
    (a, b, si, sj)
}

/// The position field at spacing `h`: Gauss-Seidel sweeps in which each vertex takes the
/// average of its neighbours' agreeing lattice points, in its tangent plane, and then the
/// lattice point of the result nearest itself.
pub fn position_field(mesh: &Prepared, cross: &[Vec3], h: Real, sweeps: usize) -> Vec<Vec3> {
    let n = mesh.points.len();
    let mut o: Vec<Vec3> = mesh.points.clone();
    // The first sweep goes breadth-first and takes only neighbours already placed, so the
    // lattice is laid out consistently from one vertex outwards; a lattice origin that moves
    // with the point (every vertex its own origin) is a fixed point of the averaging and
    // would never settle into one lattice.
    let order = breadth_first(mesh);
    let mut placed = vec![false; n];
    for sweep in 0..sweeps.max(1) {
        for &i in &order {
            let (pi, ni, qi) = (mesh.points[i], mesh.normals[i], cross[i]);
            let mut sum = o[i];
            let mut weight = if sweep == 0 { 0.0 } else { 1.0 };
            for &j in &mesh.neighbours[i] {
                if sweep == 0 && !placed[j] {
                    continue;
                }
                let qj = turned_towards(&cross[j], &mesh.normals[j], &qi);
                let (a, b, _, _) = agreeing_points(
                    &pi,
                    &ni,
                    &qi,
                    &sum,
                    &mesh.points[j],
                    &mesh.normals[j],
                    &qj,
                    &o[j],
                    h,
                );
                sum = if weight == 0.0 {
                    b
                } else {
                    (a * weight + b) / (weight + 1.0)
                };
                weight += 1.0;
                sum -= ni * ni.dot(&(sum - pi));
            }
            let ti = ni.cross(&qi);
            o[i] = nearest_lattice_point(&sum, &qi, &ti, h, &pi).0;
            placed[i] = true;
        }
    }
    o
}

/// Vertices in breadth-first order from vertex 0, every component in turn.
pub fn breadth_first(mesh: &Prepared) -> Vec<usize> {
    let n = mesh.points.len();
    let mut seen = vec![false; n];
    let mut order = Vec::with_capacity(n);
    for s in 0..n {
        if seen[s] {
            continue;
        }
        seen[s] = true;
        let mut k = order.len();
        order.push(s);
        while k < order.len() {
            let v = order[k];
            k += 1;
            for &w in &mesh.neighbours[v] {
                if !seen[w] {
                    seen[w] = true;
                    order.push(w);
                }
            }
        }
    }
    order
}
