//! Quality figures exactly as defined in the design reference (section 4).
//!
//! Every figure is computed per part and summarised as [`Stats`] (max, mean, 95th percentile).

use crate::math::{Real, Vec3};
use crate::mesh::PolyMesh;
use crate::surfaces::Surface;
use serde::{Deserialize, Serialize};

/// Max, mean and 95th percentile of a figure over the parts it applies to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Stats {
    /// Largest value.
    pub max: Real,
    /// Arithmetic mean.
    pub mean: Real,
    /// 95th percentile (nearest-rank).
    pub p95: Real,
}

impl Stats {
    /// Summary of `values`; all zeros for an empty slice.
    pub fn of(values: &[Real]) -> Stats {
        if values.is_empty() {
            return Stats::default();
        }
        let mut v = values.to_vec();
        v.sort_by(|a, b| a.total_cmp(b));
        let n = v.len();
        let rank = ((0.95 * n as Real).ceil() as usize).clamp(1, n);
        Stats {
            max: v[n - 1],
            mean: v.iter().sum::<Real>() / n as Real,
            p95: v[rank - 1],
        }
    }
}

/// Planarity of one polygon: for a quad the distance between the diagonal lines divided by the
/// mean diagonal length; for n > 4 the largest vertex distance from the least-squares plane
/// divided by the mean edge length; 0 for triangles.
pub fn polygon_planarity(pts: &[Vec3]) -> Real {
    match pts.len() {
        0..=3 => 0.0,
        4 => {
            let d1 = pts[2] - pts[0];
            let d2 = pts[3] - pts[1];
            let mean_diag = 0.5 * (d1.norm() + d2.norm());
            line_distance(&pts[0], &d1, &pts[1], &d2) / mean_diag
        }
        n => {
            let (c, normal) = fit_plane(pts);
            let max_dist = pts
                .iter()
                .map(|p| (p - c).dot(&normal).abs())
                .fold(0.0, Real::max);
            let mean_edge = (0..n)
                .map(|k| (pts[(k + 1) % n] - pts[k]).norm())
                .sum::<Real>()
                / n as Real;
            max_dist / mean_edge
        }
    }
}

/// Distance between the infinite lines `p + s d` and `q + t e`.
pub fn line_distance(p: &Vec3, d: &Vec3, q: &Vec3, e: &Vec3) -> Real {
    let n = d.cross(e);
    let nn = n.norm();
    let w = q - p;
    if nn <= 1e-14 * d.norm() * e.norm() {
        // Parallel lines: distance of q from the first line.
        return (w - d * (w.dot(d) / d.norm_squared())).norm();
    }
    w.dot(&n).abs() / nn
}

