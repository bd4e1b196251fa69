//! A smooth surface fitted to a design mesh: a height field over a plane (the plan for roofs
//! and canopies, the mesh's mean plane for a facade), least-squares cubic B-spline with a
//! thin-plate fairness term, so a triangle mesh from CAD gets the exact derivatives that
//! principal-line layouts and curvature analysis need.

use super::ParametricSurface;
use super::bspline::{Patch, UniformCubic};
use crate::math::{Real, Vec3};
use crate::mesh::PolyMesh;
use crate::solver::linsolve::SpdSolver;
use serde::{Deserialize, Serialize};

/// `[surface.fit]`: how a design mesh becomes a smooth surface.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitOptions {
    /// Largest distance of a mesh vertex from the fit, as a fraction of the mesh's bbox
    /// diagonal: 1e-4 (3.6 mm on a 36 m canopy) is well below the closeness tolerances, so
    /// the layout traced on the fit lies on the design mesh to fabrication accuracy.
    pub tolerance: Real,
    /// Weight of the thin-plate term `∫∫ (h² s_uu)² + 2 (h² s_uv)² + (h² s_vv)²` (`h` the
    /// control spacing) against the area-weighted mean squared vertex distance. It keeps the
    /// fit calm over holes in the mesh and outside its footprint. 1e-5: larger weights pull the
    /// curvature toward zero along the boundary (the thin plate's natural boundary condition);
    /// at 1e-3 a wave's Gaussian curvature near its edges was 20 % of its range off, at 1e-5
    /// 0.4 %.
    pub fairness: Real,
    /// Largest number of control points; the refinement stops there.
    pub max_control_points: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            tolerance: 1e-4,
            fairness: 1e-5,
            max_control_points: 250_000,
        }
    }
}

/// Spans along the longer side of the plan on the first (coarsest) fit; the refinement doubles
/// them. Four spans resolve one bump; coarser is never enough for a design surface.
const COARSEST_SPANS: usize = 4;
/// The control spacing never drops below this many times the mean vertex spacing: with at
/// least about four vertices per control cell the least-squares problem stays overdetermined
/// everywhere the mesh is, so the fit cannot swing between vertices.
const MIN_SPACING_PER_SAMPLE: Real = 2.0;
/// Refinement counts as stalled when a doubling lowers the mean deviation by less than this
/// factor: a smooth surface gains about 16× per doubling (cubic splines converge as h⁴), a
/// noisy mesh hardly anything, and the finer fit would only follow the noise.
const STALL_RATIO: Real = 0.7;
/// The stall test applies only from this many spans on the longer side: coarser fits are not
/// yet in the h⁴ regime and can improve slowly on a wavy surface.
const STALL_MIN_SPANS: usize = 16;
/// Cosine of the steepest slope a triangle may have over the projection plane; steeper (or
/// facing away) means the mesh is no height field over that plane.
const MIN_PROJECTION_COS: Real = 1e-2;
/// Slopes above this (degrees over the projection plane) are named as the likely cause when
/// the fit misses its tolerance: height fields resolve steep parts poorly (their derivatives
/// grow without bound toward vertical).
const STEEP_SLOPE_DEG: Real = 60.0;
/// Relative ridge added to the normal equations so that a control point no sample and no
/// fairness reaches (impossible with the thin-plate term, but cheap insurance) stays at zero.
const RIDGE: Real = 1e-12;
/// Points count as over the mesh when within this fraction of the bbox diagonal of a
/// projected triangle (layout vertices on the boundary land there up to round-off).
const FOOTPRINT_TOLERANCE: Real = 1e-6;

/// Why a mesh could not be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// The mesh has no triangle of positive area.
    #[error("the mesh has no triangle of positive area to fit a surface to")]
    Empty,
    /// No plane over which every triangle faces the same way: the mesh overhangs or folds.
    #[error(
        "the mesh is no height field over its plan or its mean plane (triangle {triangle} \
         {how}); a fit over such a mesh (a tube, an overhang, a vault past vertical) is not \
         available yet: give the designer's quad layout as `model.init`"
    )]
    NotHeightField {
        /// A triangle (after fan triangulation) that faces away or stands vertical.
        triangle: usize,
        /// What is wrong with it over the best plane tried.
        how: &'static str,
    },
    /// The sparse solve failed (should not happen: the system is positive definite).
    #[error("the least-squares system of the fit could not be solved: {0}")]
    Solve(String),
}

