//! A smooth surface fitted to a design mesh: a height field over a plane (the plan for roofs
//! and canopies, the mesh's mean plane for a facade) or, for steep or overhanging disc-shaped
//! meshes, a map over a harmonic parametrisation of the mesh onto a rectangle; least-squares
//! cubic B-splines with a thin-plate fairness term, so a triangle mesh from CAD gets the exact
//! derivatives that principal-line layouts and curvature analysis need.

use super::ParametricSurface;
use super::bspline::{CubicBasis, Patch, UniformCubic};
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
/// Parameter-correction passes per refinement level of a map fit (each: foot points, refit),
/// every level starting again from the mesh's own parametrisation.
const PARAMETER_CORRECTIONS: usize = 2;
/// A foot-point search stops once a step moves the parameters by less than this fraction of
/// the domain's size (far below the vertex spacing, so the parameters are exact for the fit).
const FOOT_POINT_STEP: Real = 1e-9;
/// Gauss-Newton steps of an inverse lookup on a map (from the nearest mesh vertex, a few
/// suffice: the start is within a vertex spacing).
const INVERSE_STEPS: usize = 8;
/// Smallest cotangent weight of the fallback parametrisations: obtuse triangles give negative
/// weights, which can fold a map; clamped, every weight is positive and the map of a disc
/// with its boundary fixed on a convex rectangle is an embedding (Tutte). Clamping costs
/// accuracy (a jittered dome's Gaussian curvature was 23 % of its range off with clamped
/// weights and the boundary fixed by arc length, 2.5 % with the exact weights and sliding
/// sides), so the exact weights come first.
const MIN_COTAN_WEIGHT: Real = 1e-3;
/// A boundary vertex whose interior angle is below this (radians, 135°) can be a corner of the
/// rectangle the harmonic parametrisation maps the boundary onto.
const MAX_CORNER_ANGLE: Real = 0.75 * std::f64::consts::PI;
/// Relative ridge added to the normal equations so that a control point no sample and no
/// fairness reaches (impossible with the thin-plate term, but cheap insurance) stays at zero.
const RIDGE: Real = 1e-12;
/// Points count as over the mesh when within this fraction of the bbox diagonal of a
/// projected triangle (layout vertices on the boundary land there up to round-off).
const FOOTPRINT_TOLERANCE: Real = 1e-6;

/// A projected height-field mesh counts as filling its bounding rectangle when it leaves at
/// most this fraction of it bare (round-off of the projected areas).
const RECTANGLE_FILL: Real = 1e-6;
/// Samples along a side when measuring the slowest parameter speed for growing the domain.
const GROWTH_SPEED_SAMPLES: usize = 32;

/// Why a mesh could not be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// The mesh has no triangle of positive area.
    #[error("the mesh has no triangle of positive area to fit a surface to")]
    Empty,
    /// No plane over which every triangle faces the same way (the mesh overhangs or folds), and
    /// no disc with four corners.
    #[error(
        "the mesh is no height field over its plan or its mean plane (triangle {triangle} \
         {how}), nor a disc with four boundary corners that a harmonic parametrisation maps \
         onto a rectangle ({disc}): give the designer's quad layout as `model.init`, or split \
         the mesh into such discs (cut a tube or a vault with an opening open along a line, \
         fill or cut around holes)"
    )]
    NotHeightField {
        /// A triangle (after fan triangulation) that faces away or stands vertical.
        triangle: usize,
        /// What is wrong with it over the best plane tried.
        how: &'static str,
        /// Why the mesh is no disc with four corners.
        disc: NoDisc,
    },
    /// The sparse solve failed (should not happen: the system is positive definite).
    #[error("the least-squares system of the fit could not be solved: {0}")]
    Solve(String),
}

/// Why a mesh has no parametrisation onto a rectangle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoDisc {
    /// Not tried: the mesh is not steep.
    #[error("not tried: the mesh is not steep")]
    NotTried,
    /// No boundary edge at all.
    #[error("it has no boundary: a closed surface")]
    Closed,
    /// More than one boundary loop.
    #[error("its boundary is {loops} loops, so it has holes or openings; a disc has one")]
    Loops {
        /// Number of boundary loops.
        loops: usize,
    },
    /// A vertex where two boundary loops touch, or handles.
    #[error(
        "it is not of disc topology (boundary vertex {vertex} is on two boundary loops, or the \
         mesh has handles)"
    )]
    Topology {
        /// A boundary vertex where the boundary is not a simple loop (or the first one).
        vertex: usize,
    },
    /// Fewer than four corners.
    #[error("its boundary has {corners} corners sharper than 135°; a rectangle needs four")]
    Corners {
        /// Corners found.
        corners: usize,
    },
    /// Every parametrisation tried folds.
    #[error("every parametrisation of it onto a rectangle folds")]
    Folds,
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

/// How the fit's parameters relate to space.
#[derive(Debug, Clone, PartialEq)]
enum Shape {
    /// `f(u, v) = origin + u e1 + v e2 + s(u, v) e3`.
    Height { frame: Frame, height: Patch },
    /// `f(u, v) = (x(u, v), y(u, v), z(u, v))` over a harmonic parametrisation of the mesh.
    Map { coords: [Patch; 3] },
}

/// A design mesh as a smooth parametric surface: a height field `f(u, v) = origin + u e1 +
/// v e2 + s(u, v) e3` with `s` a cubic B-spline over the rectangle that holds the projected
/// mesh, or, for a steep or overhanging disc-shaped mesh, three cubic B-splines over a
/// harmonic parametrisation of the mesh onto a rectangle.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedSurface {
    shape: Shape,
    /// Parameters of the mesh vertices (for inverse lookups of the map).
    sample_uv: Vec<[Real; 2]>,
    sample_pt: Vec<Vec3>,
    dom: ([Real; 2], [Real; 2]),
    footprint: Footprint,
    seed: (Real, Real),
    summary: FitSummary,
}

/// The mesh in parameter space: per-vertex parameters, values to fit (the height, or x, y, z)
/// and area weights.
struct Samples {
    uv: Vec<[Real; 2]>,
    values: Vec<[Real; 3]>,
    components: usize,
    weight: Vec<Real>,
    dom: ([Real; 2], [Real; 2]),
    area: Real,
    count: usize,
    /// Per sample of a map, whether its `u` and its `v` stay fixed in parameter corrections
    /// (boundary vertices slide along their side of the rectangle); empty for height fields.
    fixed: Vec<[bool; 2]>,
}

impl FittedSurface {
    /// Fits a height field to `mesh` (any polygons, fan-triangulated), doubling the control
    /// grid until the control spacing reaches the vertex spacing, the refinement stalls (noise)
    /// or the control-point limit is hit. It does not stop once the vertex deviation meets
    /// `opts.tolerance`: curvature converges only as h² where positions converge as h⁴, so a
    /// fit that barely meets the tolerance can still turn principal directions by 15°. Then
    /// breakpoints move onto kinks of curvature (see [`KINK_RATIO`]). A missed tolerance is
    /// recorded in the summary, not an error.
    pub fn fit(mesh: &PolyMesh, opts: &FitOptions) -> Result<FittedSurface, FitError> {
        Self::fit_as(mesh, opts, false)
    }

    /// [`FittedSurface::fit`], but a mesh that is a height field over its plane is fitted as
    /// one however steep it is (no harmonic parametrisation): for a layout trimmed by the
    /// vertical curtain through its plan outline, whose grown surface continues the height
    /// field past the outline.
    pub fn fit_height_field_first(
        mesh: &PolyMesh,
        opts: &FitOptions,
    ) -> Result<FittedSurface, FitError> {
        Self::fit_as(mesh, opts, true)
    }

