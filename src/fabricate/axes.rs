//! Node axes, exact face offsets and curvatures from offsets.
//!
//! Node axes are plain `Vec<Vec3>`: one unit vector per vertex, on the side of the face normals
//! (faces wind counter-clockwise seen from the tip of the normal).
//!
//! - [`area_weighted_normals`]: the naive axes.
//! - [`cone_axes`]: the axes of a (near-)conical PQ mesh, for which the offset at constant face
//!   distance exists and every interior beam is torsion-free.
//! - [`offset_mesh`]: the offset along the axes that puts every face of a conical mesh at
//!   exactly distance `d` from its base face, with fold and collapse detection.
//! - [`offset_curvature`]: per-face mean and Gaussian curvature from a base mesh and a parallel
//!   offset (Steiner formula).
//!
//! For axes on meshes that are not conical (triangles, non-planar quads) see
//! [`crate::solver::axes::optimise_node_axes`].

use crate::fabricate::panels::panel_ids;
use crate::math::{Real, Vec3};
use crate::mesh::{PolyMesh, vector_area};
use crate::quality::fit_plane;
use crate::solver::axes::{AxisFreedom, minimise_twist};

pub use crate::mesh::area_weighted_normals;

/// Eigenvalues of the covariance of a vertex's face-normal tips at or below this fraction of
/// the largest one count as zero: the tips then lie on a line (two distinct normals, a
/// cylinder-like star) or coincide (one face, a flat star), and the axis keeps that freedom.
pub const TIP_RANK_TOLERANCE: Real = 1e-12;
/// Absolute floor of the same test (normals are unit vectors).
pub const TIP_RANK_FLOOR: Real = 1e-24;
/// Weight pulling the free boundary axes of [`cone_axes`] toward the bisector of their face
/// normals: only a tie-breaker where twist leaves freedom, small enough not to cost twist.
pub const CONE_AXIS_CLOSENESS: Real = 1e-8;

/// An offset is refused when `n_f · a_v` is at or below this for a face `f` at vertex `v`:
/// the axis is then (nearly) parallel to the face and the offset runs off to infinity.
pub const MIN_AXIS_COSINE: Real = 0.05;
/// A face collapses when its area (projected on the base face's normal), or the turn at one of
/// its convex corners, falls to this fraction of the base face's value; past that the face
/// folds.
pub const COLLAPSE_RATIO: Real = 1e-3;
/// Corners whose base angle has a sine below this (nearly straight or reflex) are left out of
/// the corner test.
pub const STRAIGHT_CORNER_SINE: Real = 0.05;

/// Why an offset could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OffsetError {
    /// The offset distance is zero or not finite.
    #[error("offset distance must be finite and non-zero, got {d}")]
    BadDistance {
        /// The distance given.
        d: Real,
    },
    /// The number of axes does not match the mesh.
    #[error("{got} node axes for {expected} vertices; give one axis per vertex")]
    AxisCount {
        /// Number of vertices.
        expected: usize,
        /// Number of axes given.
        got: usize,
    },
    /// A node axis is (nearly) parallel to one of its faces.
    #[error(
        "panel {panel}: the node axis at vertex {vertex} is nearly parallel to the panel \
         (n·a = {cosine:.3}); no offset exists there, check the axes' orientation"
    )]
    AxisTangent {
        /// ID of the panel.
        panel: String,
        /// 0-based face index.
        face: usize,
        /// Vertex index.
        vertex: usize,
        /// `n_f · a_v`.
        cosine: Real,
    },
    /// The offset folds or collapses a face.
    #[error(
        "panel {panel}: an offset of {d} folds or collapses the panel; the largest safe \
         offset in that direction is about {max_safe:.1} (same unit as the mesh); choose a smaller model.offset"
    )]
    Folded {
        /// ID of the panel that collapses first.
        panel: String,
        /// 0-based face index.
        face: usize,
        /// The offset distance asked for.
        d: Real,
        /// Magnitude of the offset (same sign as `d`) at which the first face collapses.
        max_safe: Real,
    },
}