/// Orthonormal frame of the projection: `p = origin + u e1 + v e2 + h e3`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Frame {
    origin: Vec3,
    e: [Vec3; 3],
}

impl Frame {
    fn local(&self, p: &Vec3) -> [Real; 3] {
        let d = p - self.origin;
        [d.dot(&self.e[0]), d.dot(&self.e[1]), d.dot(&self.e[2])]
    }
}

/// How well the fit matches the mesh, and how it was made; for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    /// `plan` (height over x/y) or `mean plane` (height over the mesh's least-squares plane).
    pub projection: String,
    /// Control spans along `u` and `v`.
    pub spans: [usize; 2],
    /// Mesh vertices fitted.
    pub samples: usize,
    /// Largest vertex distance from the fit along the projection direction (an upper bound
    /// of the true distance), mm.
    pub max_mm: Real,
    /// Mean of those distances, mm.
    pub mean_mm: Real,
    /// Bounding-box diagonal of the mesh, mm.
    pub diagonal: Real,
    /// Tolerance on `max_mm / diagonal`.
    pub tolerance: Real,
    /// Per-vertex distances over the diagonal (for max/mean/p95 in the report).
    #[serde(skip)]
    pub relative: Vec<Real>,
    /// Why the tolerance was missed and what to do, when it was.
    pub miss: Option<String>,
}

impl FitSummary {
    /// `max_mm / diagonal`.
    pub fn max_relative(&self) -> Real {
        self.max_mm / self.diagonal
    }
    /// `mean_mm / diagonal`.
    pub fn mean_relative(&self) -> Real {
        self.mean_mm / self.diagonal
    }
}

/// Projected triangles bucketed over the domain, to tell whether a parameter point lies over
/// the mesh (the fit extends over the whole rectangle, the mesh may not).
#[derive(Debug, Clone, PartialEq)]
struct Footprint {
    tris: Vec<[[Real; 2]; 3]>,
    min: [Real; 2],
    cell: Real,
    n: [usize; 2],
    buckets: Vec<Vec<u32>>,
    tol: Real,
}

impl Footprint {
    fn new(tris: Vec<[[Real; 2]; 3]>, dom: ([Real; 2], [Real; 2]), tol: Real) -> Footprint {
        let (w, h) = (dom.0[1] - dom.0[0], dom.1[1] - dom.1[0]);
        let k = (tris.len() as Real).sqrt().ceil().max(1.0);
        let cell = (w.max(h) / k)
            .max(w.max(h) / 4096.0)
            .max(Real::MIN_POSITIVE);
        let n = [
            ((w / cell).ceil() as usize).max(1),
            ((h / cell).ceil() as usize).max(1),
        ];
        let min = [dom.0[0], dom.1[0]];
        let mut buckets = vec![Vec::new(); n[0] * n[1]];
        let c = |x: Real, k: usize| (((x - min[k]) / cell).floor().max(0.0) as usize).min(n[k] - 1);
        for (t, p) in tris.iter().enumerate() {
            let lo = [0, 1].map(|k| p.iter().map(|q| q[k]).fold(Real::INFINITY, Real::min));
            let hi = [0, 1].map(|k| p.iter().map(|q| q[k]).fold(Real::NEG_INFINITY, Real::max));
            for j in c(lo[1] - tol, 1)..=c(hi[1] + tol, 1) {
                for i in c(lo[0] - tol, 0)..=c(hi[0] + tol, 0) {
                    buckets[j * n[0] + i].push(t as u32);
                }
            }
        }
        Footprint {
            tris,
            min,
            cell,
            n,
            buckets,
            tol,
        }
    }