/// Least-squares plane through points: centroid and unit normal (smallest principal axis).
pub fn fit_plane(pts: &[Vec3]) -> (Vec3, Vec3) {
    let c = pts.iter().sum::<Vec3>() / pts.len() as Real;
    let mut cov = nalgebra::Matrix3::<Real>::zeros();
    for p in pts {
        let d = p - c;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let mut k = 0;
    for i in 1..3 {
        if eig.eigenvalues[i] < eig.eigenvalues[k] {
            k = i;
        }
    }
    let mut n: Vec3 = eig.eigenvectors.column(k).into_owned();
    // Orient consistently with the polygon's vector area.
    if n.dot(&crate::mesh::vector_area(pts)) < 0.0 {
        n = -n;
    }
    (c, n)
}

/// Angle-sum defect `|s - (n-2)π|` of a polygon, with `s` the sum of interior angles as in the
/// paper's footnote; zero iff the polygon is planar and convex.
pub fn angle_sum_defect(pts: &[Vec3]) -> Real {
    let n = pts.len();
    let mut s = 0.0;
    for i in 0..n {
        let vi = pts[(i + 1) % n] - pts[i];
        let vprev = pts[i] - pts[(i + n - 1) % n];
        let c = (vi.dot(&(-vprev)) / (vi.norm() * vprev.norm())).clamp(-1.0, 1.0);
        s += c.acos();
    }
    (s - (n as Real - 2.0) * std::f64::consts::PI).abs()
}

/// Planarity of every face.
pub fn planarity(mesh: &PolyMesh) -> Vec<Real> {
    (0..mesh.faces.len())
        .map(|f| polygon_planarity(&mesh.face_points(f)))
        .collect()
}

/// Angle-sum defect of every face.
pub fn angle_defects(mesh: &PolyMesh) -> Vec<Real> {
    (0..mesh.faces.len())
        .map(|f| angle_sum_defect(&mesh.face_points(f)))
        .collect()
}

/// Fairness at every polyline triple: `|a - 2b + c|` divided by the mesh's mean edge length.
pub fn fairness(mesh: &PolyMesh) -> Vec<Real> {
    let l = mesh.mean_edge_length();
    if l <= 0.0 {
        return Vec::new();
    }
    mesh.polyline_triples()
        .iter()
        .map(|&[a, b, c]| (mesh.vertices[a] - 2.0 * mesh.vertices[b] + mesh.vertices[c]).norm() / l)
        .collect()
}

/// Closeness of every vertex: distance to the design surface over the surface's bbox diagonal.
pub fn closeness(mesh: &PolyMesh, surface: &dyn Surface) -> Vec<Real> {
    let diag = surface.bbox().diagonal();
    mesh.vertices
        .iter()
        .map(|p| (surface.closest_point(p).point - p).norm() / diag)
        .collect()
}

/// Angle at `v` between the edges to `a` and to `b`, in radians.
pub fn corner_angle(v: &Vec3, a: &Vec3, b: &Vec3) -> Real {
    let (x, y) = (a - v, b - v);
    x.cross(&y).norm().atan2(x.dot(&y))
}

/// Conical defect `|ω1 - ω2 + ω3 - ω4|` (radians) at every interior vertex of valence 4, as
/// `(vertex, defect)` in vertex order; `ω_k` are the face angles at the vertex in ring order.
pub fn conical_defects(mesh: &PolyMesh) -> Vec<(usize, Real)> {
    let boundary = mesh.boundary_vertices();
    let p = &mesh.vertices;
    mesh.vertex_rings()
        .iter()
        .enumerate()
        .filter(|(v, ring)| !boundary[*v] && ring.len() == 4)
        .map(|(v, r)| {
            let w = |k: usize| corner_angle(&p[v], &p[r[k]], &p[r[(k + 1) % 4]]);
            (v, (w(0) - w(1) + w(2) - w(3)).abs())
        })
        .collect()
}

/// Beam twist (radians, in `[0, π/2]`) of the beam on edge `(vi, vj)` with node axes `ai`,
/// `aj`: the angle between the planes spanned by `(e, ai)` and `(e, aj)`, `e = vj - vi`.
pub fn beam_twist(vi: &Vec3, vj: &Vec3, ai: &Vec3, aj: &Vec3) -> Real {
    let e = (vj - vi).normalize();
    let pi = ai - e * e.dot(ai);
    let pj = aj - e * e.dot(aj);
    // Planes are unoriented: the angle between the projected axes, folded into [0, π/2].
    e.dot(&pi.cross(&pj)).abs().atan2(pi.dot(&pj).abs())
}

/// Node-axis angle (radians, in `[0, π]`) at the start of a beam from `vi` to `vj`: the angle
/// between the centreline, pointing from the node into the beam, and the node axis `ai`.
pub fn node_axis_angle(vi: &Vec3, vj: &Vec3, ai: &Vec3) -> Real {
    let e = vj - vi;
    e.cross(ai).norm().atan2(e.dot(ai))
}

/// A convex solid for clash checks: its corners, the outward normals of its faces and the
/// directions of its edges (the candidate separating axes of two such solids).
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexSolid {
    /// Corner points.
    pub corners: Vec<Vec3>,
    /// Face normals (any length, either sign).
    pub normals: Vec<Vec3>,
    /// Edge directions (any length, either sign).
    pub edges: Vec<Vec3>,
}

/// Candidate axes shorter than this (after normalising the inputs) are parallel edge pairs:
/// they separate nothing that the face normals do not.
const PARALLEL_AXIS: Real = 1e-9;

/// The candidate separating axes of two convex solids, unit length: the face normals of both,
/// then the cross products of their edge directions (separating axis theorem).
pub fn separating_axes(a: &ConvexSolid, b: &ConvexSolid) -> Vec<Vec3> {
    let unit = |v: &Vec3| {
        let n = v.norm();
        (n > 0.0 && n.is_finite()).then(|| v / n)
    };
    let ea: Vec<Vec3> = a.edges.iter().filter_map(unit).collect();
    let eb: Vec<Vec3> = b.edges.iter().filter_map(unit).collect();
    let faces = a.normals.iter().chain(&b.normals).filter_map(unit);
    let crossed = ea.iter().flat_map(|x| {
        eb.iter().filter_map(move |y| {
            let c = x.cross(y);
            (c.norm() > PARALLEL_AXIS).then(|| c.normalize())
        })
    });
    faces.chain(crossed).collect()
}

/// The least overlap of the spans of two corner sets along unit `axes`; 0 when an axis
/// separates them (or they only touch).
pub fn overlap_along(a: &[Vec3], b: &[Vec3], axes: &[Vec3]) -> Real {
    let span = |s: &[Vec3], axis: &Vec3| {
        s.iter()
            .fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), p| {
                let x = p.dot(axis);
                (lo.min(x), hi.max(x))
            })
    };
    let mut depth = Real::INFINITY;
    for axis in axes {
        let ((a0, a1), (b0, b1)) = (span(a, axis), span(b, axis));
        depth = depth.min(a1.min(b1) - a0.max(b0));
        if depth <= 0.0 {
            return 0.0;
        }
    }
    if depth.is_finite() { depth } else { 0.0 }
}