    fn fit_as(
        mesh: &PolyMesh,
        opts: &FitOptions,
        height_first: bool,
    ) -> Result<FittedSurface, FitError> {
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
        let height = choose_frame(mesh, &tris);
        let steepest = height.as_ref().map_or(90.0, |(frame, _)| {
            tris.iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| mesh.vertices[i]);
                    let an = (b - a).cross(&(c - a));
                    (an.dot(&frame.e[2]) / an.norm())
                        .clamp(-1.0, 1.0)
                        .acos()
                        .to_degrees()
                })
                .fold(0.0, Real::max)
        });
        // Steep or overhanging: a parametrisation of the mesh itself, when it is a disc with
        // four corners.
        let harmonic = if steepest > STEEP_SLOPE_DEG && !(height_first && height.is_ok()) {
            disc_parametrisation(mesh, &tris)
        } else {
            Err(NoDisc::NotTried)
        };
        let no_disc = harmonic.as_ref().err().cloned();
        let (frame, projection, mut samples) = match (harmonic, height) {
            (Ok(map), _) => {
                let mut samples = map_samples(mesh, &tris, map);
                even_out(&mut samples, &tris);
                (None, "harmonic parametrisation", samples)
            }
            (Err(_), Ok((frame, name))) => (Some(frame), name, project(mesh, &tris, &frame)),
            (Err(disc), Err(e)) => {
                return Err(match e {
                    FitError::NotHeightField { triangle, how, .. } => FitError::NotHeightField {
                        triangle,
                        how,
                        disc,
                    },
                    other => other,
                });
            }
        };
        let tol_mm = opts.tolerance * diagonal;
        let deviation = |samples: &Samples, patches: &[Patch], k: usize| {
            let [u, v] = samples.uv[k];
            if frame.is_some() {
                (patches[0].value(u, v) - samples.values[k][0]).abs()
            } else {
                let d: Vec<[Real; 6]> = patches.iter().map(|p| p.derivatives(u, v)).collect();
                let f = Vec3::new(d[0][0], d[1][0], d[2][0]);
                let fu = Vec3::new(d[0][1], d[1][1], d[2][1]);
                let fv = Vec3::new(d[0][2], d[1][2], d[2][2]);
                let n = fu.cross(&fv).normalize();
                let p = samples.values[k];
                (f - Vec3::new(p[0], p[1], p[2])).dot(&n).abs()
            }
        };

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
        // The best level so far: its patches, vertex deviations and sample parameters.
        type Level = (Vec<Patch>, Vec<Real>, Vec<[Real; 2]>);
        let mut best: Option<Level> = None;
        // Parameter corrections start from the mesh's own parametrisation on every level: the
        // foot points on a coarse fit are far off (hundreds of mm on a dome's four spans) and
        // would carry that distortion into the finer fits.
        let uv0 = samples.uv.clone();
        // One fit on the breakpoints of `bu` and `bv`: its patches and vertex deviations (the
        // sample parameters corrected in `samples`).
        let fit_level = |samples: &mut Samples,
                         bu: &CubicBasis,
                         bv: &CubicBasis|
         -> Result<(Vec<Patch>, Vec<Real>), FitError> {
            samples.uv.clone_from(&uv0);
            let mut patch = solve(samples, bu, bv, opts.fairness)?;
            if frame.is_none() {
                // Parameter correction: each vertex moves to the parameters of its foot point
                // on the fit, so the map's parameters follow a smooth parametrisation rather
                // than the irregular discrete harmonic map, then the fit is repeated.
                for _ in 0..PARAMETER_CORRECTIONS {
                    correct_parameters(samples, &patch);
                    patch = solve(samples, bu, bv, opts.fairness)?;
                }
            }
            let dev: Vec<Real> = (0..samples.uv.len())
                .filter(|&k| samples.weight[k] > 0.0)
                .map(|k| deviation(samples, &patch, k))
                .collect();
            Ok((patch, dev))
        };
        // Why the refinement stopped, in words for a miss.
        let stop;
        // Whether it stopped because the mesh is noisy.
        let mut noisy = false;
        loop {
            let spans = spans_for(hc);
            let (patch, dev) = fit_level(
                &mut samples,
                &UniformCubic::new(u0, u1, spans[0]).into(),
                &UniformCubic::new(v0, v1, spans[1]).into(),
            )?;
            let (_, mean) = stats(&dev);
            if let Some((_, prev, _)) = &best {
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
                    noisy = true;
                    break;
                }
            }
            let (max, _) = stats(&dev);
            best = Some((patch, dev, samples.uv.clone()));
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
        let (mut patch, mut dev, mut uv) = best.expect("at least one fit");
        // Knot lines: where the fit's third derivative jumps across a breakpoint far more than
        // across the others, the mesh has a kink of curvature nearby (a knot line of the
        // designer's NURBS, a natural spline's knot): curvature is continuous there but its
        // slope is not, which a uniform C2 fit rounds off over a span (curvature error of the
        // span length times the slope's jump, depending on where the kink falls in its span),
        // while a breakpoint on the kink represents it exactly. So that breakpoint moves to
        // where the fit's weighted squared deviation is least (a search over the two spans
        // beside it, each candidate a refit), once per pass and parameter; a noisy mesh's
        // jumps are noise, and it is left as it is.
        if !noisy {
            let min_span = MIN_KNOT_GAP_PER_SAMPLE * spacing;
            let weights: Vec<Real> = samples
                .weight
                .iter()
                .copied()
                .filter(|w| *w > 0.0)
                .collect();
            let objective =
                |dev: &[Real]| -> Real { dev.iter().zip(&weights).map(|(d, w)| w * d * d).sum() };
            let mut placed: [Vec<Real>; 2] = [Vec::new(), Vec::new()];
            let mut current = objective(&dev);
            for _ in 0..KINK_PASSES {
                let mut moved = false;
                for along_u in [true, false] {
                    let d = usize::from(!along_u);
                    let Some(k) = kink_knot(&patch, along_u, &placed[d]) else {
                        continue;
                    };
                    let basis = if along_u { &patch[0].bu } else { &patch[0].bv };
                    let x = basis.breakpoints().to_vec();
                    let (lo, hi) = (x[k - 1] + min_span, x[k + 1] - min_span);
                    placed[d].push(x[k]);
                    if hi <= lo {
                        continue;
                    }
                    let (bu0, bv0) = (patch[0].bu.clone(), patch[0].bv.clone());
                    let try_at = |t: Real,
                                      samples: &mut Samples|
                     -> Result<(Real, Vec<Patch>, Vec<Real>), FitError> {
                        let mut y = x.clone();
                        y[k] = t;
                        let moved = CubicBasis::new(&y).expect("breakpoints increase");
                        let (bu, bv) = if along_u {
                            (moved, bv0.clone())
                        } else {
                            (bu0.clone(), moved)
                        };
                        let (p, dv) = fit_level(samples, &bu, &bv)?;
                        Ok((objective(&dv), p, dv))
                    };
                    // Candidates across the range, then halving steps around the best.
                    let mut best_t = x[k];
                    let mut best_fit: Option<(Real, Level)> = None;
                    let mut consider = |t: Real,
                                        samples: &mut Samples,
                                        best_t: &mut Real|
                     -> Result<(), FitError> {
                        let (e, p, dv) = try_at(t, samples)?;
                        if best_fit.as_ref().is_none_or(|b| e < b.0) {
                            *best_t = t;
                            best_fit = Some((e, (p, dv, samples.uv.clone())));
                        }
                        Ok(())
                    };
                    for c in 0..KNOT_CANDIDATES {
                        let t = lo + (hi - lo) * c as Real / (KNOT_CANDIDATES - 1) as Real;
                        consider(t, &mut samples, &mut best_t)?;
                    }
                    let mut step = (hi - lo) / (KNOT_CANDIDATES - 1) as Real;
                    for _ in 0..KNOT_HALVINGS {
                        step *= 0.5;
                        let centre = best_t;
                        for t in [centre - step, centre + step] {
                            if (lo..=hi).contains(&t) {
                                consider(t, &mut samples, &mut best_t)?;
                            }
                        }
                    }
                    let (e, (p, dv, suv)) = best_fit.expect("at least one candidate");
                    if e < KNOT_GAIN * current {
                        current = e;
                        patch = p;
                        dev = dv;
                        uv = suv;
                        let last = placed[d].len() - 1;
                        placed[d][last] = best_t;
                        moved = true;
                    }
                }
                if !moved {
                    break;
                }
            }
        }
        samples.uv = uv;
        let (max, mean) = stats(&dev);
        let miss = (max > tol_mm).then(|| {
            if frame.is_some() && steepest > STEEP_SLOPE_DEG {
                let why = no_disc.as_ref().map_or(String::new(), |d| format!(": {d}"));
                format!(
                    "the mesh is steep over its {projection} (up to {steepest:.0}°), which a \
                     height field resolves poorly (the fit over a harmonic parametrisation \
                     needs a disc-shaped mesh with four corners{why}); {stop}"
                )
            } else {
                stop
            }
        });
        let tris2: Vec<[[Real; 2]; 3]> = tris
            .iter()
            .map(|t| {
                let q = t.map(|i| samples.uv[i]);
                let cross = (q[1][0] - q[0][0]) * (q[2][1] - q[0][1])
                    - (q[2][0] - q[0][0]) * (q[1][1] - q[0][1]);
                if cross < 0.0 { [q[0], q[2], q[1]] } else { q }
            })
            .collect();
        let footprint = Footprint::new(tris2, samples.dom, FOOTPRINT_TOLERANCE * diagonal);
        let centre = [0.5 * (u0 + u1), 0.5 * (v0 + v1)];
        let seed = samples
            .uv
            .iter()
            .zip(&samples.weight)
            .filter(|(_, w)| **w > 0.0)
            .map(|(p, _)| (p[0], p[1]))
            .min_by(|a, b| {
                let d = |p: &(Real, Real)| (p.0 - centre[0]).hypot(p.1 - centre[1]);
                d(a).total_cmp(&d(b))
            })
            .unwrap_or((centre[0], centre[1]));
        let spans = [patch[0].bu.spans(), patch[0].bv.spans()];
        let shape = match frame {
            Some(frame) => Shape::Height {
                frame,
                height: patch.into_iter().next().expect("one component"),
            },
            None => {
                let mut it = patch.into_iter();
                let mut next = || it.next().expect("three components");
                Shape::Map {
                    coords: [next(), next(), next()],
                }
            }
        };
        let used: Vec<usize> = (0..samples.uv.len())
            .filter(|&k| samples.weight[k] > 0.0)
            .collect();
        Ok(FittedSurface {
            shape,
            sample_uv: used.iter().map(|&k| samples.uv[k]).collect(),
            sample_pt: used.iter().map(|&k| mesh.vertices[k]).collect(),
            dom: samples.dom,
            summary: FitSummary {
                projection: projection.to_string(),
                spans,
                samples: dev.len(),
                max_mm: max,
                mean_mm: mean,
                diagonal,
                tolerance: opts.tolerance,
                relative: dev.iter().map(|d| d / diagonal).collect(),
                miss,
            },
            footprint,
            seed,
        })
    }

    /// How the fit was made and how close it is.
    pub fn summary(&self) -> &FitSummary {
        &self.summary
    }

    /// Parameters of a point: its projection onto the plane of a height field; on a map, the
    /// parameters of its closest fit point near the nearest mesh vertex (Gauss-Newton).
    pub fn uv_of(&self, p: &Vec3) -> (Real, Real) {
        let coords = match &self.shape {
            Shape::Height { frame, .. } => {
                let l = frame.local(p);
                return (l[0], l[1]);
            }
            Shape::Map { coords } => coords,
        };
        let k = (0..self.sample_pt.len())
            .min_by(|&a, &b| {
                (self.sample_pt[a] - p)
                    .norm_squared()
                    .total_cmp(&(self.sample_pt[b] - p).norm_squared())
            })
            .unwrap_or(0);
        let [mut u, mut v] = self.sample_uv.get(k).copied().unwrap_or([0.0, 0.0]);
        let ([u0, u1], [v0, v1]) = self.dom;
        for _ in 0..INVERSE_STEPS {
            let d = coords.each_ref().map(|c| c.derivatives(u, v));
            let f = Vec3::new(d[0][0], d[1][0], d[2][0]);
            let fu = Vec3::new(d[0][1], d[1][1], d[2][1]);
            let fv = Vec3::new(d[0][2], d[1][2], d[2][2]);
            let r = f - p;
            let (e, ff, g) = (fu.norm_squared(), fu.dot(&fv), fv.norm_squared());
            let det = e * g - ff * ff;
            if det.is_nan() || det <= 0.0 {
                break;
            }
            let (a, b) = (fu.dot(&r), fv.dot(&r));
            u = (u - (g * a - ff * b) / det).clamp(u0, u1);
            v = (v - (e * b - ff * a) / det).clamp(v0, v1);
        }
        (u, v)
    }

    /// Whether the parameter point lies over the mesh (the fit's rectangle may reach beyond
    /// the mesh, where it only continues smoothly).
    pub fn covers(&self, u: Real, v: Real) -> bool {
        self.footprint.covers(u, v)
    }

    /// Whether the mesh's outline is the boundary of the fit's parameter rectangle, so that a
    /// layout laid past it can be trimmed to it: always for a map (the parametrisation maps
    /// the mesh onto the rectangle), for a height field when the projected mesh fills its
    /// bounding rectangle (a canopy with a rectangular plan, not an L-shaped or round one).
    pub fn outline_is_rectangle(&self) -> bool {
        match &self.shape {
            Shape::Map { .. } => true,
            Shape::Height { .. } => {
                let ([u0, u1], [v0, v1]) = self.dom;
                let rect = (u1 - u0) * (v1 - v0);
                let area: Real = self
                    .footprint
                    .tris
                    .iter()
                    .map(|[a, b, c]| {
                        0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))
                    })
                    .sum();
                rect > 0.0 && area >= (1.0 - RECTANGLE_FILL) * rect
            }
        }
    }

    /// The plan coordinates of a point over a height field's projection plane (its
    /// parameters); `None` on a map.
    pub fn plan_uv(&self, p: &Vec3) -> Option<[Real; 2]> {
        match &self.shape {
            Shape::Height { frame, .. } => {
                let l = frame.local(p);
                Some([l[0], l[1]])
            }
            Shape::Map { .. } => None,
        }
    }

    /// Whether the fit is a map over a parametrisation of the mesh (not a height field).
    pub fn is_map(&self) -> bool {
        matches!(self.shape, Shape::Map { .. })
    }

    /// Whether the parameters are plan x and y (a height field over the plan, faces up).
    pub fn plan_parameters(&self) -> bool {
        matches!(&self.shape, Shape::Height { frame, .. }
            if frame.e[0] == Vec3::x() && frame.e[1] == Vec3::y())
    }

    /// The fit on its domain grown by about `length` (mm, on the surface) past every side
    /// that is not `closed`; past the mesh the splines continue as their second-order Taylor
    /// polynomials (see [`UniformCubic`]). Each side grows by `length` over the slowest
    /// parameter speed along it, so the grown band is at least `length` wide.
    pub fn grown(&self, length: Real, closed: [bool; 2]) -> FittedSurface {
        let ([u0, u1], [v0, v1]) = self.dom;
        let slowest = |u_side: bool, at: Real| {
            let (a, b) = if u_side { (v0, v1) } else { (u0, u1) };
            (0..=GROWTH_SPEED_SAMPLES)
                .map(|k| {
                    let t = a + (b - a) * k as Real / GROWTH_SPEED_SAMPLES as Real;
                    let d = if u_side {
                        self.derivatives(at, t)[0]
                    } else {
                        self.derivatives(t, at)[1]
                    };
                    d.norm()
                })
                .fold(Real::INFINITY, Real::min)
        };
        let margin = |u_side: bool, at: Real| {
            let s = slowest(u_side, at);
            if s.is_finite() && s > 0.0 && length.is_finite() && length > 0.0 {
                length / s
            } else {
                0.0
            }
        };
        let mut out = self.clone();
        if !closed[0] {
            out.dom.0 = [u0 - margin(true, u0), u1 + margin(true, u1)];
        }
        if !closed[1] {
            out.dom.1 = [v0 - margin(false, v0), v1 + margin(false, v1)];
        }
        out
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
        if matches!(self.shape, Shape::Map { .. }) {
            // The parametrisation maps the mesh onto the whole rectangle.
            return layout.clone();
        }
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
        match &self.shape {
            Shape::Height { frame, height } => {
                let [e1, e2, e3] = frame.e;
                frame.origin + u * e1 + v * e2 + height.value(u, v) * e3
            }
            Shape::Map { coords } => Vec3::new(
                coords[0].value(u, v),
                coords[1].value(u, v),
                coords[2].value(u, v),
            ),
        }
    }
    fn derivatives(&self, u: Real, v: Real) -> [Vec3; 5] {
        match &self.shape {
            Shape::Height { frame, height } => {
                let [e1, e2, e3] = frame.e;
                let d = height.derivatives(u, v);
                [
                    e1 + d[1] * e3,
                    e2 + d[2] * e3,
                    d[3] * e3,
                    d[4] * e3,
                    d[5] * e3,
                ]
            }
            Shape::Map { coords } => {
                let d = coords.each_ref().map(|c| c.derivatives(u, v));
                [1, 2, 3, 4, 5].map(|k| Vec3::new(d[0][k], d[1][k], d[2][k]))
            }
        }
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

/// An interior breakpoint counts as near a kink when the fit's third derivative across the
/// parameter jumps there by more than this many times the median jump over the interior
/// breakpoints (root mean square along the breakpoint's parameter line): a smooth surface's
/// jumps are the span length times its fourth derivative, alike from breakpoint to
/// breakpoint (at most 3 times the median on the jittered wave, torus and dome), while a
/// kink's stays at the jump of the surface's own third derivative (5.7 times on the
/// surface of revolution of the built-ins).
const KINK_RATIO: Real = 4.0;
/// ... and when that jump times the span length (the curvature error it makes) is above this
/// fraction of the root mean square second derivatives (round-off in the fit of a hypar, a
/// bilinear surface, is not a kink).
const KINK_MIN_RELATIVE: Real = 1e-3;
/// Breakpoints this close to either end are never moved: a fit's third derivative varies more
/// near its ends, where the data stops, with no kink there.
const KINK_END_SPANS: usize = 2;
/// Passes over both parameters, each moving at most one breakpoint per parameter onto a kink.
const KINK_PASSES: usize = 3;
/// A moved breakpoint stays at least this many mean vertex spacings from its neighbours, so
/// that every span keeps about a row of vertices.
const MIN_KNOT_GAP_PER_SAMPLE: Real = 1.0;
/// Evenly spaced candidate positions of a moved breakpoint across its range ...
const KNOT_CANDIDATES: usize = 7;
/// ... then this many halvings of the step around the best one.
const KNOT_HALVINGS: usize = 4;
/// A breakpoint is moved only when that lowers the fit's weighted squared deviation below
/// this fraction of what it was.
const KNOT_GAIN: Real = 0.95;

/// The interior breakpoint (of `u` when `along_u`, else of `v`) nearest a kink of the fit
/// `patches`, if any: the one whose third-derivative jump is largest, above [`KINK_RATIO`]
/// times the median and [`KINK_MIN_RELATIVE`] of the second derivative over its span, not
/// within [`KINK_END_SPANS`] of the ends, and not at a position in `placed`.
fn kink_knot(patches: &[Patch], along_u: bool, placed: &[Real]) -> Option<usize> {
    let p0 = &patches[0];
    let (b, other) = if along_u {
        (&p0.bu, &p0.bv)
    } else {
        (&p0.bv, &p0.bu)
    };
    let nb = b.count();
    let spans = b.spans();
    if spans < 2 * KINK_END_SPANS + 2 {
        return None;
    }
    let x = b.breakpoints();
    let third: Vec<[Real; 4]> = (0..spans).map(|j| b.third(j)).collect();
    // Basis values and derivatives at the middle of each span, for the second derivatives.
    let mid: Vec<[[Real; 4]; 3]> = (0..spans)
        .map(|j| b.eval(0.5 * (x[j] + x[j + 1])).1)
        .collect();
    let at = |i: usize, q: usize| {
        if along_u {
            q * nb + i
        } else {
            i * p0.bu.count() + q
        }
    };
    let ox = other.breakpoints();
    let mut sum = vec![0.0; spans + 1];
    let (mut total, mut curv) = (0.0, 0.0);
    // The coefficients contracted along the other parameter: values, first and second
    // derivatives along it.
    let mut line = [vec![0.0; nb], vec![0.0; nb], vec![0.0; nb]];
    let mut s3 = vec![0.0; spans];
    for j in 0..other.spans() {
        let h = ox[j + 1] - ox[j];
        for f in [0.25, 0.75] {
            let (iq, m) = other.eval(ox[j] + f * h);
            for p in patches {
                for (d, l) in line.iter_mut().enumerate() {
                    for (i, c) in l.iter_mut().enumerate() {
                        *c = (0..4).map(|q| p.coef[at(i, iq + q)] * m[d][q]).sum();
                    }
                }
                for (k, s) in s3.iter_mut().enumerate() {
                    *s = (0..4).map(|a| third[k][a] * line[0][k + a]).sum();
                    // The three second derivatives (along, mixed, across) at the span's middle.
                    let s2: Real = (0..3)
                        .map(|d| {
                            let v: Real = (0..4).map(|a| mid[k][2 - d][a] * line[d][k + a]).sum();
                            v * v
                        })
                        .sum();
                    curv += 0.5 * h * s2 / spans as Real;
                }
                for k in 1..spans {
                    sum[k] += 0.5 * h * (s3[k] - s3[k - 1]).powi(2);
                }
            }
            total += 0.5 * h;
        }
    }
    let jump: Vec<Real> = (1..spans).map(|k| (sum[k] / total).sqrt()).collect();
    let curv = (curv / total).sqrt();
    let mut sorted = jump.clone();
    sorted.sort_by(Real::total_cmp);
    let median = sorted[sorted.len() / 2];
    if !(median.is_finite() && median > 0.0) {
        return None;
    }
    let tol = 1e-9 * (x[spans] - x[0]);
    (KINK_END_SPANS..=spans - KINK_END_SPANS)
        .filter(|&k| !placed.iter().any(|t| (t - x[k]).abs() <= tol))
        .filter(|&k| {
            let j = jump[k - 1];
            j > KINK_RATIO * median
                && j * 0.5 * (b.span_length(k - 1) + b.span_length(k)) > KINK_MIN_RELATIVE * curv
        })
        .max_by(|&a, &c| jump[a - 1].total_cmp(&jump[c - 1]))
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
        disc: NoDisc::NotTried,
    })
}