    fn covers(&self, u: Real, v: Real) -> bool {
        // Cells are clamped: a point on the far edge of the domain falls just past the last.
        let cell = |x: Real, k: usize| {
            let c = ((x - self.min[k]) / self.cell).floor();
            (c >= -1.0 && c <= self.n[k] as Real).then(|| (c.max(0.0) as usize).min(self.n[k] - 1))
        };
        let (Some(i), Some(j)) = (cell(u, 0), cell(v, 1)) else {
            return false;
        };
        self.buckets[j * self.n[0] + i].iter().any(|&t| {
            let [a, b, c] = self.tris[t as usize];
            // Signed distances to the three edges (counter-clockwise triangles).
            let side = |p: [Real; 2], q: [Real; 2]| {
                let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
                let len = dx.hypot(dy);
                ((u - p[0]) * dy - (v - p[1]) * dx) / len
            };
            side(a, b) <= self.tol && side(b, c) <= self.tol && side(c, a) <= self.tol
        })
    }
}

/// A design mesh as a smooth parametric surface: `f(u, v) = origin + u e1 + v e2 + s(u, v) e3`
/// with `s` a cubic B-spline over the rectangle that holds the projected mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedSurface {
    frame: Frame,
    height: Patch,
    dom: ([Real; 2], [Real; 2]),
    footprint: Footprint,
    seed: (Real, Real),
    summary: FitSummary,
}

/// The projected mesh: triangles, per-vertex local coordinates and area weights.
struct Samples {
    uvh: Vec<[Real; 3]>,
    weight: Vec<Real>,
    dom: ([Real; 2], [Real; 2]),
    area: Real,
    count: usize,
}