/// Unit normal of every face: the least-squares plane's, oriented with the vector area.
fn face_normals(mesh: &PolyMesh) -> Vec<Vec3> {
    (0..mesh.faces.len())
        .map(|f| fit_plane(&mesh.face_points(f)).1)
        .collect()
}

/// Faces around every vertex.
fn vertex_faces(mesh: &PolyMesh) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new(); mesh.vertices.len()];
    for (f, face) in mesh.faces.iter().enumerate() {
        for &v in face {
            out[v].push(f);
        }
    }
    out
}

/// The cone axis at every vertex of a (near-)conical PQ mesh: the unit `a` with `n_f · a` the
/// same for every face `f` around the vertex — the normal of the plane through the tips of the
/// incident unit face normals (exact for three faces, least squares for four or more).
///
/// Where the faces leave freedom the axis keeps it: at a boundary vertex with two faces `a`
/// ranges over the plane `n_1 · a = n_2 · a` (so the interior beam ending there stays
/// torsion-free), at a corner with one face (or where all normals agree) it is free, and where
/// the normal tips lie on one line (cylinder-like stars) it ranges over a plane. Those remaining
/// freedoms are chosen together by a short run of the solver engine that minimises the
/// least-squares twist of the beams touching them, with a tiny pull toward the bisector of the
/// face normals as a tie-breaker.
///
/// On a conical mesh every beam whose two nodes are interior is therefore exactly torsion-free
/// (up to round-off), and so is every beam along an interior edge; beams along the boundary get
/// the minimised residual twist (zero where the boundary allows it, e.g. along the boundary
/// parallels and meridians of a surface of revolution). Axes point to the side of the face
/// normals. A vertex without faces gets `+z`.
pub fn cone_axes(mesh: &PolyMesh) -> Vec<Vec3> {
    let normals = face_normals(mesh);
    let incident = vertex_faces(mesh);
    let nv = mesh.vertices.len();
    let mut axes = vec![Vec3::z(); nv];
    let mut freedom = vec![AxisFreedom::Fixed; nv];
    for v in 0..nv {
        let ns: Vec<Vec3> = incident[v].iter().map(|&f| normals[f]).collect();
        if ns.is_empty() {
            continue;
        }
        let sum: Vec3 = ns.iter().sum();
        let m = if sum.norm() > 1e-12 {
            sum.normalize()
        } else {
            ns[0]
        };
        let mean = sum / ns.len() as Real;
        let mut cov = nalgebra::Matrix3::<Real>::zeros();
        for n in &ns {
            let d = n - mean;
            cov += d * d.transpose();
        }
        let eig = cov.symmetric_eigen();
        let mut order = [0, 1, 2];
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        let lambda = |k: usize| eig.eigenvalues[order[k]];
        let e = |k: usize| -> Vec3 { eig.eigenvectors.column(order[k]).into_owned() };
        let threshold = TIP_RANK_TOLERANCE * lambda(2).max(0.0) + TIP_RANK_FLOOR;
        let free_dim = 1 + (1..3).filter(|&k| lambda(k) <= threshold).count();
        let oriented = |a: Vec3| if a.dot(&m) < 0.0 { -a } else { a };
        match free_dim {
            1 => axes[v] = oriented(e(0)),
            2 => {
                let c = e(2);
                let p = m - c * c.dot(&m);
                axes[v] = if p.norm() > 1e-9 {
                    p.normalize()
                } else {
                    oriented(e(0))
                };
                freedom[v] = AxisFreedom::Plane(c);
            }
            _ => {
                axes[v] = m;
                freedom[v] = AxisFreedom::Free;
            }
        }
    }
    if freedom.iter().any(|f| *f != AxisFreedom::Fixed) {
        for (v, t) in extrapolated_targets(mesh, &axes, &freedom)
            .into_iter()
            .enumerate()
        {
            let t = match (t, freedom[v]) {
                (Some(t), AxisFreedom::Plane(c)) => Some(t - c * c.dot(&t)),
                (t, _) => t,
            };
            if let Some(t) = t.filter(|t| t.norm() > 1e-9 && t.dot(&axes[v]) > 0.0) {
                axes[v] = t.normalize();
            }
        }
        // Should the small solve fail, the bisector choices above are still valid cone axes.
        if let Ok(a) = minimise_twist(mesh, &axes, &freedom, CONE_AXIS_CLOSENESS) {
            axes = a;
        }
    }
    axes
}