/// Local coordinates of every vertex, area weights (a third of each adjacent projected
/// triangle) and the domain.
fn project(mesh: &PolyMesh, tris: &[[usize; 3]], frame: &Frame) -> Samples {
    let uvh: Vec<[Real; 3]> = mesh.vertices.iter().map(|p| frame.local(p)).collect();
    let uv: Vec<[Real; 2]> = uvh.iter().map(|p| [p[0], p[1]]).collect();
    let values: Vec<[Real; 3]> = uvh.iter().map(|p| [p[2], 0.0, 0.0]).collect();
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
        uv,
        values,
        components: 1,
        weight,
        dom: ([lo[0], hi[0]], [lo[1], hi[1]]),
        area,
        count,
        fixed: Vec::new(),
    }
}

/// Least-squares spline with `spans` control spans: minimises the area-weighted mean squared
/// height residual plus `fairness` times the thin-plate energy (scaled by the control spacing
/// to be dimensionless, per unit domain area).
fn solve(
    s: &Samples,
    bu: &CubicBasis,
    bv: &CubicBasis,
    fairness: Real,
) -> Result<Vec<Patch>, FitError> {
    let ([u0, u1], [v0, v1]) = s.dom;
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
    let m = s.components;
    let mut rhs = vec![vec![0.0; n]; m];
    let mut mean_h = [0.0; 3];
    for (p, w) in s.values.iter().zip(&s.weight) {
        for c in 0..m {
            mean_h[c] += p[c] * w;
        }
    }
    for ((p, val_k), &w) in s.uv.iter().zip(&s.values).zip(&s.weight) {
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
        for x in 0..16 {
            for c in 0..m {
                rhs[c][idx[x]] += w * val[x] * (val_k[c] - mean_h[c]);
            }
            for y in 0..16 {
                if idx[y] >= idx[x] {
                    values[pos(idx[x], idx[y])] += w * val[x] * val[y];
                }
            }
        }
    }
    // Thin-plate term: (hu⁴ G2u ⊗ G0v + 2 hu² hv² G1u ⊗ G1v + hv⁴ G0u ⊗ G2v) / area, with
    // hu and hv the lengths of the spans integrated over (on refined spans the term shrinks
    // with them, as it does when the whole grid is refined).
    let gu = [bu.gram(0), bu.gram_scaled(1, 1), bu.gram_scaled(2, 2)];
    let gv = [bv.gram(0), bv.gram_scaled(1, 1), bv.gram_scaled(2, 2)];
    let g = |m: &Vec<[Real; 4]>, a: usize, b: usize| {
        let (lo, hi) = (a.min(b), a.max(b));
        if hi - lo > 3 { 0.0 } else { m[lo][hi - lo] }
    };
    let scale = fairness / ((u1 - u0) * (v1 - v0)).max(Real::MIN_POSITIVE);
    let (cu, cuv, cv) = (scale, 2.0 * scale, scale);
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
    let mut out = Vec::with_capacity(m);
    for (c, mut coef) in rhs.into_iter().enumerate() {
        if !solver.solve(&mut coef) {
            return Err(FitError::Solve("no factorisation".into()));
        }
        for x in &mut coef {
            *x += mean_h[c];
        }
        out.push(Patch {
            bu: bu.clone(),
            bv: bv.clone(),
            coef,
        });
    }
    Ok(out)
}