impl FittedSurface {
    /// Fits a height field to `mesh` (any polygons, fan-triangulated), doubling the control
    /// grid until the control spacing reaches the vertex spacing, the refinement stalls (noise)
    /// or the control-point limit is hit. It does not stop once the vertex deviation meets
    /// `opts.tolerance`: curvature converges only as h² where positions converge as h⁴, so a
    /// fit that barely meets the tolerance can still turn principal directions by 15°. A missed
    /// tolerance is recorded in the summary, not an error.
    pub fn fit(mesh: &PolyMesh, opts: &FitOptions) -> Result<FittedSurface, FitError> {
        let tris: Vec<[usize; 3]> = mesh
            .faces
            .iter()
            .filter(|f| f.len() >= 3 && f.iter().all(|&v| v < mesh.vertices.len()))
            .flat_map(|f| (1..f.len() - 1).map(move |k| [f[0], f[k], f[k + 1]]))
            .collect();
        let bbox = mesh.bbox();
        let diagonal = bbox.diagonal();
        let min_area = 1e-15 * diagonal * diagonal;
        let tris: Vec<[usize; 3]> = tris
            .into_iter()
            .filter(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i]);
                (b - a).cross(&(c - a)).norm() > min_area
            })
            .collect();
        if tris.is_empty() || diagonal.is_nan() || diagonal <= 0.0 {
            return Err(FitError::Empty);
        }
        let (frame, projection) = choose_frame(mesh, &tris)?;
        let samples = project(mesh, &tris, &frame);
        let steepest = tris
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i]);
                let an = (b - a).cross(&(c - a));
                (an.dot(&frame.e[2]) / an.norm())
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees()
            })
            .fold(0.0, Real::max);
        let tol_mm = opts.tolerance * diagonal;

        let ([u0, u1], [v0, v1]) = samples.dom;
        let (w, h) = (u1 - u0, v1 - v0);
        let long = w.max(h);
        let spacing = (samples.area / samples.count as Real).sqrt();
        let finest = MIN_SPACING_PER_SAMPLE * spacing;
        let spans_for = |hc: Real| {
            [
                ((w / hc).round() as usize).max(1),
                ((h / hc).round() as usize).max(1),
            ]
        };
        let mut hc = long / COARSEST_SPANS as Real;
        let mut best: Option<(Patch, Vec<Real>)> = None;
        // Why the refinement stopped, in words for a miss.
        let stop;
        loop {
            let spans = spans_for(hc);
            let patch = solve(&samples, spans, opts.fairness)?;
            let dev: Vec<Real> = samples
                .uvh
                .iter()
                .zip(&samples.weight)
                .filter(|(_, w)| **w > 0.0)
                .map(|(p, _)| (patch.value(p[0], p[1]) - p[2]).abs())
                .collect();
            let (_, mean) = stats(&dev);
            if let Some((_, prev)) = &best {
                let (_, prev_mean) = stats(prev);
                if spans[0].max(spans[1]) >= 2 * STALL_MIN_SPANS && mean > STALL_RATIO * prev_mean {
                    stop = format!(
                        "doubling the control grid to {}×{} spans lowered the mean deviation only \
                         from {prev_mean:.3} mm to {mean:.3} mm: the mesh is noisy or has creases \
                         finer than its vertex spacing, which a smooth surface does not follow; \
                         smooth the mesh, or raise `surface.fit.tolerance` if the noise is \
                         acceptable",
                        spans[0], spans[1]
                    );
                    break;
                }
            }
            let (max, _) = stats(&dev);
            best = Some((patch, dev));
            let next = spans_for(0.5 * hc);
            if 0.5 * hc < finest {
                stop = format!(
                    "the control grid reached twice the mean vertex spacing ({spacing:.0} mm) \
                     with the largest deviation still at {max:.3} mm: the mesh is too coarse or \
                     too bumpy for the tolerance; give a finer mesh, or raise \
                     `surface.fit.tolerance`"
                );
                break;
            }
            if (next[0] + 3) * (next[1] + 3) > opts.max_control_points {
                stop = format!(
                    "{} control points would be needed for the next refinement, over \
                     `surface.fit.max_control_points` = {}; raise it, or raise \
                     `surface.fit.tolerance`",
                    (next[0] + 3) * (next[1] + 3),
                    opts.max_control_points
                );
                break;
            }
            hc *= 0.5;
        }
        let (patch, dev) = best.expect("at least one fit");
        let (max, mean) = stats(&dev);
        let miss = (max > tol_mm).then(|| {
            if steepest > STEEP_SLOPE_DEG {
                format!(
                    "the mesh is steep over its {projection} (up to {steepest:.0}°), which a \
                     height field resolves poorly (a fit over a parametrisation of the mesh is \
                     not available yet); {stop}"
                )
            } else {
                stop
            }
        });
        let tris2: Vec<[[Real; 2]; 3]> = tris
            .iter()
            .map(|t| {
                let p = t.map(|i| samples.uvh[i]);
                let q = [[p[0][0], p[0][1]], [p[1][0], p[1][1]], [p[2][0], p[2][1]]];
                let cross = (q[1][0] - q[0][0]) * (q[2][1] - q[0][1])
                    - (q[2][0] - q[0][0]) * (q[1][1] - q[0][1]);
                if cross < 0.0 { [q[0], q[2], q[1]] } else { q }
            })
            .collect();
        let footprint = Footprint::new(tris2, samples.dom, FOOTPRINT_TOLERANCE * diagonal);
        let centre = [0.5 * (u0 + u1), 0.5 * (v0 + v1)];
        let seed = samples
            .uvh
            .iter()
            .zip(&samples.weight)
            .filter(|(_, w)| **w > 0.0)
            .map(|(p, _)| (p[0], p[1]))
            .min_by(|a, b| {
                let d = |p: &(Real, Real)| (p.0 - centre[0]).hypot(p.1 - centre[1]);
                d(a).total_cmp(&d(b))
            })
            .unwrap_or((centre[0], centre[1]));
        Ok(FittedSurface {
            frame,
            dom: samples.dom,
            summary: FitSummary {
                projection: projection.to_string(),
                spans: [patch.bu.spans(), patch.bv.spans()],
                samples: dev.len(),
                max_mm: max,
                mean_mm: mean,
                diagonal,
                tolerance: opts.tolerance,
                relative: dev.iter().map(|d| d / diagonal).collect(),
                miss,
            },
            height: patch,
            footprint,
            seed,
        })
    }

    /// How the fit was made and how close it is.
    pub fn summary(&self) -> &FitSummary {
        &self.summary
    }

    /// Parameters of a point (its projection onto the plane).
    pub fn uv_of(&self, p: &Vec3) -> (Real, Real) {
        let l = self.frame.local(p);
        (l[0], l[1])
    }

    /// Whether the parameter point lies over the mesh (the fit's rectangle may reach beyond
    /// the mesh, where it only continues smoothly).
    pub fn covers(&self, u: Real, v: Real) -> bool {
        self.footprint.covers(u, v)
    }

    /// Seed for a principal-line trace: the mesh vertex nearest the middle of the domain, so
    /// that the seed lies on the mesh even where the middle is a hole (the opening of a dome,
    /// which is also an umbilic of it).
    pub fn seed(&self) -> (Real, Real) {
        self.seed
    }

    /// The faces of `layout` whose every vertex lies over the mesh, unused vertices dropped;
    /// the grid structure is kept only when no face was dropped.
    pub fn trim(&self, layout: &PolyMesh) -> PolyMesh {
        let inside: Vec<bool> = layout
            .vertices
            .iter()
            .map(|p| {
                let (u, v) = self.uv_of(p);
                self.covers(u, v)
            })
            .collect();
        let keep: Vec<&Vec<usize>> = layout
            .faces
            .iter()
            .filter(|f| f.iter().all(|&v| inside[v]))
            .collect();
        if keep.len() == layout.faces.len() {
            return layout.clone();
        }
        let mut remap = vec![usize::MAX; layout.vertices.len()];
        let mut vertices = Vec::new();
        let faces = keep
            .into_iter()
            .map(|f| {
                f.iter()
                    .map(|&v| {
                        if remap[v] == usize::MAX {
                            remap[v] = vertices.len();
                            vertices.push(layout.vertices[v]);
                        }
                        remap[v]
                    })
                    .collect()
            })
            .collect();
        PolyMesh::new(vertices, faces)
    }
}

