//! A position field (Jakob et al. 2015, "Instant field-aligned meshes"): at every vertex the
//! nearest point of a square lattice of the panel size, the lattice turned with the cross field
//! and slid so that neighbouring vertices' lattices agree. Where two neighbours' lattice points
//! coincide they become one net vertex; where they are one lattice step apart, a net edge.

use super::Prepared;
use crate::math::{Real, Vec3};

/// Largest move of a sweep, in panel sizes, below which the position field has settled.
const SETTLED: Real = 1e-9;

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

/// `x` to the nearest integer (ties to even) by adding and taking away 1.5 · 2⁵²: `round` is a
/// library call on baseline x86-64 and was a fifth of the position field's time.
fn round(x: Real) -> Real {
    const SHIFT: Real = 6_755_399_441_055_744.0;
    if x.abs() < 1e15 {
        (x + SHIFT) - SHIFT
    } else {
        x.round()
    }
}

/// The lattice point `o + h (i q + j t)` nearest `p` (in the tangent plane), and `(i, j)`.
pub fn nearest_lattice_point(o: &Vec3, q: &Vec3, t: &Vec3, h: Real, p: &Vec3) -> (Vec3, [i64; 2]) {
    let d = p - o;
    let i = round(d.dot(q) / h);
    let j = round(d.dot(t) / h);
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
    agreeing_at(&m, [qi, &ti], oi, [qj, &tj], oj, h)
}

/// [`agreeing_points`] from the edge's middle `m` and both lattices' axes, which do not
/// change between sweeps.
fn agreeing_at(
    m: &Vec3,
    axes_i: [&Vec3; 2],
    oi: &Vec3,
    axes_j: [&Vec3; 2],
    oj: &Vec3,
    h: Real,
) -> (Vec3, Vec3, [i64; 2], [i64; 2]) {
    let (a, si) = nearest_lattice_point(oi, axes_i[0], axes_i[1], h, m);
    // `j`'s point nearest `i`'s, not nearest the middle: where the middle lies half way
    // between lattice points the two would round apart.
    let (b, sj) = nearest_lattice_point(oj, axes_j[0], axes_j[1], h, &a);
    (a, b, si, sj)
}

/// Per vertex, for each neighbour `j`: the edge's middle and `j`'s lattice axes turned to
/// agree with the vertex's, as the sweeps use them (fixed by the mesh and the cross field).
struct Edges {
    start: Vec<usize>,
    to: Vec<usize>,
    middle: Vec<Vec3>,
    axes: Vec<[Vec3; 2]>,
}

impl Edges {
    fn new(mesh: &Prepared, cross: &[Vec3]) -> Edges {
        let mut e = Edges {
            start: vec![0],
            to: Vec::new(),
            middle: Vec::new(),
            axes: Vec::new(),
        };
        for i in 0..mesh.points.len() {
            let (pi, ni, qi) = (mesh.points[i], mesh.normals[i], cross[i]);
            for &j in &mesh.neighbours[i] {
                let (pj, nj) = (mesh.points[j], mesh.normals[j]);
                let qj = turned_towards(&cross[j], &nj, &qi);
                e.to.push(j);
                e.middle.push(middle(&pi, &ni, &pj, &nj));
                e.axes.push([qj, nj.cross(&qj)]);
            }
            e.start.push(e.to.len());
        }
        e
    }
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
    let edges = Edges::new(mesh, cross);
    let tangents: Vec<Vec3> = (0..n).map(|i| mesh.normals[i].cross(&cross[i])).collect();
    for sweep in 0..sweeps.max(1) {
        let mut moved: Real = 0.0;
        for &i in &order {
            let (pi, ni, qi) = (mesh.points[i], mesh.normals[i], cross[i]);
            let ti = tangents[i];
            let mut sum = o[i];
            let mut weight = if sweep == 0 { 0.0 } else { 1.0 };
            for k in edges.start[i]..edges.start[i + 1] {
                let j = edges.to[k];
                if sweep == 0 && !placed[j] {
                    continue;
                }
                let [qj, tj] = &edges.axes[k];
                let (a, b, _, _) =
                    agreeing_at(&edges.middle[k], [&qi, &ti], &sum, [qj, tj], &o[j], h);
                sum = if weight == 0.0 {
                    b
                } else {
                    (a * weight + b) / (weight + 1.0)
                };
                weight += 1.0;
                sum -= ni * ni.dot(&(sum - pi));
            }
            let next = nearest_lattice_point(&sum, &qi, &ti, h, &pi).0;
            moved = moved.max((next - o[i]).norm());
            o[i] = next;
            placed[i] = true;
        }
        // Settled: a sweep that moves nothing leaves every later sweep the same.
        if sweep > 0 && moved <= SETTLED * h {
            break;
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