/// Samples of a map: the parameters of every vertex, its coordinates as the three values to
/// fit, and a third of the 3D area of its triangles as weight.
fn map_samples(mesh: &PolyMesh, tris: &[[usize; 3]], map: DiscMap) -> Samples {
    let DiscMap { uv, fixed } = map;
    let mut weight = vec![0.0; uv.len()];
    let (mut area3, mut area) = (0.0, 0.0);
    for t in tris {
        let [a, b, c] = t.map(|i| mesh.vertices[i]);
        let ar = 0.5 * (b - a).cross(&(c - a)).norm();
        area3 += ar;
        for &i in t {
            weight[i] += ar / 3.0;
        }
        let [p, q, r] = t.map(|i| uv[i]);
        area += 0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1])).abs();
    }
    for w in &mut weight {
        *w /= area3;
    }
    let mut lo = [Real::INFINITY; 2];
    let mut hi = [Real::NEG_INFINITY; 2];
    for (p, w) in uv.iter().zip(&weight) {
        if *w > 0.0 {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let count = weight.iter().filter(|w| **w > 0.0).count();
    Samples {
        values: mesh.vertices.iter().map(|p| [p.x, p.y, p.z]).collect(),
        uv,
        components: 3,
        weight,
        dom: ([lo[0], hi[0]], [lo[1], hi[1]]),
        area,
        count,
        fixed,
    }
}

/// Evens out a map's sample density where the map crowds it: the rows of a dome's mesh are
/// about evenly spaced on the surface, but its conformal map scales them by the parallel's
/// radius, so they crowd toward the base and spread near the opening (5.6 times fewer per
/// unit of the parameter on the default dome), and a uniform control grid there has about
/// one row of samples per span. Along a parameter whose sample density varies by more than
/// [`WARP_MIN_RATIO`], the parameter is replaced by the mean of itself and a smooth
/// increasing polynomial of it that spreads the samples evenly (the least-squares fit of
/// their ranks, [`rank_warp`]), which evens them out half-way: evenly spread samples alone (the full warp) lose the map's isotropy, and near a dome's
/// opening the short parallels then make the fit's small position errors large curvature
/// errors (Gaussian curvature 2.9 % of its range off there on the jittered default dome,
/// 2.5 % with the conformal map, 0.8 % with the mean). Then both parameters are scaled so
/// that mesh edges are about as long in `u` as in `v`, keeping the parameter area. The warp
/// is separable and maps the rectangle onto a rectangle, side onto side, so parameter lines
/// stay parameter lines. Maps with milder variations (a torus patch, a vault of revolution:
/// at most 2) are left as they are.
fn even_out(s: &mut Samples, tris: &[[usize; 3]]) {
    let used: Vec<usize> = (0..s.uv.len()).filter(|&k| s.weight[k] > 0.0).collect();
    if used.len() < 8 {
        return;
    }
    let lo = [s.dom.0[0], s.dom.1[0]];
    let hi = [s.dom.0[1], s.dom.1[1]];
    if !(hi[0] > lo[0] && hi[1] > lo[1]) {
        return;
    }
    let mut x: Vec<[Real; 2]> =
        s.uv.iter()
            .map(|p| [0, 1].map(|k| ((p[k] - lo[k]) / (hi[k] - lo[k])).clamp(0.0, 1.0)))
            .collect();
    let mut warped = false;
    for k in 0..2 {
        let mut xs: Vec<Real> = used.iter().map(|&i| x[i][k]).collect();
        xs.sort_by(Real::total_cmp);
        if let Some(warp) = rank_warp(&xs, WARP_DEGREE) {
            let slopes: Vec<Real> = (0..=200).map(|j| warp.slope(j as Real / 200.0)).collect();
            let ratio = slopes.iter().copied().fold(0.0, Real::max)
                / slopes.iter().copied().fold(Real::INFINITY, Real::min);
            if ratio.is_nan() || ratio <= WARP_MIN_RATIO {
                continue;
            }
            warped = true;
            for p in &mut x {
                p[k] = (1.0 - WARP_BLEND) * p[k] + WARP_BLEND * warp.eval(p[k]);
            }
        }
    }
    if !warped {
        return;
    }
    // Mean edge extent along each parameter.
    let mut ext = [0.0; 2];
    for t in tris {
        for e in 0..3 {
            let (a, b) = (x[t[e]], x[t[(e + 1) % 3]]);
            for k in 0..2 {
                ext[k] += (a[k] - b[k]).abs();
            }
        }
    }
    if !(ext[0] > 0.0 && ext[1] > 0.0) {
        return;
    }
    // Width over height = ext_v / ext_u, keeping the parameter area.
    let area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
    let ratio = ext[1] / ext[0];
    let (wd, ht) = ((area * ratio).sqrt(), (area / ratio).sqrt());
    for (p, q) in s.uv.iter_mut().zip(&x) {
        *p = [wd * q[0], ht * q[1]];
    }
    s.dom = ([0.0, wd], [0.0, ht]);
    s.area = tris
        .iter()
        .map(|t| {
            let [p, q, r] = t.map(|i| s.uv[i]);
            0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1])).abs()
        })
        .sum();
}