impl ParametricSurface for FittedSurface {
    fn domain(&self) -> ([Real; 2], [Real; 2]) {
        self.dom
    }
    fn eval(&self, u: Real, v: Real) -> Vec3 {
        let [e1, e2, e3] = self.frame.e;
        self.frame.origin + u * e1 + v * e2 + self.height.value(u, v) * e3
    }
    fn derivatives(&self, u: Real, v: Real) -> [Vec3; 5] {
        let [e1, e2, e3] = self.frame.e;
        let d = self.height.derivatives(u, v);
        [
            e1 + d[1] * e3,
            e2 + d[2] * e3,
            d[3] * e3,
            d[4] * e3,
            d[5] * e3,
        ]
    }
    fn du(&self, u: Real, v: Real) -> Vec3 {
        self.derivatives(u, v)[0]
    }
    fn dv(&self, u: Real, v: Real) -> Vec3 {
        self.derivatives(u, v)[1]
    }
    fn duu(&self, u: Real, v: Real) -> Vec3 {
        self.derivatives(u, v)[2]
    }
    fn duv(&self, u: Real, v: Real) -> Vec3 {
        self.derivatives(u, v)[3]
    }
    fn dvv(&self, u: Real, v: Real) -> Vec3 {
        self.derivatives(u, v)[4]
    }
}

/// Max and mean of non-negative values (0 for none).
fn stats(d: &[Real]) -> (Real, Real) {
    let max = d.iter().copied().fold(0.0, Real::max);
    let mean = if d.is_empty() {
        0.0
    } else {
        d.iter().sum::<Real>() / d.len() as Real
    };
    (max, mean)
}

