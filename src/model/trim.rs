//! Boundary panels trimmed to the design boundary: a net laid past the boundary is cut by the
//! boundary curtain, so the layout covers the whole design surface.
//!
//! The curtain is a set of sides, each `sign · (c_axis(p) − bound) ≥ 0` inside, where `c(p)`
//! is a point's plan position (a vertical curtain, for height fields whose parameters are
//! plan x and y) or the parameters of its closest point on the extended surface (the surface
//! swept by the surface normals along the boundary). Every panel crossing a side is clipped
//! by it (Sutherland–Hodgman, the convex parameter rectangle as clipper, so the panel itself
//! may be any polygon). A crossing point is found on the panel's straight 3D edge, from the
//! edge's lower vertex index to its higher one, and shared by the panels on both sides, so
//! the trimmed mesh stays watertight; a curtain corner inside a panel is the crossing of
//! the panel's new boundary edge (which lies in its plane) with the next side. Every new
//! point lies on a segment between two points of the panel's plane: trimmed panels are as
//! planar as the panels they are cut from.

use crate::math::{Real, Vec3};
use crate::mesh::{PolyMesh, vector_area};
use crate::surfaces::{Analytic, Builtin, FittedSurface, ParametricSurface};
use std::collections::HashMap;

/// How far a trimmed layout's net reaches past the design boundary, in target panel sizes:
/// a panel and a half, so every boundary panel is whole before it is cut even where the net
/// meets the boundary obliquely.
pub const GROWTH: Real = 1.5;

/// Net vertices of a layout with beams within this many target panel sizes inside a vertical
/// curtain count as on it ([`Curtain::snap`]): no net edge piece left by the cut is shorter,
/// so every beam is long enough for its end cuts; the boundary then passes through such a
/// vertex, at most this far inside the design boundary.
pub const SNAP: Real = 0.1;

/// Points within this fraction of a side's extent from it count as on it (not crossing).
pub const ON_CURTAIN: Real = 1e-9;
/// Root-finding steps on an edge for a curved (normal) curtain; each step is one
/// closest-point query and the secant converges in a handful.
const MAX_CROSSING_STEPS: usize = 60;

/// Coordinates of a point that curtain sides bound.
pub type Coords<'a> = Box<dyn Fn(&Vec3) -> [Real; 2] + Sync + 'a>;

/// One side of the trimming curtain: inside where `sign · (coords(p)[axis] − bound) ≥ 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Side {
    /// Which coordinate (0 or 1) the side bounds.
    pub axis: usize,
    /// The bound.
    pub bound: Real,
    /// `1.0`: inside is above the bound; `-1.0`: below.
    pub sign: Real,
}

/// The boundary curtain: the sides and the coordinate map they bound.
pub struct Curtain<'a> {
    /// Sides of the convex region in `coords` space; clipping goes side by side.
    pub sides: Vec<Side>,
    /// Coordinates a side bounds: plan (x, y), or closest-point parameters.
    pub coords: Coords<'a>,
    /// Whether `coords` is linear in the point (a vertical curtain): crossings are then
    /// exact at the first secant step.
    pub linear: bool,
    /// Tolerance for "on a side", in coordinate units (see [`ON_CURTAIN`]).
    pub eps: Real,
    /// A net vertex inside the curtain and nearer a side than this (coordinate units) counts
    /// as on it: the side's cut then runs through the vertex instead of leaving a net edge
    /// piece shorter than `snap` (too short for a beam). `0` by default.
    pub snap: Real,
}

impl<'a> Curtain<'a> {
    /// Curtain of the rectangle `domain` in the coordinates `coords`; `closed` directions
    /// (a full turn) get no sides.
    pub fn rectangle(
        domain: ([Real; 2], [Real; 2]),
        closed: [bool; 2],
        coords: Coords<'a>,
        linear: bool,
    ) -> Curtain<'a> {
        let (du, dv) = domain;
        let mut sides = Vec::new();
        for (axis, [lo, hi]) in [du, dv].into_iter().enumerate() {
            if !closed[axis] {
                sides.push(Side {
                    axis,
                    bound: lo,
                    sign: 1.0,
                });
                sides.push(Side {
                    axis,
                    bound: hi,
                    sign: -1.0,
                });
            }
        }
        let extent = (du[1] - du[0]).abs().max((dv[1] - dv[0]).abs());
        Curtain {
            sides,
            coords,
            linear,
            eps: ON_CURTAIN * extent,
            snap: 0.0,
        }
    }

    fn value(&self, side: &Side, c: [Real; 2]) -> Real {
        side.sign * (c[side.axis] - side.bound)
    }
}