/// Depth of the overlap of two convex solids: the shortest distance one must be moved to
/// separate them (the penetration depth), found among the face normals and the cross products
/// of edge pairs (separating axis theorem). Zero when they are apart or only touch.
pub fn overlap_depth(a: &ConvexSolid, b: &ConvexSolid) -> Real {
    overlap_along(&a.corners, &b.corners, &separating_axes(a, b))
}

/// Offset error of every face pair of a base mesh and its offset at face distance `d`
/// (same topology): `(|dist - |d|| / |d|, normal angle in radians)`, where `dist` is the distance
/// from the offset face's centroid to the base face's least-squares plane and the angle is
/// between the two faces' least-squares normals.
pub fn offset_errors(base: &PolyMesh, offset: &PolyMesh, d: Real) -> Vec<(Real, Real)> {
    (0..base.faces.len())
        .map(|f| {
            let (c0, n0) = fit_plane(&base.face_points(f));
            let (c1, n1) = fit_plane(&offset.face_points(f));
            let dist = (c1 - c0).dot(&n0).abs();
            let angle = n0.cross(&n1).norm().atan2(n0.dot(&n1).abs());
            ((dist - d.abs()).abs() / d.abs(), angle)
        })
        .collect()
}

/// The standard figures of a polygon mesh, by report name.
pub fn mesh_figures(mesh: &PolyMesh, surface: Option<&dyn Surface>) -> Vec<(&'static str, Stats)> {
    let mut out = vec![
        ("planarity", Stats::of(&planarity(mesh))),
        ("angle_sum_defect", Stats::of(&angle_defects(mesh))),
        ("fairness", Stats::of(&fairness(mesh))),
    ];
    if let Some(s) = surface {
        out.push(("closeness", Stats::of(&closeness(mesh, s))));
    }
    out
}

/// A connected part of a design surface that a model leaves bare.
#[derive(Debug, Clone, PartialEq)]
pub struct BareRegion {
    /// Its area (the design surface's faces whose centre the model does not cover).
    pub area: Real,
    /// Area centroid.
    pub centroid: Vec3,
    /// Bounding box: least corner.
    pub min: Vec3,
    /// Bounding box: largest corner.
    pub max: Vec3,
}