/// The plan (z up, or down for a mesh whose faces point down) when the mesh is a height field
/// over it, else the least-squares plane of the vertices; the first frame over which every
/// triangle faces the same way, not too steeply.
fn choose_frame(mesh: &PolyMesh, tris: &[[usize; 3]]) -> Result<(Frame, &'static str), FitError> {
    let pts = &mesh.vertices;
    let n = pts.len() as Real;
    let centre: Vec3 = pts.iter().sum::<Vec3>() / n;
    let mut cov = nalgebra::Matrix3::<Real>::zeros();
    for p in pts {
        let d = p - centre;
        cov += d * d.transpose();
    }
    let eig = nalgebra::SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let pca = [0, 1, 2].map(|k| Vec3::from(eig.eigenvectors.column(order[k])));
    let area_vec: Vec3 = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| pts[i]);
            (b - a).cross(&(c - a))
        })
        .sum();
    let orient = |e1: Vec3, e3: Vec3| {
        // Normal along the faces' mean orientation; e2 completes a right-handed frame.
        let (e1, e3) = if e3.dot(&area_vec) < 0.0 {
            (e1, -e3)
        } else {
            (e1, e3)
        };
        Frame {
            origin: Vec3::zeros(),
            e: [e1, e3.cross(&e1), e3],
        }
    };
    let plan = if area_vec.z < 0.0 {
        Frame {
            origin: Vec3::zeros(),
            e: [Vec3::y(), Vec3::x(), -Vec3::z()],
        }
    } else {
        Frame {
            origin: Vec3::zeros(),
            e: [Vec3::x(), Vec3::y(), Vec3::z()],
        }
    };
    let candidates = [(plan, "plan"), (orient(pca[0], pca[2]), "mean plane")];
    let mut worst = (0, "faces away from the projection");
    for (frame, name) in candidates {
        let bad = tris.iter().position(|t| {
            let [a, b, c] = t.map(|i| pts[i]);
            let an = (b - a).cross(&(c - a));
            an.dot(&frame.e[2]) <= MIN_PROJECTION_COS * an.norm()
        });
        match bad {
            None => return Ok((frame, name)),
            Some(t) => {
                let an = {
                    let [a, b, c] = tris[t].map(|i| pts[i]);
                    (b - a).cross(&(c - a))
                };
                let how = if an.dot(&frame.e[2]) < 0.0 {
                    "faces away from the projection"
                } else {
                    "stands vertical over the projection"
                };
                if name == "mean plane" {
                    worst = (t, how);
                }
            }
        }
    }
    Err(FitError::NotHeightField {
        triangle: worst.0,
        how: worst.1,
    })
}