/// The curtain of a built-in surface's boundary: vertical through the plan rectangle when
/// its parameters are plan x and y, else the surface swept by the normals along the
/// boundary, found through closest points on the extended surface `extended`.
pub fn design_curtain<'a, S: ParametricSurface>(
    design: &Builtin,
    extended: &'a Analytic<S>,
    closed: [bool; 2],
) -> Curtain<'a> {
    let domain = design.domain();
    if design.plan_parameters() {
        Curtain::rectangle(domain, closed, Box::new(|p: &Vec3| [p.x, p.y]), true)
    } else {
        Curtain::rectangle(
            domain,
            closed,
            Box::new(move |p: &Vec3| {
                let (u, v) = extended.closest_uv(p);
                [u, v]
            }),
            false,
        )
    }
}

/// The curtain of a design mesh's outline, for a fit whose outline is its parameter
/// rectangle ([`FittedSurface::outline_is_rectangle`]): vertical through the rectangle in the
/// projection plane for a height field, else swept by the normals along the rectangle's
/// sides, through closest points on the grown fit `extended`.
pub fn fit_curtain<'a, S: ParametricSurface>(
    fit: &'a FittedSurface,
    extended: &'a Analytic<S>,
    closed: [bool; 2],
) -> Curtain<'a> {
    let domain = fit.domain();
    if fit.plan_uv(&Vec3::zeros()).is_some() {
        Curtain::rectangle(
            domain,
            closed,
            Box::new(move |p: &Vec3| fit.plan_uv(p).unwrap_or([0.0, 0.0])),
            true,
        )
    } else {
        Curtain::rectangle(
            domain,
            closed,
            Box::new(move |p: &Vec3| {
                let (u, v) = extended.closest_uv(p);
                [u, v]
            }),
            false,
        )
    }
}

/// Rows and columns of a parameter grid on the grown domain: counts the job gives for the
/// design domain are scaled to the grown one, so panels keep their size; counts measured on
/// the grown surface stay.
pub fn grown_counts(
    counts: (usize, usize),
    given: (Option<usize>, Option<usize>),
    design: ([Real; 2], [Real; 2]),
    grown: ([Real; 2], [Real; 2]),
) -> (usize, usize) {
    let scale = |n: usize, given: Option<usize>, d: [Real; 2], g: [Real; 2]| match given {
        Some(n) if d[1] > d[0] => ((n as Real) * (g[1] - g[0]) / (d[1] - d[0])).ceil() as usize,
        _ => n,
    };
    (
        scale(counts.0, given.0, design.1, grown.1),
        scale(counts.1, given.1, design.0, grown.0),
    )
}

/// Result of [`trim`].
#[derive(Debug, Clone, PartialEq)]
pub struct Trimmed {
    /// The trimmed mesh (no grid structure: boundary rows are cut).
    pub mesh: PolyMesh,
    /// For each face, the face of the untrimmed mesh it was cut from.
    pub source: Vec<usize>,
    /// For each face, whether it was cut (its outline has a curtain edge).
    pub cut: Vec<bool>,
    /// Faces left out because they lie outside the boundary.
    pub outside: usize,
    /// Cut pieces left out because their area is below the minimum.
    pub slivers: usize,
    /// Total area of those pieces, mm².
    pub sliver_area: Real,
}