/// The regions of `surface` (a tessellation of the design surface) that `model` leaves bare,
/// largest first. A face of `surface` is bare when the point of `model` closest to its centre
/// lies on the model's boundary and is not the centre itself: the centre is beyond the
/// model's edge, not under or over a panel. Bare faces sharing a vertex form one region.
pub fn bare_regions(surface: &PolyMesh, model: &dyn Surface) -> Vec<BareRegion> {
    let eps = 1e-9 * model.bbox().diagonal().max(surface.bbox().diagonal());
    let centres: Vec<Vec3> = (0..surface.faces.len())
        .map(|f| {
            let p = surface.face_points(f);
            p.iter().sum::<Vec3>() / p.len().max(1) as Real
        })
        .collect();
    let bare_at = |c: &Vec3| {
        let foot = model.closest_point(c).point;
        (foot - c).norm() > 1e3 * eps
            && model
                .closest_boundary_point(c)
                .is_some_and(|b| (b - foot).norm() <= 1e3 * eps)
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let chunk = centres.len().div_ceil(threads).max(1);
    let bare: Vec<bool> = std::thread::scope(|scope| {
        let parts: Vec<_> = centres
            .chunks(chunk)
            .map(|part| scope.spawn(move || part.iter().map(bare_at).collect::<Vec<bool>>()))
            .collect();
        parts
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    // Union-find over the bare faces, joined through shared vertices.
    let mut parent: Vec<usize> = (0..surface.faces.len()).collect();
    fn root(parent: &mut [usize], mut f: usize) -> usize {
        while parent[f] != f {
            parent[f] = parent[parent[f]];
            f = parent[f];
        }
        f
    }
    let mut owner: Vec<Option<usize>> = vec![None; surface.vertices.len()];
    for (f, face) in surface.faces.iter().enumerate() {
        if !bare[f] {
            continue;
        }
        for &v in face {
            match owner.get(v).copied().flatten() {
                Some(g) => {
                    let (a, b) = (root(&mut parent, f), root(&mut parent, g));
                    parent[a.max(b)] = a.min(b);
                }
                None => {
                    if let Some(o) = owner.get_mut(v) {
                        *o = Some(f);
                    }
                }
            }
        }
    }
    let mut regions: std::collections::BTreeMap<usize, BareRegion> = Default::default();
    for f in (0..surface.faces.len()).filter(|&f| bare[f]) {
        let r = root(&mut parent, f);
        let pts = surface.face_points(f);
        let area = crate::mesh::vector_area(&pts).norm();
        let e = regions.entry(r).or_insert(BareRegion {
            area: 0.0,
            centroid: Vec3::zeros(),
            min: Vec3::repeat(Real::INFINITY),
            max: Vec3::repeat(Real::NEG_INFINITY),
        });
        e.area += area;
        e.centroid += centres[f] * area;
        for p in &pts {
            e.min = e.min.inf(p);
            e.max = e.max.sup(p);
        }
    }
    let mut out: Vec<BareRegion> = regions
        .into_values()
        .map(|mut r| {
            if r.area > 0.0 {
                r.centroid /= r.area;
            } else {
                r.centroid = 0.5 * (r.min + r.max);
            }
            r
        })
        .collect();
    out.sort_by(|a, b| b.area.total_cmp(&a.area));
    out
}

/// Which statistic of a figure a tolerance bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Statistic {
    /// The largest value.
    Max,
    /// The mean.
    Mean,
}

impl Statistic {
    /// The name used in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Statistic::Max => "max",
            Statistic::Mean => "mean",
        }
    }
}

/// One reported figure, declared once: its report name, unit, definition (DESIGN section 4),
/// and the `[tolerances]` keys that bound it.
#[derive(Debug, Clone, Copy)]
pub struct FigureDef {
    /// Name in `report.json` and the iteration record (snake case).
    pub name: &'static str,
    /// Unit of its values (`1` for dimensionless ratios).
    pub unit: &'static str,
    /// What it measures, in one line.
    pub definition: &'static str,
    /// `(key in report.json's tolerances, key in the job's [tolerances], statistic it bounds)`.
    pub tolerances: &'static [(&'static str, &'static str, Statistic)],
}