/// Starting values (and tie-breaking targets) for the axes that keep freedom: the linear
/// extrapolation `2 a_w − a_w'` along every mesh polyline `v, w, w'` that runs from `v` into
/// determined axes (`w` interior of valence 4, `w'` opposite `v` in its ring), averaged; where
/// there is none (corners), the parallelogram rule `a_b1 + a_b2 − a_o` in the quads at `v`,
/// from the first pass. The bisector of the face normals alone would tilt a boundary axis
/// toward the interior by half a face, which the curvature from offsets would then show.
fn extrapolated_targets(
    mesh: &PolyMesh,
    axes: &[Vec3],
    freedom: &[AxisFreedom],
) -> Vec<Option<Vec3>> {
    let boundary = mesh.boundary_vertices();
    let rings = mesh.vertex_rings();
    let nv = mesh.vertices.len();
    let fixed = |v: usize| freedom[v] == AxisFreedom::Fixed;
    let mut target: Vec<Option<Vec3>> = vec![None; nv];
    for v in (0..nv).filter(|&v| !fixed(v)) {
        let mut sum = Vec3::zeros();
        let mut n = 0;
        for &w in &rings[v] {
            let rw = &rings[w];
            if boundary[w] || rw.len() != 4 || !fixed(w) {
                continue;
            }
            let Some(k) = rw.iter().position(|&x| x == v) else {
                continue;
            };
            let w2 = rw[(k + 2) % 4];
            if fixed(w2) {
                sum += 2.0 * axes[w] - axes[w2];
                n += 1;
            }
        }
        if n > 0 {
            target[v] = Some(sum / n as Real);
        }
    }
    let first = target.clone();
    let known = |v: usize| {
        if fixed(v) { Some(axes[v]) } else { first[v] }
    };
    for v in (0..nv).filter(|&v| !fixed(v) && first[v].is_none()) {
        let mut sum = Vec3::zeros();
        let mut n = 0;
        for face in mesh.faces.iter().filter(|f| f.len() == 4) {
            let Some(k) = face.iter().position(|&x| x == v) else {
                continue;
            };
            let (b1, o, b2) = (face[(k + 1) % 4], face[(k + 2) % 4], face[(k + 3) % 4]);
            if let (Some(a1), Some(ao), Some(a2)) = (known(b1), known(o), known(b2)) {
                sum += a1 + a2 - ao;
                n += 1;
            }
        }
        if n > 0 {
            target[v] = Some(sum / n as Real);
        }
    }
    target
}