/// Trims `mesh` to `curtain`: faces inside are kept as they are, faces outside are left out,
/// faces across it are cut; cut pieces below `min_area` (mm²) are left out as slivers.
pub fn trim(mesh: &PolyMesh, curtain: &Curtain, min_area: Real) -> Trimmed {
    let mut vertices = mesh.vertices.clone();
    let mut coords: Vec<[Real; 2]> = mesh.vertices.iter().map(|p| (curtain.coords)(p)).collect();
    // Net vertices just inside a side are moved onto it in coordinates only (not in space),
    // so the cut runs through them.
    for c in &mut coords {
        for side in &curtain.sides {
            let s = curtain.value(side, *c);
            if s > curtain.eps && s < curtain.snap {
                c[side.axis] = side.bound;
            }
        }
    }
    let mut crossings: HashMap<(usize, usize, usize), usize> = HashMap::new();
    let eps = curtain.eps;
    let mut out = Trimmed {
        mesh: PolyMesh::default(),
        source: Vec::new(),
        cut: Vec::new(),
        outside: 0,
        slivers: 0,
        sliver_area: 0.0,
    };
    let mut faces = Vec::new();
    'faces: for (f, face) in mesh.faces.iter().enumerate() {
        let mut poly = face.clone();
        let mut was_cut = false;
        for (si, side) in curtain.sides.iter().enumerate() {
            let s: Vec<Real> = poly
                .iter()
                .map(|&i| curtain.value(side, coords[i]))
                .collect();
            if s.iter().all(|&x| x <= eps) {
                out.outside += 1;
                continue 'faces;
            }
            if s.iter().all(|&x| x >= -eps) {
                continue;
            }
            was_cut = true;
            let n = poly.len();
            let mut next = Vec::with_capacity(n + 2);
            for k in 0..n {
                let (a, b) = (poly[k], poly[(k + 1) % n]);
                let (sa, sb) = (s[k], s[(k + 1) % n]);
                if sa >= -eps {
                    next.push(a);
                }
                if (sa > eps && sb < -eps) || (sa < -eps && sb > eps) {
                    let key = (a.min(b), a.max(b), si);
                    let x = match crossings.get(&key) {
                        Some(&x) => x,
                        None => {
                            let (lo, hi, s_lo, s_hi) = if a < b {
                                (a, b, sa, sb)
                            } else {
                                (b, a, sb, sa)
                            };
                            let (p, c) =
                                crossing(curtain, side, (vertices[lo], s_lo), (vertices[hi], s_hi));
                            vertices.push(p);
                            coords.push(c);
                            crossings.insert(key, vertices.len() - 1);
                            vertices.len() - 1
                        }
                    };
                    next.push(x);
                }
            }
            next.dedup();
            while next.len() > 1 && next.first() == next.last() {
                next.pop();
            }
            if next.len() < 3 {
                out.outside += 1;
                continue 'faces;
            }
            poly = next;
        }
        if was_cut {
            let pts: Vec<Vec3> = poly.iter().map(|&i| vertices[i]).collect();
            let area = vector_area(&pts).norm();
            if area < min_area {
                out.slivers += 1;
                out.sliver_area += area;
                continue;
            }
        }
        faces.push(poly);
        out.source.push(f);
        out.cut.push(was_cut);
    }
    // Keep only the vertices the faces use, in order of first use by index.
    let mut used = vec![false; vertices.len()];
    for &i in faces.iter().flatten() {
        used[i] = true;
    }
    let mut remap = vec![usize::MAX; vertices.len()];
    let mut kept = Vec::new();
    for (i, p) in vertices.iter().enumerate() {
        if used[i] {
            remap[i] = kept.len();
            kept.push(*p);
        }
    }
    for face in &mut faces {
        for i in face.iter_mut() {
            *i = remap[*i];
        }
    }
    out.mesh = PolyMesh::new(kept, faces);
    out
}