/// Every figure a tolerance can bound, in the order misses are reported.
pub const FIGURES: &[FigureDef] = &[
    FigureDef {
        name: "planarity",
        unit: "1",
        definition: "quad: distance of the diagonal lines over their mean length; n-gon: largest \
            distance from the least-squares plane over the mean edge length",
        tolerances: &[("planarity", "planarity", Statistic::Max)],
    },
    FigureDef {
        name: "closeness",
        unit: "1",
        definition: "distance of a vertex or curve sample to the design surface over its bbox \
            diagonal",
        tolerances: &[
            ("closeness_mean", "closeness_mean", Statistic::Mean),
            ("closeness", "closeness_max", Statistic::Max),
        ],
    },
    FigureDef {
        name: "angle_sum_defect",
        unit: "rad",
        definition: "|sum of interior angles - (n-2)π| of a face",
        tolerances: &[("angle_sum_defect", "angle_sum_defect", Statistic::Max)],
    },
    FigureDef {
        name: "conical_defect",
        unit: "rad",
        definition: "|ω1 - ω2 + ω3 - ω4| at an interior vertex of valence 4",
        tolerances: &[("conical_defect", "conical_defect", Statistic::Max)],
    },
    FigureDef {
        name: "offset_error",
        unit: "1",
        definition: "|distance of a face plane to its offset plane - d| / d",
        tolerances: &[("offset_error", "offset_error", Statistic::Max)],
    },
    FigureDef {
        name: "offset_normal_angle_deg",
        unit: "deg",
        definition: "angle between a face normal and its offset face normal",
        tolerances: &[(
            "offset_normal_angle_deg",
            "offset_normal_angle_deg",
            Statistic::Max,
        )],
    },
    FigureDef {
        name: "beam_twist_deg",
        unit: "deg",
        definition: "angle between the planes (e, a_i) and (e, a_j) of a beam between interior \
            nodes",
        tolerances: &[("beam_twist_deg", "beam_twist_deg", Statistic::Max)],
    },
    FigureDef {
        name: "beam_clash_mm",
        unit: "mm",
        definition: "overlap depth of a beam end, as cut, with another beam at its node",
        tolerances: &[("beam_clash_mm", "beam_clash_mm", Statistic::Max)],
    },
    FigureDef {
        name: "node_axis_normal_angle_deg",
        unit: "deg",
        definition: "angle between a node axis and the surface normal at its node",
        tolerances: &[(
            "node_axis_normal_angle_deg",
            "node_axis_normal_angle_deg",
            Statistic::Max,
        )],
    },
    FigureDef {
        name: "strip_developability_deg",
        unit: "deg",
        definition: "angle between r × p_i'(u) and r × p_{i+1}'(u), r = p_{i+1}(u) - p_i(u), \
            at the samples of a strip",
        tolerances: &[(
            "strip_developability_deg",
            "strip_developability_deg",
            Statistic::Max,
        )],
    },
    FigureDef {
        name: "unroll_distortion",
        unit: "1",
        definition: "|L_flat - L_3d| / L_3d of every curve piece, ruling and quad diagonal of a \
            developed strip",
        tolerances: &[("unroll_distortion", "unroll_distortion", Statistic::Max)],
    },
    FigureDef {
        name: "development_mismatch_mm",
        unit: "mm",
        definition: "largest distance between corresponding ruling ends of a strip developed \
            from each of its two boundary curves",
        tolerances: &[(
            "development_mismatch_mm",
            "development_mismatch_mm",
            Statistic::Max,
        )],
    },
    FigureDef {
        name: "ruled_kink_deg",
        unit: "deg",
        definition: "angle between the planes spanned by (p_i'(u), p_i - p_{i-1}) and \
            (p_i'(u), p_{i+1} - p_i) at the samples of an inner curve of a ruled strip model",
        tolerances: &[("ruled_kink_deg", "ruled_kink_deg", Statistic::Max)],
    },
    FigureDef {
        name: "ruling_deviation_mm",
        unit: "mm",
        definition: "largest distance between a hot-wire ruling (the wire line between its two \
            ends) and the design surface, over points along the ruling",
        tolerances: &[("ruling_deviation_mm", "ruling_deviation_mm", Statistic::Max)],
    },
    FigureDef {
        name: "strip_fairness",
        unit: "1",
        definition: "|a - 2b + c| over the mean sample spacing, along and across the curves of \
            a strip model",
        tolerances: &[],
    },
];