/// Smallest `t > 0` with `a + b t + c t² = 0`, for `a > 0`; `None` if it stays positive.
fn first_root(a: Real, b: Real, c: Real) -> Option<Real> {
    let scale = a.abs() + b.abs() + c.abs();
    if c.abs() <= 1e-14 * scale {
        return (b < 0.0).then(|| -a / b);
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let roots = [q / c, if q != 0.0 { a / q } else { Real::INFINITY }];
    roots
        .into_iter()
        .filter(|t| *t > 0.0 && t.is_finite())
        .min_by(|x, y| x.total_cmp(y))
}

/// Coefficients `(α, β, γ)` of the projected vector area `n · A(P + t S) = α + β t + γ t²`
/// (the mixed term is `β = 2 A(P, S)`); `P` and `S` are centred first for accuracy.
fn area_quadratic(n: &Vec3, p: &[Vec3], s: &[Vec3]) -> (Real, Real, Real) {
    let k = p.len();
    let cp = p.iter().sum::<Vec3>() / k as Real;
    let cs = s.iter().sum::<Vec3>() / k as Real;
    let p: Vec<Vec3> = p.iter().map(|x| x - cp).collect();
    let s: Vec<Vec3> = s.iter().map(|x| x - cs).collect();
    let mut mixed = Vec3::zeros();
    for i in 0..k {
        let j = (i + 1) % k;
        mixed += p[i].cross(&s[j]) + s[i].cross(&p[j]);
    }
    (
        n.dot(&vector_area(&p)),
        0.5 * n.dot(&mixed),
        n.dot(&vector_area(&s)),
    )
}

/// The smallest `t > 0` at which the face `p + t s` collapses (see [`COLLAPSE_RATIO`]).
fn collapse_distance(n: &Vec3, p: &[Vec3], s: &[Vec3]) -> Option<Real> {
    let (a, b, c) = area_quadratic(n, p, s);
    let mut first = if a > 0.0 {
        first_root((1.0 - COLLAPSE_RATIO) * a, b, c)
    } else {
        None
    };
    let k = p.len();
    for i in 0..k {
        let (h, j) = ((i + k - 1) % k, (i + 1) % k);
        let (u, w) = (p[i] - p[h], p[j] - p[i]);
        let (du, dw) = (s[i] - s[h], s[j] - s[i]);
        let a = n.dot(&u.cross(&w));
        if a <= STRAIGHT_CORNER_SINE * u.norm() * w.norm() {
            continue;
        }
        let b = n.dot(&(u.cross(&dw) + du.cross(&w)));
        let c = n.dot(&du.cross(&dw));
        if let Some(t) = first_root((1.0 - COLLAPSE_RATIO) * a, b, c) {
            first = Some(first.map_or(t, |f: Real| f.min(t)));
        }
    }
    first
}

/// Offset of `mesh` along `axes` by `d`: vertex `v' = v + d · a_v / c_v` with `c_v` the mean
/// over the incident faces of `n_f · a_v`. For a conical planar mesh with its [`cone_axes`]
/// every offset face lies in the plane at distance exactly `d` from its base face (on the side
/// of the normals for `d > 0`). Topology and grid structure are kept.
///
/// Refused when an axis is nearly parallel to one of its faces ([`MIN_AXIS_COSINE`]), or when
/// some face would collapse or fold on the way from 0 to `d` (its projected area or a convex
/// corner's turn, both exact quadratics in the offset distance, falling to
/// [`COLLAPSE_RATIO`] of the base value — which also catches faces pushed through their focal
/// point); the error names the first face to collapse and the largest safe distance.
pub fn offset_mesh(mesh: &PolyMesh, axes: &[Vec3], d: Real) -> Result<PolyMesh, OffsetError> {
    let (off, folded) = offset_mesh_folding(mesh, axes, d)?;
    match folded.first() {
        Some(&(face, max_safe)) => Err(OffsetError::Folded {
            panel: panel_ids(mesh)[face].clone(),
            face,
            d,
            max_safe,
        }),
        None => Ok(off),
    }
}

/// [`offset_mesh`] that is not stopped by faces that fold or collapse: the offset as the axes
/// give it, and every face that folds or collapses on the way from 0 to `d` with the
/// distance at which it does, the first to fold first (ties by face). For a run that reports
/// the folded faces as an outcome of the design instead of stopping.
pub fn offset_mesh_folding(
    mesh: &PolyMesh,
    axes: &[Vec3],
    d: Real,
) -> Result<(PolyMesh, Vec<(usize, Real)>), OffsetError> {
    if !d.is_finite() || d == 0.0 {
        return Err(OffsetError::BadDistance { d });
    }
    let nv = mesh.vertices.len();
    if axes.len() != nv {
        return Err(OffsetError::AxisCount {
            expected: nv,
            got: axes.len(),
        });
    }
    let normals = face_normals(mesh);
    let ids = panel_ids(mesh);
    let mut sum = vec![0.0; nv];
    let mut count = vec![0usize; nv];
    for (f, face) in mesh.faces.iter().enumerate() {
        for &v in face {
            let cosine = normals[f].dot(&axes[v]);
            if cosine.is_nan() || cosine <= MIN_AXIS_COSINE {
                return Err(OffsetError::AxisTangent {
                    panel: ids[f].clone(),
                    face: f,
                    vertex: v,
                    cosine,
                });
            }
            sum[v] += cosine;
            count[v] += 1;
        }
    }
    let sign = d.signum();
    // Per vertex, the offset direction for a unit distance in the direction of `d`.
    let step: Vec<Vec3> = (0..nv)
        .map(|v| {
            if count[v] == 0 {
                axes[v] * sign
            } else {
                axes[v] * (sign * count[v] as Real / sum[v])
            }
        })
        .collect();
    let mut folded = Vec::new();
    for (f, face) in mesh.faces.iter().enumerate() {
        let p: Vec<Vec3> = face.iter().map(|&v| mesh.vertices[v]).collect();
        let s: Vec<Vec3> = face.iter().map(|&v| step[v]).collect();
        if let Some(t) = collapse_distance(&normals[f], &p, &s)
            && t <= d.abs()
        {
            folded.push((f, t));
        }
    }
    folded.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let vertices = (0..nv)
        .map(|v| mesh.vertices[v] + step[v] * d.abs())
        .collect();
    let off = PolyMesh {
        vertices,
        faces: mesh.faces.clone(),
        grid: mesh.grid,
    };
    Ok((off, folded))
}

/// Per-face mean and Gaussian curvature `(H, K)` from a base mesh and its offset at distance
/// `d` (same topology, faces parallel), by the Steiner formula `A(δ) = A (1 − 2δH + δ²K)`.
///
/// With `S = (offset − base) / d` per vertex (the face of the "Gauss image" mesh) and the
/// faces parallel, `A(F + δS) = A(F) + 2δ A(F, S) + δ² A(S)`, all areas measured in the base
/// face's plane (vector areas projected on its unit normal), so `H = −A(F, S) / A(F)` and
/// `K = A(S) / A(F)`.
///
/// Sign convention: `H` is positive where the surface bends toward its normals. A sphere of
/// radius `R` with normals pointing outward (offset outward for `d > 0`) has `H = −1/R` and
/// `K = 1/R²`; with inward normals `H = +1/R`. `K` does not depend on the orientation.
/// A cylinder of radius `R` has `K = 0` and `H = ∓1/(2R)` the same way.
pub fn offset_curvature(base: &PolyMesh, offset: &PolyMesh, d: Real) -> Vec<(Real, Real)> {
    (0..base.faces.len())
        .map(|f| {
            let p = base.face_points(f);
            let (_, n) = fit_plane(&p);
            let s: Vec<Vec3> = base.faces[f]
                .iter()
                .zip(&p)
                .map(|(&v, x)| (offset.vertices[v] - x) / d)
                .collect();
            let (a, two_mixed, a_s) = area_quadratic(&n, &p, &s);
            (-0.5 * two_mixed / a, a_s / a)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::{beam_twist, offset_errors};

    /// Surface of revolution `(ρ(t) cos θ, ρ(t) sin θ, z(t))`, `t ∈ [0, 1]` along the rows,
    /// `θ ∈ [0, span]` along the columns; normals point outward when `z' > 0`.
    fn revolution(
        rows: usize,
        cols: usize,
        span: Real,
        profile: impl Fn(Real) -> (Real, Real),
    ) -> PolyMesh {
        PolyMesh::from_grid(rows, cols, |r, c| {
            let (rho, z) = profile(r as Real / rows as Real);
            let th = span * c as Real / cols as Real;
            Vec3::new(rho * th.cos(), rho * th.sin(), z)
        })
    }

    fn vase(rows: usize, cols: usize) -> PolyMesh {
        revolution(rows, cols, 2.0, |t| (2.0 + 0.6 * (3.0 * t).sin(), 4.0 * t))
    }

    fn sphere_cap(rows: usize, cols: usize, r: Real) -> PolyMesh {
        revolution(rows, cols, 1.5, |t| {
            let phi = 1.2 - 0.9 * t;
            (r * phi.sin(), r * phi.cos())
        })
    }

    /// Faces none of whose vertices is on the boundary.
    fn interior_faces(m: &PolyMesh) -> Vec<usize> {
        let b = m.boundary_vertices();
        (0..m.faces.len())
            .filter(|&f| m.faces[f].iter().all(|&v| !b[v]))
            .collect()
    }

    /// Largest twist over edges with two faces and over edges with one.
    fn twists(m: &PolyMesh, axes: &[Vec3]) -> (Real, Real) {
        let ef = m.edge_faces();
        let mut e: Vec<_> = ef.iter().collect();
        e.sort();
        let (mut inner, mut outer): (Real, Real) = (0.0, 0.0);
        for ((i, j), fs) in e {
            let t = beam_twist(&m.vertices[*i], &m.vertices[*j], &axes[*i], &axes[*j]);
            if fs.len() == 2 {
                inner = inner.max(t);
            } else {
                outer = outer.max(t);
            }
        }
        (inner, outer)
    }

    #[test]
    fn revolution_mesh_is_conical_and_offsets_exactly() {
        let m = vase(12, 10);
        assert!(crate::quality::planarity(&m).iter().all(|&p| p < 1e-12));
        let axes = cone_axes(&m);
        let normals = face_normals(&m);
        for (f, face) in m.faces.iter().enumerate() {
            for &v in face {
                assert!((axes[v].norm() - 1.0).abs() < 1e-12);
                assert!(normals[f].dot(&axes[v]) > 0.9);
            }
        }
        let (inner, boundary) = twists(&m, &axes);
        let naive = twists(&m, &area_weighted_normals(&m));
        println!(
            "revolution twist: interior {inner:.2e} (area-weighted normals {:.2e}), \
             boundary {boundary:.2e} (area-weighted normals {:.2e})",
            naive.0, naive.1
        );
        assert!(inner < 1e-9, "{inner}");
        assert!(naive.0 > 1e-4);
        assert!(boundary <= naive.1);
        for d in [0.3, -0.2] {
            let off = offset_mesh(&m, &axes, d).unwrap();
            // `offset_errors` compares unsigned distances: give it |d|.
            let errs = offset_errors(&m, &off, d.abs());
            let dist = errs.iter().fold(0.0, |a: Real, e| a.max(e.0));
            let angle = errs.iter().fold(0.0, |a: Real, e| a.max(e.1));
            println!("offset {d}: distance error {dist:.2e}, normal angle {angle:.2e}");
            assert!(dist < 1e-9 && angle < 1e-9, "{dist} {angle}");
            // Offset faces lie on the side of the normals for d > 0.
            let (c0, n0) = fit_plane(&m.face_points(0));
            let (c1, _) = fit_plane(&off.face_points(0));
            assert!(((c1 - c0).dot(&n0) - d).abs() < 1e-9);
        }
        // Naive axes do not give a constant face distance.
        let off = offset_mesh(&m, &area_weighted_normals(&m), 0.3).unwrap();
        let worst = offset_errors(&m, &off, 0.3)
            .iter()
            .fold(0.0, |a: Real, e| a.max(e.1));
        assert!(worst > 1e-6);
    }

    #[test]
    fn sphere_cap_curvature() {
        let r = 5.0;
        let m = sphere_cap(40, 40, r);
        let axes = cone_axes(&m);
        let d = 0.05 * r;
        let off = offset_mesh(&m, &axes, d).unwrap();
        let hk = offset_curvature(&m, &off, d);
        let inner = interior_faces(&m);
        let (mut eh, mut ek): (Real, Real) = (0.0, 0.0);
        for &f in &inner {
            let (h, k) = hk[f];
            eh = eh.max((h * r + 1.0).abs());
            ek = ek.max((k * r * r - 1.0).abs());
        }
        let (mut bh, mut bk): (Real, Real) = (0.0, 0.0);
        for (h, k) in &hk {
            bh = bh.max((h * r + 1.0).abs());
            bk = bk.max((k * r * r - 1.0).abs());
        }
        println!(
            "sphere R={r}: interior faces relative error H {eh:.2e}, K {ek:.2e}; \
             all faces H {bh:.2e}, K {bk:.2e}"
        );
        assert!(eh < 0.02 && ek < 0.03, "{eh} {ek}");
        assert!(bh < 0.05 && bk < 0.1, "{bh} {bk}");
        // Inward offset of the same mesh: same curvatures.
        let off = offset_mesh(&m, &axes, -d).unwrap();
        let hk2 = offset_curvature(&m, &off, -d);
        for &f in &inner {
            assert!((hk2[f].0 - hk[f].0).abs() < 1e-9 && (hk2[f].1 - hk[f].1).abs() < 1e-9);
        }
    }

    #[test]
    fn cylinder_curvature() {
        let r = 3.0;
        let m = revolution(10, 30, 2.0, |t| (r, 6.0 * t));
        let axes = cone_axes(&m);
        let d = 0.2;
        let off = offset_mesh(&m, &axes, d).unwrap();
        let errs = offset_errors(&m, &off, d);
        assert!(errs.iter().all(|e| e.0 < 1e-9 && e.1 < 1e-9));
        let hk = offset_curvature(&m, &off, d);
        let (mut eh, mut ek): (Real, Real) = (0.0, 0.0);
        for &f in &interior_faces(&m) {
            let (h, k) = hk[f];
            eh = eh.max((h * 2.0 * r + 1.0).abs());
            ek = ek.max((k * r * r).abs());
        }
        println!("cylinder R={r}: relative error of H {eh:.2e}, |K| R² {ek:.2e}");
        assert!(eh < 0.02 && ek < 1e-9, "{eh} {ek}");
        let (inner, boundary) = twists(&m, &axes);
        assert!(inner < 1e-9 && boundary < 1e-9, "{inner} {boundary}");
    }

    #[test]
    fn too_large_offset_is_refused_with_the_safe_distance() {
        let r = 1.0;
        let m = sphere_cap(8, 8, r);
        let axes = cone_axes(&m);
        assert!(offset_mesh(&m, &axes, 0.5 * r).is_ok());
        assert!(offset_mesh(&m, &axes, -0.5 * r).is_ok());
        // Toward the centre past it: every face shrinks through a point.
        match offset_mesh(&m, &axes, -1.5 * r) {
            Err(OffsetError::Folded {
                panel,
                face,
                max_safe,
                ..
            }) => {
                println!("refused at {panel} (face {face}), largest safe offset {max_safe}");
                assert!(panel.starts_with("P-"));
                assert!(max_safe > 0.7 * r && max_safe < r, "{max_safe}");
                assert!(offset_mesh(&m, &axes, -0.99 * max_safe).is_ok());
                assert!(offset_mesh(&m, &axes, -1.01 * max_safe).is_err());
            }
            other => panic!("{other:?}"),
        }
        // Axes flipped to the wrong side.
        let flipped: Vec<Vec3> = axes.iter().map(|a| -a).collect();
        assert!(matches!(
            offset_mesh(&m, &flipped, 0.1),
            Err(OffsetError::AxisTangent { .. })
        ));
        assert!(matches!(
            offset_mesh(&m, &axes, 0.0),
            Err(OffsetError::BadDistance { .. })
        ));
        assert!(matches!(
            offset_mesh(&m, &axes[1..], 0.1),
            Err(OffsetError::AxisCount { .. })
        ));
    }

    #[test]
    fn boundary_freedom_is_used_against_twist() {
        // A non-symmetric conical strip: the boundary choice matters.
        let m = vase(6, 5);
        let axes = cone_axes(&m);
        // Every axis at a two-face boundary vertex keeps n1·a = n2·a.
        let normals = face_normals(&m);
        for (v, fs) in vertex_faces(&m).iter().enumerate() {
            let c: Vec<Real> = fs.iter().map(|&f| normals[f].dot(&axes[v])).collect();
            if c.len() >= 2 {
                let spread = c.iter().fold(0.0, |a: Real, x| a.max((x - c[0]).abs()));
                assert!(spread < 1e-12, "vertex {v}: {c:?}");
            }
        }
        let (_, boundary) = twists(&m, &axes);
        println!("coarse vase boundary twist {boundary:.2e}");
        assert!(boundary < 1e-6, "{boundary}");
    }
}