/// Local coordinates of every vertex, area weights (a third of each adjacent projected
/// triangle) and the domain.
fn project(mesh: &PolyMesh, tris: &[[usize; 3]], frame: &Frame) -> Samples {
    let uvh: Vec<[Real; 3]> = mesh.vertices.iter().map(|p| frame.local(p)).collect();
    let mut weight = vec![0.0; uvh.len()];
    let mut area = 0.0;
    for t in tris {
        let [a, b, c] = t.map(|i| uvh[i]);
        let ar = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])).abs();
        area += ar;
        for &i in t {
            weight[i] += ar / 3.0;
        }
    }
    let mut lo = [Real::INFINITY; 2];
    let mut hi = [Real::NEG_INFINITY; 2];
    for (p, w) in uvh.iter().zip(&weight) {
        if *w > 0.0 {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let count = weight.iter().filter(|w| **w > 0.0).count();
    for w in &mut weight {
        *w /= area;
    }
    Samples {
        uvh,
        weight,
        dom: ([lo[0], hi[0]], [lo[1], hi[1]]),
        area,
        count,
    }
}

/// Least-squares spline with `spans` control spans: minimises the area-weighted mean squared
/// height residual plus `fairness` times the thin-plate energy (scaled by the control spacing
/// to be dimensionless, per unit domain area).
fn solve(s: &Samples, spans: [usize; 2], fairness: Real) -> Result<Patch, FitError> {
    let ([u0, u1], [v0, v1]) = s.dom;
    let bu = UniformCubic::new(u0, u1, spans[0]);
    let bv = UniformCubic::new(v0, v1, spans[1]);
    let (nu, nv) = (bu.count(), bv.count());
    let n = nu * nv;
    // Lower-triangular pattern: column (i, j) holds rows (i', j') with j ≤ j' ≤ j + 3,
    // |i' - i| ≤ 3, and i' ≥ i when j' = j, in increasing row order.
    let lo_i = |i: usize, dj: usize| if dj == 0 { i } else { i.saturating_sub(3) };
    let hi_i = |i: usize| (i + 3).min(nu - 1);
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::with_capacity(n * 25);
    // Offset of block dj inside column c.
    let mut block = vec![[0usize; 4]; n];
    col_ptr.push(0);
    for j in 0..nv {
        for i in 0..nu {
            let c = j * nu + i;
            let start = row_idx.len();
            for (dj, offset) in block[c].iter_mut().enumerate() {
                if j + dj >= nv {
                    break;
                }
                *offset = row_idx.len() - start;
                for ii in lo_i(i, dj)..=hi_i(i) {
                    row_idx.push((j + dj) * nu + ii);
                }
            }
            col_ptr.push(row_idx.len());
        }
    }
    let pos = |c: usize, r: usize| {
        // r >= c in the band.
        let (i, j) = (c % nu, c / nu);
        let (ii, jj) = (r % nu, r / nu);
        let dj = jj - j;
        col_ptr[c] + block[c][dj] + ii - lo_i(i, dj)
    };
    let mut values = vec![0.0; row_idx.len()];
    let mut rhs = vec![0.0; n];
    let mean_h: Real = s
        .uvh
        .iter()
        .zip(&s.weight)
        .map(|(p, w)| p[2] * w)
        .sum::<Real>();
    for (p, &w) in s.uvh.iter().zip(&s.weight) {
        if w <= 0.0 {
            continue;
        }
        let (iu, a) = bu.eval(p[0]);
        let (iv, b) = bv.eval(p[1]);
        let mut idx = [0usize; 16];
        let mut val = [0.0; 16];
        for q in 0..4 {
            for k in 0..4 {
                idx[4 * q + k] = (iv + q) * nu + iu + k;
                val[4 * q + k] = a[0][k] * b[0][q];
            }
        }
        let h = p[2] - mean_h;
        for x in 0..16 {
            rhs[idx[x]] += w * val[x] * h;
            for y in 0..16 {
                if idx[y] >= idx[x] {
                    values[pos(idx[x], idx[y])] += w * val[x] * val[y];
                }
            }
        }
    }
    // Thin-plate term: (hu⁴ G2u ⊗ G0v + 2 hu² hv² G1u ⊗ G1v + hv⁴ G0u ⊗ G2v) / area.
    let (hu, hv) = (bu.span_length(), bv.span_length());
    let gu = [bu.gram(0), bu.gram(1), bu.gram(2)];
    let gv = [bv.gram(0), bv.gram(1), bv.gram(2)];
    let g = |m: &Vec<[Real; 4]>, a: usize, b: usize| {
        let (lo, hi) = (a.min(b), a.max(b));
        if hi - lo > 3 { 0.0 } else { m[lo][hi - lo] }
    };
    let scale = fairness / ((u1 - u0) * (v1 - v0)).max(Real::MIN_POSITIVE);
    let (cu, cuv, cv) = (
        hu.powi(4) * scale,
        2.0 * hu * hu * hv * hv * scale,
        hv.powi(4) * scale,
    );
    for c in 0..n {
        let (i, j) = (c % nu, c / nu);
        for k in col_ptr[c]..col_ptr[c + 1] {
            let r = row_idx[k];
            let (ii, jj) = (r % nu, r / nu);
            values[k] += cu * g(&gu[2], i, ii) * g(&gv[0], j, jj)
                + cuv * g(&gu[1], i, ii) * g(&gv[1], j, jj)
                + cv * g(&gu[0], i, ii) * g(&gv[2], j, jj);
        }
    }
    let max_diag = (0..n).map(|c| values[col_ptr[c]]).fold(0.0, Real::max);
    for c in 0..n {
        values[col_ptr[c]] += RIDGE * max_diag;
    }
    let mut solver = SpdSolver::new(n, col_ptr, row_idx).map_err(FitError::Solve)?;
    solver.factor(&values).map_err(FitError::Solve)?;
    if !solver.solve(&mut rhs) {
        return Err(FitError::Solve("no factorisation".into()));
    }
    for c in &mut rhs {
        *c += mean_h;
    }
    Ok(Patch { bu, bv, coef: rhs })
}