/// The declaration of figure `name`.
pub fn figure_def(name: &str) -> Option<&'static FigureDef> {
    FIGURES.iter().find(|f| f.name == name)
}

/// The figure a job's `[tolerances]` key bounds.
pub fn tolerance_figure(job_key: &str) -> Option<&'static FigureDef> {
    FIGURES
        .iter()
        .find(|f| f.tolerances.iter().any(|(_, k, _)| *k == job_key))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An `n × n` grid of unit quads over `[x0, x0 + n] × [0, n]` in the plane z = 0.
    fn flat_grid(x0: Real, nx: usize, ny: usize) -> PolyMesh {
        let vertices = (0..=ny)
            .flat_map(|j| (0..=nx).map(move |i| Vec3::new(x0 + i as Real, j as Real, 0.0)))
            .collect();
        let faces = (0..ny)
            .flat_map(|j| {
                (0..nx).map(move |i| {
                    let a = j * (nx + 1) + i;
                    vec![a, a + 1, a + nx + 2, a + nx + 1]
                })
            })
            .collect();
        PolyMesh::new(vertices, faces)
    }

    #[test]
    fn bare_regions_of_a_model_over_part_of_the_surface() {
        // The surface: 10 × 10; the model covers x 0..6; one strip 4 × 10 is bare.
        let surface = flat_grid(0.0, 10, 10);
        let model = crate::surfaces::MeshSurface::new(&flat_grid(0.0, 6, 10)).unwrap();
        let regions = bare_regions(&surface, &model);
        assert_eq!(regions.len(), 1, "{regions:?}");
        let r = &regions[0];
        assert!((r.area - 40.0).abs() < 1e-9, "{r:?}");
        assert!(
            (r.centroid - Vec3::new(8.0, 5.0, 0.0)).norm() < 1e-9,
            "{r:?}"
        );
        assert!((r.min - Vec3::new(6.0, 0.0, 0.0)).norm() < 1e-9, "{r:?}");
        assert!((r.max - Vec3::new(10.0, 10.0, 0.0)).norm() < 1e-9, "{r:?}");
        // A model over all of it leaves nothing bare.
        let whole = crate::surfaces::MeshSurface::new(&surface).unwrap();
        assert!(bare_regions(&surface, &whole).is_empty());
    }

    #[test]
    fn planar_square_is_zero() {
        let q = [
            Vec3::new(0., 0., 0.),
            Vec3::new(1., 0., 0.),
            Vec3::new(1., 1., 0.),
            Vec3::new(0., 1., 0.),
        ];
        assert!(polygon_planarity(&q) < 1e-15);
        assert!(angle_sum_defect(&q) < 1e-12);
    }

    #[test]
    fn lifted_corner_known_value() {
        // Diagonals (0,0,0)-(1,1,h) and (1,0,0)-(0,1,0): distance h/sqrt(2+h^2)·... computed directly.
        let h = 0.1;
        let q = [
            Vec3::new(0., 0., 0.),
            Vec3::new(1., 0., 0.),
            Vec3::new(1., 1., h),
            Vec3::new(0., 1., 0.),
        ];
        let d1 = q[2] - q[0];
        let d2 = q[3] - q[1];
        let n = d1.cross(&d2).normalize();
        let dist = (q[1] - q[0]).dot(&n).abs();
        let expect = dist / (0.5 * (d1.norm() + d2.norm()));
        assert!((polygon_planarity(&q) - expect).abs() < 1e-15);
        assert!(angle_sum_defect(&q) > 1e-4);
    }

    #[test]
    fn stats_percentile() {
        let v: Vec<f64> = (1..=100).map(|i| i as f64).collect();
        let s = Stats::of(&v);
        assert_eq!(s.max, 100.0);
        assert_eq!(s.p95, 95.0);
        assert!((s.mean - 50.5).abs() < 1e-12);
    }

    #[test]
    fn conical_defect_of_symmetric_vertex_is_zero_and_of_skewed_is_known() {
        // A vertex star mirror-symmetric about the x-z plane: ω1 = ω4, ω2 = ω3.
        let ring = |skew: f64| {
            let v = vec![
                Vec3::new(0., 0., 0.),
                Vec3::new(1., 0., 0.1),
                Vec3::new(skew, 1., 0.2),
                Vec3::new(-1., 0., 0.1),
                Vec3::new(0., -1., 0.2),
                Vec3::new(1., 1., 0.3),
                Vec3::new(-1., 1., 0.3),
                Vec3::new(-1., -1., 0.3),
                Vec3::new(1., -1., 0.3),
            ];
            let f = vec![
                vec![0, 1, 5, 2],
                vec![0, 2, 6, 3],
                vec![0, 3, 7, 4],
                vec![0, 4, 8, 1],
            ];
            PolyMesh::new(v, f)
        };
        let d = conical_defects(&ring(0.0));
        assert_eq!(d.len(), 1);
        assert!(d[0].1 < 1e-15, "{}", d[0].1);
        let m = ring(0.3);
        let p = &m.vertices;
        let w = |a: usize, b: usize| corner_angle(&p[0], &p[a], &p[b]);
        let expect = (w(1, 2) - w(2, 3) + w(3, 4) - w(4, 1)).abs();
        assert!(expect > 0.05);
        assert!((conical_defects(&m)[0].1 - expect).abs() < 1e-15);
    }

    /// An axis-aligned box as a convex solid.
    fn cuboid(lo: Vec3, hi: Vec3) -> ConvexSolid {
        let corners = (0..8)
            .map(|k| {
                Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        let axes = vec![Vec3::x(), Vec3::y(), Vec3::z()];
        ConvexSolid {
            corners,
            normals: axes.clone(),
            edges: axes,
        }
    }

    #[test]
    fn overlap_depth_of_boxes_and_a_turned_box() {
        let a = cuboid(Vec3::zeros(), Vec3::new(10., 10., 10.));
        // Overlapping 3 along x (and more along y, z): moving 3 apart separates them.
        let b = cuboid(Vec3::new(7., 2., 1.), Vec3::new(20., 8., 9.));
        assert!((overlap_depth(&a, &b) - 3.0).abs() < 1e-12);
        assert!((overlap_depth(&b, &a) - 3.0).abs() < 1e-12);
        // Touching faces and a gap: no overlap.
        let touch = cuboid(Vec3::new(10., 0., 0.), Vec3::new(12., 10., 10.));
        assert_eq!(overlap_depth(&a, &touch), 0.0);
        let apart = cuboid(Vec3::new(11., 0., 0.), Vec3::new(12., 1., 1.));
        assert_eq!(overlap_depth(&a, &apart), 0.0);
        // A unit cube turned 45° about z, its centre 10 + √2/2 - 0.25 from a's x = 0 face:
        // its edge reaches 0.25 into a, and only the turned face normals see that.
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let (u, v) = (Vec3::new(r, r, 0.), Vec3::new(-r, r, 0.));
        let c = Vec3::new(10.0 + r - 0.25, 5.0, 5.0);
        let corners = (0..8)
            .map(|k| {
                let s = |bit: usize| if k & bit == 0 { -0.5 } else { 0.5 };
                c + u * s(1) + v * s(2) + Vec3::z() * s(4)
            })
            .collect();
        let turned = ConvexSolid {
            corners,
            normals: vec![u, v, Vec3::z()],
            edges: vec![u, v, Vec3::z()],
        };
        // Along x it overlaps 0.25, along every other axis at least 1.
        assert!((overlap_depth(&a, &turned) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn beam_twist_known_values() {
        let (a, b) = (Vec3::zeros(), Vec3::new(2., 0., 0.));
        let up = Vec3::z();
        assert!(beam_twist(&a, &b, &up, &(up + Vec3::x())) < 1e-15);
        let tilted = Vec3::new(0.3, 1., 1.);
        assert!((beam_twist(&a, &b, &up, &tilted) - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        assert!((node_axis_angle(&a, &b, &up) - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