/// Samples of a map are evened out along a parameter only where their density varies by more
/// than this factor along it.
const WARP_MIN_RATIO: Real = 3.0;
/// Weight of the polynomial that spreads a map's samples evenly against the map's own
/// parameter (0: the conformal map, 1: evenly spread samples).
const WARP_BLEND: Real = 0.5;
/// Degree of the polynomial that evens out a map's samples along a parameter.
const WARP_DEGREE: usize = 5;
/// Smallest slope of that polynomial over `[0, 1]` (its mean slope is 1): a flatter warp
/// would crowd the parameter lines where the mesh is sparse.
const WARP_MIN_SLOPE: Real = 0.1;

/// `p(x) = x + x (1 - x) Σ c_j x^j` on `[0, 1]`: fixes both ends.
struct Warp {
    c: Vec<Real>,
}

impl Warp {
    fn eval(&self, x: Real) -> Real {
        let q = self.c.iter().rev().fold(0.0, |acc, c| acc * x + c);
        x + x * (1.0 - x) * q
    }
    fn slope(&self, x: Real) -> Real {
        let q = self.c.iter().rev().fold(0.0, |acc, c| acc * x + c);
        let dq = self
            .c
            .iter()
            .enumerate()
            .skip(1)
            .rev()
            .fold(0.0, |acc, (j, c)| acc * x + j as Real * c);
        1.0 + (1.0 - 2.0 * x) * q + x * (1.0 - x) * dq
    }
}

/// The least-squares polynomial of degree at most `degree` from the sorted coordinates `xs`
/// (in `[0, 1]`) to their ranks (`(i + 1/2) / n`), fixing 0 and 1; the highest degree whose
/// slope stays above [`WARP_MIN_SLOPE`], `None` when only the identity does.
fn rank_warp(xs: &[Real], degree: usize) -> Option<Warp> {
    let n = xs.len() as Real;
    for d in (2..=degree).rev() {
        let m = d - 1;
        let mut a = nalgebra::DMatrix::<Real>::zeros(m, m);
        let mut b = nalgebra::DVector::<Real>::zeros(m);
        for (i, &x) in xs.iter().enumerate() {
            let t = (i as Real + 0.5) / n;
            let base = x * (1.0 - x);
            let phi: Vec<Real> = (0..m).map(|j| base * x.powi(j as i32)).collect();
            for r in 0..m {
                b[r] += phi[r] * (t - x);
                for c in 0..m {
                    a[(r, c)] += phi[r] * phi[c];
                }
            }
        }
        let Some(c) = a.cholesky().map(|ch| ch.solve(&b)) else {
            continue;
        };
        let warp = Warp {
            c: c.iter().copied().collect(),
        };
        let ok = (0..=200).all(|k| {
            let s = warp.slope(k as Real / 200.0);
            s.is_finite() && s >= WARP_MIN_SLOPE
        });
        if ok {
            return Some(warp);
        }
    }
    None
}

/// A parametrisation of a disc-shaped mesh onto a rectangle: per-vertex parameters and, per
/// vertex, whether its `u` and its `v` stay fixed (a boundary vertex keeps the side of the
/// rectangle it lies on while parameter corrections slide it along that side).
struct DiscMap {
    uv: Vec<[Real; 2]>,
    fixed: Vec<[bool; 2]>,
}