/// Point where the segment `a → b` crosses `side` (values `sa` and `sb` of opposite sign),
/// with its coordinates: the Illinois variant of regula falsi on the side value along the
/// segment, exact at the first step for a linear curtain.
fn crossing(
    curtain: &Curtain,
    side: &Side,
    (a, sa): (Vec3, Real),
    (b, sb): (Vec3, Real),
) -> (Vec3, [Real; 2]) {
    let at = |t: Real| a + (b - a) * t;
    let (mut t0, mut f0, mut t1, mut f1): (Real, Real, Real, Real) = (0.0, sa, 1.0, sb);
    let mut t = f0 / (f0 - f1);
    let mut c = (curtain.coords)(&at(t));
    if curtain.linear {
        return (at(t), c);
    }
    let tol = 1e-3 * curtain.eps;
    let mut last = 0;
    for _ in 0..MAX_CROSSING_STEPS {
        let f = curtain.value(side, c);
        if f.abs() <= tol || (t1 - t0).abs() <= 1e-15 {
            break;
        }
        if (f > 0.0) == (f0 > 0.0) {
            t0 = t;
            f0 = f;
            if last == 0 {
                f1 *= 0.5;
            }
            last = 0;
        } else {
            t1 = t;
            f1 = f;
            if last == 1 {
                f0 *= 0.5;
            }
            last = 1;
        }
        t = t0 + (t1 - t0) * f0 / (f0 - f1);
        c = (curtain.coords)(&at(t));
    }
    (at(t), c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::polygon_planarity;

    fn plan(p: &Vec3) -> [Real; 2] {
        [p.x, p.y]
    }

    #[test]
    fn grid_over_a_rectangle_is_cut_to_it_and_stays_watertight() {
        // A tilted plane grid of 1 × 1 cells from -0.5 to 4.5, cut to [0, 4] × [0.3, 3.7].
        let m = PolyMesh::from_grid(5, 5, |r, c| {
            let (x, y) = (c as Real - 0.5, r as Real - 0.5);
            Vec3::new(x, y, 0.2 * x + 0.1 * y)
        });
        let curtain = Curtain::rectangle(
            ([0.0, 4.0], [0.3, 3.7]),
            [false, false],
            Box::new(plan),
            true,
        );
        let t = trim(&m, &curtain, 1e-6);
        assert_eq!(t.mesh.faces.len(), 25);
        assert_eq!(t.cut.iter().filter(|&&c| c).count(), 16);
        t.mesh.validate().unwrap();
        // The plan area is exactly the rectangle's.
        let plan_area: Real = (0..t.mesh.faces.len())
            .map(|f| vector_area(&t.mesh.face_points(f)).z)
            .sum();
        assert!((plan_area - 4.0 * 3.4).abs() < 1e-9, "{plan_area}");
        for f in 0..t.mesh.faces.len() {
            assert!(polygon_planarity(&t.mesh.face_points(f)) < 1e-12);
        }
        // Watertight: every edge is shared by two faces except those on the rectangle.
        for ((a, b), fs) in t.mesh.edge_faces() {
            if fs.len() == 1 {
                let (p, q) = (t.mesh.vertices[a], t.mesh.vertices[b]);
                let on = |p: Vec3| {
                    p.x.abs() < 1e-9
                        || (p.x - 4.0).abs() < 1e-9
                        || (p.y - 0.3).abs() < 1e-9
                        || (p.y - 3.7).abs() < 1e-9
                };
                assert!(on(p) && on(q), "inner boundary edge {p:?} {q:?}");
            }
        }
    }

    #[test]
    fn faces_outside_and_slivers_are_left_out() {
        let m = PolyMesh::from_grid(1, 3, |r, c| Vec3::new(c as Real, r as Real, 0.0));
        // Cuts a 0.05 wide piece off the last column and leaves out nothing else.
        let curtain = Curtain::rectangle(
            ([-1.0, 2.05], [-1.0, 2.0]),
            [false, false],
            Box::new(plan),
            true,
        );
        let t = trim(&m, &curtain, 0.1);
        assert_eq!((t.mesh.faces.len(), t.slivers), (2, 1));
        assert!((t.sliver_area - 0.05).abs() < 1e-12);
        let curtain = Curtain::rectangle(
            ([-1.0, 1.0], [-1.0, 2.0]),
            [false, false],
            Box::new(plan),
            true,
        );
        let t = trim(&m, &curtain, 0.1);
        assert_eq!((t.mesh.faces.len(), t.outside), (1, 2));
    }
}