/// Minimises `Σ w_ab (x_a - x_b)²` over the edges `(a, b, w_ab)` with `x` given where
/// `fixed` holds a value; returns `x` (0 at vertices in no edge) and the minimum. `None` when
/// the system cannot be factored (negative weights that make it indefinite).
fn harmonic_solve(
    nv: usize,
    edges: &[(usize, usize, Real)],
    fixed: &[Option<Real>],
) -> Option<(Vec<Real>, Real)> {
    let mut index = vec![usize::MAX; nv];
    let mut m = 0;
    for &(a, b, _) in edges {
        for v in [a, b] {
            if fixed[v].is_none() && index[v] == usize::MAX {
                index[v] = m;
                m += 1;
            }
        }
    }
    let mut x: Vec<Real> = fixed.iter().map(|f| f.unwrap_or(0.0)).collect();
    if m > 0 {
        let mut entries: Vec<(usize, usize, Real)> = Vec::with_capacity(2 * edges.len() + m);
        let mut diag = vec![0.0; m];
        let mut rhs = vec![0.0; m];
        for &(a, b, w) in edges {
            for (p, q) in [(a, b), (b, a)] {
                if index[p] == usize::MAX {
                    continue;
                }
                diag[index[p]] += w;
                if index[q] == usize::MAX {
                    rhs[index[p]] += w * x[q];
                } else if index[q] > index[p] {
                    entries.push((index[p], index[q], -w));
                }
            }
        }
        for (k, d) in diag.iter().enumerate() {
            entries.push((k, k, *d));
        }
        entries.sort_unstable_by_key(|&(col, row, _)| (col, row));
        let mut col_ptr = vec![0usize; m + 1];
        let mut row_idx = Vec::with_capacity(entries.len());
        let mut values = Vec::with_capacity(entries.len());
        for &(col, row, val) in &entries {
            col_ptr[col + 1] += 1;
            row_idx.push(row);
            values.push(val);
        }
        for k in 0..m {
            col_ptr[k + 1] += col_ptr[k];
        }
        let mut solver = SpdSolver::new(m, col_ptr, row_idx).ok()?;
        solver.factor(&values).ok()?;
        if !solver.solve(&mut rhs) {
            return None;
        }
        for v in 0..nv {
            if index[v] != usize::MAX {
                x[v] = rhs[index[v]];
            }
        }
    }
    if x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let energy = edges
        .iter()
        .map(|&(a, b, w)| w * (x[a] - x[b]).powi(2))
        .sum();
    Some((x, energy))
}

/// Parametrisation of a disc-shaped mesh onto a rectangle. The boundary loop is split at its
/// four sharpest corners into the rectangle's sides. First choice: the discrete conformal map
/// onto a rectangle, `u` and `v` each harmonic for the cotangent weights (the mesh's exact
/// piecewise-linear Dirichlet energy) with `u` fixed only on the two sides it is constant on
/// and free to slide along the other two (and `v` likewise), the rectangle's proportions from
/// the two energies: it has no corner singularities and follows the surface's own shape
/// (a dome's parallels stay parallels). Fallbacks, where that map folds: the same with
/// clamped weights, then every boundary vertex placed on its side by arc length (the sides
/// the mean lengths of opposite boundary sides) with clamped weights (Tutte: an embedding).
/// `None` when the mesh is no disc, has fewer than four corners, or every map folds.
fn disc_parametrisation(mesh: &PolyMesh, tris: &[[usize; 3]]) -> Result<DiscMap, NoDisc> {
    use std::collections::{HashMap, HashSet};
    let pts = &mesh.vertices;
    let nv = pts.len();
    let directed: HashSet<(usize, usize)> = tris
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .collect();
    let mut next: HashMap<usize, usize> = HashMap::new();
    let mut pinched = None;
    for &(a, b) in &directed {
        if !directed.contains(&(b, a)) && next.insert(a, b).is_some() {
            // A vertex with two outgoing boundary edges: not a disc.
            pinched = Some(pinched.map_or(a, |p: usize| p.min(a)));
        }
    }
    if let Some(vertex) = pinched {
        return Err(NoDisc::Topology { vertex });
    }
    let start = *next.keys().min().ok_or(NoDisc::Closed)?;
    // Every boundary loop, to name how many there are.
    let mut seen: HashSet<usize> = HashSet::new();
    let mut loops = 0;
    let mut starts: Vec<usize> = next.keys().copied().collect();
    starts.sort_unstable();
    for &s0 in &starts {
        if seen.contains(&s0) {
            continue;
        }
        loops += 1;
        let mut cur = s0;
        while seen.insert(cur) {
            cur = *next.get(&cur).ok_or(NoDisc::Topology { vertex: cur })?;
        }
    }
    if loops > 1 {
        return Err(NoDisc::Loops { loops });
    }
    let mut lp = vec![start];
    let mut cur = next[&start];
    while cur != start {
        lp.push(cur);
        cur = *next.get(&cur).ok_or(NoDisc::Topology { vertex: cur })?;
        if lp.len() > next.len() {
            return Err(NoDisc::Topology { vertex: cur });
        }
    }
    let used: HashSet<usize> = tris.iter().flatten().copied().collect();
    let edges = directed.len() - (directed.len() - next.len()) / 2;
    if lp.len() != next.len() || used.len() + tris.len() != edges + 1 {
        // More than one boundary loop, or not of disc topology.
        return Err(NoDisc::Topology { vertex: start });
    }
    // Interior angles at boundary vertices; cotangent weights per edge.
    let mut angle = vec![0.0; nv];
    let mut w: HashMap<(usize, usize), Real> = HashMap::new();
    let mut area = 0.0;
    for t in tris {
        let [a, b, c] = t.map(|i| pts[i]);
        area += 0.5 * (b - a).cross(&(c - a)).norm();
        for k in 0..3 {
            let (i, a, b) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            let (ea, eb) = (pts[a] - pts[i], pts[b] - pts[i]);
            let ang = ea.angle(&eb);
            angle[i] += ang;
            let cot = ea.dot(&eb) / ea.cross(&eb).norm().max(Real::MIN_POSITIVE);
            *w.entry((a.min(b), a.max(b))).or_default() += 0.5 * cot;
        }
    }
    let mut cand: Vec<usize> = (0..lp.len())
        .filter(|&k| angle[lp[k]] < MAX_CORNER_ANGLE)
        .collect();
    if cand.len() < 4 {
        return Err(NoDisc::Corners {
            corners: cand.len(),
        });
    }
    cand.sort_by(|&a, &b| angle[lp[a]].total_cmp(&angle[lp[b]]));
    let mut corners: Vec<usize> = cand[..4].to_vec();
    corners.sort_unstable();
    // Arc length along the loop from the first corner; `c[s]..=c[s + 1]` is side `s` (0: v = 0,
    // 1: u = width, 2: v = height, 3: u = 0).
    let n = lp.len();
    let at = |k: usize| lp[(corners[0] + k) % n];
    let mut arc = vec![0.0; n + 1];
    for k in 0..n {
        arc[k + 1] = arc[k] + (pts[at(k + 1)] - pts[at(k)]).norm();
    }
    let c: Vec<usize> = corners
        .iter()
        .map(|&k| (k + n - corners[0]) % n)
        .chain([n])
        .collect();
    let mut fixed = vec![[false; 2]; nv];
    for s in 0..4 {
        for k in c[s]..=c[s + 1] {
            fixed[at(k)][1 - s % 2] = true;
        }
    }
    let mut edge_list: Vec<(usize, usize, Real)> =
        w.iter().map(|(&(a, b), &x)| (a, b, x)).collect();
    edge_list.sort_unstable_by_key(|e| (e.0, e.1));
    let clamped: Vec<(usize, usize, Real)> = edge_list
        .iter()
        .map(|&(a, b, x)| (a, b, x.max(MIN_COTAN_WEIGHT)))
        .collect();
    let embedded = |uv: &[[Real; 2]]| {
        tris.iter().all(|t| {
            let [p, q, r] = t.map(|i| uv[i]);
            (q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1]) > 0.0
        })
    };
    // The conformal map onto a rectangle: u is 0 on side 3 and 1 on side 1, free on sides 0
    // and 2 (natural boundary condition: the parameter lines meet those sides at right
    // angles); v likewise.
    let conformal = |weights: &[(usize, usize, Real)]| -> Option<Vec<[Real; 2]>> {
        let mut fu = vec![None; nv];
        let mut fv = vec![None; nv];
        for s in 0..4 {
            for k in c[s]..=c[s + 1] {
                let v = at(k);
                match s {
                    0 => fv[v] = Some(0.0),
                    1 => fu[v] = Some(1.0),
                    2 => fv[v] = Some(1.0),
                    _ => fu[v] = Some(0.0),
                }
            }
        }
        let (x, ex) = harmonic_solve(nv, weights, &fu)?;
        let (y, ey) = harmonic_solve(nv, weights, &fv)?;
        if ex.is_nan() || ey.is_nan() || ex <= 0.0 || ey <= 0.0 {
            return None;
        }
        // Equal Dirichlet energies of width·x and height·y (a conformal map), and the
        // rectangle's area that of the mesh.
        let ratio = (ex / ey).sqrt();
        let (wd, ht) = ((area / ratio).sqrt(), (area * ratio).sqrt());
        let inside = used
            .iter()
            .all(|&v| (-1e-9..=1.0 + 1e-9).contains(&x[v]) && (-1e-9..=1.0 + 1e-9).contains(&y[v]));
        let uv: Vec<[Real; 2]> = (0..nv).map(|v| [wd * x[v], ht * y[v]]).collect();
        (inside && embedded(&uv)).then_some(uv)
    };
    // Fallback: the boundary on the rectangle by arc length.
    let fixed_boundary = || -> Option<Vec<[Real; 2]>> {
        let side = |s: usize| arc[c[s + 1]] - arc[c[s]];
        let (wd, ht) = (0.5 * (side(0) + side(2)), 0.5 * (side(1) + side(3)));
        let rect = [[0.0, 0.0], [wd, 0.0], [wd, ht], [0.0, ht], [0.0, 0.0]];
        let mut fu = vec![None; nv];
        let mut fv = vec![None; nv];
        for s in 0..4 {
            for k in c[s]..c[s + 1] {
                let t = (arc[k] - arc[c[s]]) / side(s).max(Real::MIN_POSITIVE);
                let (p, q) = (rect[s], rect[s + 1]);
                fu[at(k)] = Some(p[0] + t * (q[0] - p[0]));
                fv[at(k)] = Some(p[1] + t * (q[1] - p[1]));
            }
        }
        let (x, _) = harmonic_solve(nv, &clamped, &fu)?;
        let (y, _) = harmonic_solve(nv, &clamped, &fv)?;
        let uv: Vec<[Real; 2]> = (0..nv).map(|v| [x[v], y[v]]).collect();
        embedded(&uv).then_some(uv)
    };
    let uv = conformal(&edge_list)
        .or_else(|| conformal(&clamped))
        .or_else(fixed_boundary)
        .ok_or(NoDisc::Folds)?;
    let uv = (0..nv)
        .map(|v| if used.contains(&v) { uv[v] } else { [0.0, 0.0] })
        .collect();
    Ok(DiscMap { uv, fixed })
}

/// Moves every sample's parameters to its foot point on the fit `coords` (Gauss-Newton from
/// the current parameters, clamped to the domain; boundary vertices stay on their side).
fn correct_parameters(s: &mut Samples, coords: &[Patch]) {
    let ([u0, u1], [v0, v1]) = s.dom;
    let converged = FOOT_POINT_STEP * ((u1 - u0) + (v1 - v0));
    for k in 0..s.uv.len() {
        if s.weight[k] <= 0.0 {
            continue;
        }
        let p = Vec3::new(s.values[k][0], s.values[k][1], s.values[k][2]);
        let [mut u, mut v] = s.uv[k];
        let [fix_u, fix_v] = s.fixed[k];
        for _ in 0..INVERSE_STEPS {
            let d: Vec<[Real; 6]> = coords.iter().map(|c| c.derivatives(u, v)).collect();
            let f = Vec3::new(d[0][0], d[1][0], d[2][0]);
            let fu = Vec3::new(d[0][1], d[1][1], d[2][1]);
            let fv = Vec3::new(d[0][2], d[1][2], d[2][2]);
            let r = f - p;
            let (e, ff, g) = (fu.norm_squared(), fu.dot(&fv), fv.norm_squared());
            let (a, b) = (fu.dot(&r), fv.dot(&r));
            let (du, dv) = match (fix_u, fix_v) {
                (true, true) => break,
                (true, false) => (0.0, -b / g),
                (false, true) => (-a / e, 0.0),
                (false, false) => {
                    let det = e * g - ff * ff;
                    if det.is_nan() || det <= 0.0 {
                        break;
                    }
                    (-(g * a - ff * b) / det, -(e * b - ff * a) / det)
                }
            };
            if !(du.is_finite() && dv.is_finite()) {
                break;
            }
            u = (u + du).clamp(u0, u1);
            v = (v + dv).clamp(v0, v1);
            if du.abs() + dv.abs() <= converged {
                break;
            }
        }
        s.uv[k] = [u, v];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Triangulated `n × m` grid over `[0, w] × [0, h]` with heights `z(x, y)`.
    fn grid(n: usize, m: usize, w: Real, h: Real, z: impl Fn(Real, Real) -> Real) -> PolyMesh {
        let mut mesh = PolyMesh::from_grid(m, n, |r, c| {
            let (x, y) = (w * c as Real / n as Real, h * r as Real / m as Real);
            Vec3::new(x, y, z(x, y))
        });
        mesh.faces = mesh
            .faces
            .iter()
            .flat_map(|f| [vec![f[0], f[1], f[2]], vec![f[0], f[2], f[3]]])
            .collect();
        mesh.grid = None;
        mesh
    }

    #[test]
    fn bicubic_height_field_is_reproduced() {
        // Bicubic polynomials lie in the spline space; only the tiny fairness term biases them.
        let z = |x: Real, y: Real| {
            let (a, b) = (x / 10000.0, y / 8000.0);
            3000.0 + 500.0 * a * a * a - 800.0 * a * b * b + 300.0 * b * b * b * a
        };
        let mesh = grid(60, 40, 10000.0, 8000.0, z);
        // Without fairness the fit is exact; the default fairness biases it by micrometres.
        for (fairness, bar_rel, bar_mm) in [(0.0, 1e-9, 1e-5), (1e-5, 1e-6, 0.05)] {
            let opts = FitOptions {
                fairness,
                ..Default::default()
            };
            let fit = FittedSurface::fit(&mesh, &opts).unwrap();
            let s = fit.summary();
            assert_eq!(s.projection, "plan");
            assert!(s.miss.is_none());
            assert!(
                s.max_relative() < bar_rel,
                "{fairness}: {:e}",
                s.max_relative()
            );
            for &(x, y) in &[(1234.0, 567.0), (5000.0, 4000.0), (9876.0, 7777.0)] {
                let p = fit.eval(x, y);
                assert!((p.x - x).abs() < 1e-9 && (p.y - y).abs() < 1e-9);
                assert!((p.z - z(x, y)).abs() < bar_mm, "{} vs {}", p.z, z(x, y));
            }
            crate::surfaces::test_util::check_derivatives(&fit, 1e-5);
        }
    }

    #[test]
    fn a_kink_of_curvature_gets_a_breakpoint() {
        // A height field whose second derivative across x = 6170 mm has a kink (a knot line of
        // a CAD surface): continuous, its slope jumping from 0 to 6k. Nothing in the fit knows
        // where; a breakpoint must land on it for the curvature to be right beside it.
        let (xk, k) = (6170.0, 6.7e-9);
        let z = |x: Real, y: Real| {
            1000.0 * (x / 5000.0).sin() + 300.0 * (y / 4000.0).cos() + k * (x - xk).max(0.0).powi(3)
        };
        let zxx = |x: Real| -1000.0 / 25e6 * (x / 5000.0).sin() + 6.0 * k * (x - xk).max(0.0);
        let mesh = grid(120, 80, 12000.0, 8000.0, z);
        let fit = FittedSurface::fit(&mesh, &FitOptions::default()).unwrap();
        let range = (0..=1200)
            .map(|i| zxx(10.0 * i as Real))
            .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        let range = range.1 - range.0;
        let mut worst: Real = 0.0;
        for i in 0..=200 {
            let x = xk - 1000.0 + 10.0 * i as Real;
            for y in [2000.0, 4000.0, 6000.0] {
                let d = fit.derivatives(x, y)[2].z;
                worst = worst.max((d - zxx(x)).abs() / range);
            }
        }
        let s = fit.summary();
        // The same grid of uniform spans, without the breakpoint on the kink.
        let tris: Vec<[usize; 3]> = mesh.faces.iter().map(|f| [f[0], f[1], f[2]]).collect();
        let frame = Frame {
            origin: Vec3::zeros(),
            e: [Vec3::x(), Vec3::y(), Vec3::z()],
        };
        let samples = project(&mesh, &tris, &frame);
        let ([u0, u1], [v0, v1]) = samples.dom;
        let uniform = solve(
            &samples,
            &UniformCubic::new(u0, u1, s.spans[0]).into(),
            &UniformCubic::new(v0, v1, s.spans[1]).into(),
            FitOptions::default().fairness,
        )
        .unwrap();
        let mut worst_uniform: Real = 0.0;
        for i in 0..=200 {
            let x = xk - 1000.0 + 10.0 * i as Real;
            for y in [2000.0, 4000.0, 6000.0] {
                let d = uniform[0].derivatives(x, y)[3];
                worst_uniform = worst_uniform.max((d - zxx(x)).abs() / range);
            }
        }
        eprintln!(
            "kink: {}x{} spans, deviation max {:.2e}; z_xx within {:.3} % of its range near the \
             kink ({:.3} % on uniform spans)",
            s.spans[0],
            s.spans[1],
            s.max_relative(),
            100.0 * worst,
            100.0 * worst_uniform
        );
        assert!(s.miss.is_none());
        assert!(worst < 0.25 * worst_uniform, "{worst} vs {worst_uniform}");
    }

    #[test]
    fn footprint_and_trim_follow_the_mesh_outline() {
        // An L-shaped plan: the fit spans the square, the footprint only the L.
        let mut mesh = grid(20, 20, 2000.0, 2000.0, |x, y| 0.1 * x + 0.05 * y);
        let keep = |f: &Vec<usize>, m: &PolyMesh| {
            f.iter()
                .all(|&v| m.vertices[v].x <= 1000.0 + 1e-9 || m.vertices[v].y <= 1000.0 + 1e-9)
        };
        let faces: Vec<Vec<usize>> = mesh
            .faces
            .iter()
            .filter(|f| keep(f, &mesh))
            .cloned()
            .collect();
        mesh.faces = faces;
        let fit = FittedSurface::fit(&mesh, &FitOptions::default()).unwrap();
        assert!(fit.covers(500.0, 1900.0) && fit.covers(1900.0, 500.0));
        assert!(
            fit.covers(2000.0, 0.0) && fit.covers(0.0, 2000.0),
            "far corners"
        );
        assert!(!fit.covers(1500.0, 1500.0));
        let layout =
            PolyMesh::from_grid(4, 4, |r, c| fit.eval(500.0 * c as Real, 500.0 * r as Real));
        let trimmed = fit.trim(&layout);
        assert_eq!(trimmed.faces.len(), 12);
        assert!(trimmed.grid.is_none());
        assert_eq!(
            fit.trim(&PolyMesh::from_grid(2, 2, |r, c| {
                fit.eval(500.0 * c as Real, 500.0 * r as Real)
            }))
            .faces
            .len(),
            4
        );
    }

    #[test]
    fn harmonic_map_of_a_flat_rectangle_is_its_plan() {
        // Linear functions are discrete harmonic for cotangent weights, and the rectangle's
        // proportions and area come out as the mesh's.
        let mesh = grid(30, 20, 3000.0, 2000.0, |_, _| 0.0);
        let tris: Vec<[usize; 3]> = mesh.faces.iter().map(|f| [f[0], f[1], f[2]]).collect();
        let map = disc_parametrisation(&mesh, &tris).expect("a disc with four corners");
        for (p, q) in mesh.vertices.iter().zip(&map.uv) {
            assert!(
                (q[0] - p.x).abs() < 1e-6 && (q[1] - p.y).abs() < 1e-6,
                "{p:?} -> {q:?}"
            );
        }
        // Corners are fixed in both parameters, side vertices in one.
        let fixed = map.fixed.iter().filter(|f| f[0] && f[1]).count();
        assert_eq!(fixed, 4);
        assert_eq!(
            map.fixed.iter().filter(|f| f[0] != f[1]).count(),
            2 * (30 + 20 - 2)
        );
        // A closed tube has two boundary loops: no disc.
        let tube = PolyMesh::from_grid(4, 12, |r, c| {
            let a = std::f64::consts::TAU * c as Real / 12.0;
            Vec3::new(a.cos(), a.sin(), r as Real)
        })
        .weld(1e-9);
        let tris: Vec<[usize; 3]> = tube
            .faces
            .iter()
            .flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]])
            .collect();
        assert_eq!(
            disc_parametrisation(&tube, &tris).err(),
            Some(NoDisc::Loops { loops: 2 })
        );
    }

    /// A flat quarter annulus, `nr × nt` quads split into triangles, ring `r` at radius
    /// `radius(r)`: the mesh and its triangles.
    fn annular_sector(
        nr: usize,
        nt: usize,
        radius: impl Fn(usize) -> Real,
    ) -> (PolyMesh, Vec<[usize; 3]>) {
        let mut mesh = PolyMesh::from_grid(nr, nt, |r, c| {
            let rad = radius(r);
            let a = std::f64::consts::FRAC_PI_2 * c as Real / nt as Real;
            Vec3::new(rad * a.cos(), rad * a.sin(), 0.0)
        });
        mesh.faces = mesh
            .faces
            .iter()
            .flat_map(|f| [vec![f[0], f[1], f[2]], vec![f[0], f[2], f[3]]])
            .collect();
        mesh.grid = None;
        let tris = mesh.faces.iter().map(|f| [f[0], f[1], f[2]]).collect();
        (mesh, tris)
    }

    #[test]
    fn crowded_rows_of_a_map_are_evened_out_and_stay_rows() {
        // An annular sector with rings evenly spaced in radius (1000 to 6000 mm): its conformal
        // map is (angle, log radius), so the rings crowd sixfold toward the outer edge.
        let (nr, nt) = (30, 40);
        let (mesh, tris) = annular_sector(nr, nt, |r| 1000.0 + 5000.0 * r as Real / nr as Real);
        let map = disc_parametrisation(&mesh, &tris).expect("a disc with four corners");
        let mut s = map_samples(&mesh, &tris, map);
        // The parameter constant along a ring.
        let k = {
            let (a, b) = (s.uv[0], s.uv[nt]);
            usize::from((a[0] - b[0]).abs() > (a[1] - b[1]).abs())
        };
        let ring = |s: &Samples, r: usize| s.uv[r * (nt + 1) + nt / 2][k];
        let spread = |s: &Samples| {
            let gaps: Vec<Real> = (0..nr)
                .map(|r| (ring(s, r + 1) - ring(s, r)).abs())
                .collect();
            gaps.iter().copied().fold(0.0, Real::max)
                / gaps.iter().copied().fold(Real::INFINITY, Real::min)
        };
        let before = spread(&s);
        let area = (s.dom.0[1] - s.dom.0[0]) * (s.dom.1[1] - s.dom.1[0]);
        even_out(&mut s, &tris);
        let after = spread(&s);
        eprintln!("ring gaps vary {before:.2}-fold, evened out {after:.2}-fold");
        assert!(before > 5.0 && after < 0.5 * before, "{before} -> {after}");
        // Rings stay lines of constant parameter, the rectangle keeps its area.
        for r in 0..=nr {
            let vals: Vec<Real> = (0..=nt).map(|c| s.uv[r * (nt + 1) + c][k]).collect();
            let (lo, hi) = vals
                .iter()
                .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            assert!(hi - lo < 1e-6 * area.sqrt(), "ring {r} bends");
        }
        let area2 = (s.dom.0[1] - s.dom.0[0]) * (s.dom.1[1] - s.dom.1[0]);
        assert!((area2 / area - 1.0).abs() < 1e-9);
        // A flat rectangle's map is even already and stays as it is.
        let flat = grid(30, 20, 3000.0, 2000.0, |_, _| 0.0);
        let tris: Vec<[usize; 3]> = flat.faces.iter().map(|f| [f[0], f[1], f[2]]).collect();
        let map = disc_parametrisation(&flat, &tris).expect("a disc");
        let mut s = map_samples(&flat, &tris, map);
        let uv = s.uv.clone();
        even_out(&mut s, &tris);
        assert_eq!(s.uv, uv);
    }

    #[test]
    fn harmonic_map_of_a_flat_annular_sector_is_log_polar() {
        // The conformal map of a sector of an annulus onto a rectangle is (angle, log radius):
        // circles map to lines of constant v even though the boundary vertices are spaced by
        // arc length along them (a map with the boundary fixed by arc length bends them).
        let (nr, nt) = (20, 30);
        let (mesh, tris) = annular_sector(nr, nt, |r| 1000.0 * 3.0f64.powf(r as Real / nr as Real));
        let map = disc_parametrisation(&mesh, &tris).expect("a disc with four corners");
        let (mut spread_v, mut spread_u): (Real, Real) = (0.0, 0.0);
        // Ring r: same coordinate across the ring; ray c: same other coordinate.
        let ring = |r: usize, k: usize| (0..=nt).map(move |c| (r * (nt + 1) + c, k));
        let k_ring = {
            let a = map.uv[0];
            let b = map.uv[nt];
            if (a[0] - b[0]).abs() < (a[1] - b[1]).abs() {
                0
            } else {
                1
            }
        };
        for r in 0..=nr {
            let vals: Vec<Real> = ring(r, k_ring).map(|(i, k)| map.uv[i][k]).collect();
            let (lo, hi) = vals
                .iter()
                .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            spread_v = spread_v.max(hi - lo);
        }
        for c in 0..=nt {
            let vals: Vec<Real> = (0..=nr)
                .map(|r| map.uv[r * (nt + 1) + c][1 - k_ring])
                .collect();
            let (lo, hi) = vals
                .iter()
                .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            spread_u = spread_u.max(hi - lo);
        }
        // Rings are equally spaced in log radius, so in the map too.
        let step = map.uv[nt + 1][k_ring] - map.uv[0][k_ring];
        let last = map.uv[nr * (nt + 1)][k_ring] - map.uv[(nr - 1) * (nt + 1)][k_ring];
        assert!(spread_v < 1e-6 * step.abs(), "rings bend: {spread_v}");
        assert!(spread_u < 1e-6 * step.abs(), "rays bend: {spread_u}");
        assert!((last / step - 1.0).abs() < 0.02, "{step} vs {last}");
    }
}
