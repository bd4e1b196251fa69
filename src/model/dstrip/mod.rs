//! D-strip models (the paper's section 2): a sequence of curves `p(i, u)`, each a uniform
//! cubic B-spline `p(i, u) = Σ_j b_ij N(γu − j)` over `u ∈ [0, 1]`, all with the same number of
//! control points; the ruled strip between curves `i` and `i + 1` joins `p(i, u)` to
//! `p(i + 1, u)` and is developable exactly when `∂u p`, `Δ_i p` and `Δ_i ∂u p` are linearly
//! dependent.
//!
//! The control points are the unknowns of the solver engine ([`solve`]); residual families
//! are in [`families`]; initial models from planar sections or the rows of a grid mesh in
//! [`init`], from the rows of any quad mesh whose quads can be labelled `(i, j)` in [`grid`].
//! See `docs/dstrip.md`.

pub mod families;
pub mod grid;
pub mod init;
pub mod sampled;

use crate::math::{Real, Vec3};
use crate::quality::Stats;
use crate::solver::engine::{self, Engine, ResidualFamily};
use crate::solver::fairness::Fairness;
use crate::surfaces::Surface;
use crate::surfaces::bspline::UniformCubic;
use families::{Closeness, Developability, NormalHold, PlanarCurves};

/// The figures a D-strip run reports (tolerances may name these).
pub const REPORTED_FIGURES: &[&str] = &[
    "strip_developability_deg",
    "closeness",
    "strip_fairness",
    "unroll_distortion",
    "development_mismatch_mm",
];

/// `model.kind = "dstrip"`: D-strip models, declared to the job reader.
pub struct Dstrip;

impl crate::model::kind::Declared for Dstrip {
    fn name(&self) -> &'static str {
        "dstrip"
    }
    fn reports(&self, name: &str, _job: &crate::job::Job) -> bool {
        REPORTED_FIGURES.contains(&name)
    }
    fn table_use(&self, table: &str) -> crate::model::kind::TableUse {
        // No beams; `[solver]` gives the iteration limit (and, for curves from the run's own
        // PQ mesh, its whole solve), `[fabrication]` the sheets the strips are nested on.
        match table {
            "beams" | "nc1" | "axes" => crate::model::kind::TableUse::Unread,
            _ => crate::model::kind::TableUse::Read,
        }
    }
}

/// Fewest control points per curve (one span).
pub const MIN_CONTROL_POINTS: usize = 4;

/// One strip of a model: the ruled surface between curves `a` and `b` over the parameters
/// `u ∈ [range[0], range[1]]` of the curves' common basis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Strip {
    /// The first boundary curve.
    pub a: usize,
    /// The second boundary curve.
    pub b: usize,
    /// First and last parameter, `0 ≤ range[0] < range[1] ≤ 1`.
    pub range: [Real; 2],
}

/// A D-strip model: control points of every curve, curve after curve, all over one uniform
/// cubic basis on `u ∈ [0, 1]`, and the strips between them, each over its own parameter
/// range. A curve is *active* over the hull of its strips' ranges; control points whose
/// support misses it take no part (they are held in a solve).
#[derive(Debug, Clone, PartialEq)]
pub struct StripModel {
    /// `curves[i][j]` is the control point `b_ij`; every curve has the same count (≥ 4).
    pub curves: Vec<Vec<Vec3>>,
    /// The strips, in order; see [`StripModel::full`] for the plain model.
    pub strips: Vec<Strip>,
}

/// A plane `n · x = d` a curve must lie in (a floor slab).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePlane {
    /// Index of the curve.
    pub curve: usize,
    /// Unit normal.
    pub normal: Vec3,
    /// Offset along the normal (mm).
    pub offset: Real,
}

/// Parameters closer than this (relative to `[0, 1]`) are one.
const SAME_PARAMETER: Real = 1e-9;

impl StripModel {
    /// The plain model: strip `i` between curves `i` and `i + 1` over the whole range.
    pub fn full(curves: Vec<Vec<Vec3>>) -> StripModel {
        let strips = (1..curves.len())
            .map(|i| Strip {
                a: i - 1,
                b: i,
                range: [0.0, 1.0],
            })
            .collect();
        StripModel { curves, strips }
    }

    /// Control points per curve.
    pub fn control_count(&self) -> usize {
        self.curves.first().map_or(0, Vec::len)
    }

    /// Number of strips.
    pub fn strips(&self) -> usize {
        self.strips.len()
    }

    /// The B-spline basis of every curve: `u ∈ [0, 1]`, `control_count − 3` spans
    /// (`γ = spans`).
    pub fn basis(&self) -> UniformCubic {
        UniformCubic::new(0.0, 1.0, self.control_count().saturating_sub(3).max(1))
    }

    /// The parameter range over which curve `i` is active: the hull of its strips' ranges
    /// (`None` for a curve of no strip).
    pub fn curve_range(&self, i: usize) -> Option<[Real; 2]> {
        self.strips
            .iter()
            .filter(|s| s.a == i || s.b == i)
            .map(|s| s.range)
            .reduce(|x, y| [x[0].min(y[0]), x[1].max(y[1])])
    }

    /// The control points of a curve that shape it over `range`.
    pub fn controls(&self, range: [Real; 2]) -> std::ops::Range<usize> {
        controls_over(self.control_count(), range)
    }

    /// The parameters of `us` (ascending, in `[0, 1]`) within `range`: its ends, and those of
    /// `us` strictly between them. For the whole range and `us` from
    /// [`Self::sample_parameters`] (or any list from 0 to 1) that is `us` itself.
    pub fn restrict(&self, range: [Real; 2], us: &[Real]) -> Vec<Real> {
        let [u0, u1] = range;
        let mut out = vec![u0];
        out.extend(
            us.iter()
                .copied()
                .filter(|&u| u > u0 + SAME_PARAMETER && u < u1 - SAME_PARAMETER),
        );
        out.push(u1);
        out
    }

    /// Per strip pair `(below, above)` sharing a curve (`below.b == above.a`) with a common
    /// range: the strip indices and the common range, curve after curve.
    pub fn across_pairs(&self) -> Vec<(usize, usize, [Real; 2])> {
        let mut out = Vec::new();
        for c in 0..self.curves.len() {
            for (k, s) in self.strips.iter().enumerate().filter(|(_, s)| s.b == c) {
                for (l, t) in self.strips.iter().enumerate().filter(|(_, t)| t.a == c) {
                    let common = [s.range[0].max(t.range[0]), s.range[1].min(t.range[1])];
                    if common[0] + SAME_PARAMETER < common[1] {
                        out.push((k, l, common));
                    }
                }
            }
        }
        out
    }

    /// Whether the strips are well formed: curves that exist, two different ones per strip,
    /// a non-empty range inside `[0, 1]`.
    pub fn check_strips(&self) -> Result<(), String> {
        let nc = self.curves.len();
        for (k, s) in self.strips.iter().enumerate() {
            if s.a >= nc || s.b >= nc || s.a == s.b {
                return Err(format!(
                    "strip {k} joins curves {} and {} of {nc}; a strip needs two different curves of the model",
                    s.a, s.b
                ));
            }
            let [u0, u1] = s.range;
            if !(0.0 <= u0 && u0 + SAME_PARAMETER < u1 && u1 <= 1.0) {
                return Err(format!(
                    "strip {k} runs over the parameters {u0}..{u1}; give a non-empty range inside [0, 1]"
                ));
            }
        }
        Ok(())
    }

    /// Point and first derivative of curve `i` at `u`.
    pub fn eval(&self, i: usize, u: Real) -> (Vec3, Vec3) {
        eval_curve(&self.basis(), &self.curves[i], u)
    }

    /// `per_span` sample parameters in every span, at the span's Gauss-like interior points
    /// `(k + ½) / per_span`, plus both ends.
    pub fn sample_parameters(&self, per_span: usize) -> Vec<Real> {
        let spans = self.basis().spans();
        let m = per_span.max(1);
        let mut u = vec![0.0];
        for s in 0..spans {
            for k in 0..m {
                u.push((s as Real + (k as Real + 0.5) / m as Real) / spans as Real);
            }
        }
        u.push(1.0);
        u
    }

    /// Curve `i` sampled at `us`.
    pub fn polyline(&self, i: usize, us: &[Real]) -> Vec<Vec3> {
        let b = self.basis();
        us.iter()
            .map(|&u| eval_curve(&b, &self.curves[i], u).0)
            .collect()
    }

    /// Strip developability (DESIGN section 4) in degrees of strip `k` at the parameters `us`:
    /// the angle between `r × a'(u)` and `r × b'(u)`, `r = b(u) − a(u)`.
    pub fn strip_developability_deg(&self, k: usize, us: &[Real]) -> Vec<Real> {
        let b = self.basis();
        let s = self.strips[k];
        us.iter()
            .map(|&u| {
                let (a, da) = eval_curve(&b, &self.curves[s.a], u);
                let (c, dc) = eval_curve(&b, &self.curves[s.b], u);
                let r = c - a;
                let (na, nc) = (r.cross(&da), r.cross(&dc));
                na.cross(&nc).norm().atan2(na.dot(&nc)).to_degrees()
            })
            .collect()
    }

    /// Strip developability in degrees of every strip, strip after strip, at the parameters
    /// of `us` within its range ([`Self::restrict`]).
    pub fn developability_deg(&self, us: &[Real]) -> Vec<Vec<Real>> {
        (0..self.strips())
            .map(|k| self.strip_developability_deg(k, &self.restrict(self.strips[k].range, us)))
            .collect()
    }

    /// Every active curve `(i, parameters)`: the parameters of `us` within its active range.
    pub fn curve_parameters(&self, us: &[Real]) -> Vec<(usize, Vec<Real>)> {
        (0..self.curves.len())
            .filter_map(|i| self.curve_range(i).map(|r| (i, self.restrict(r, us))))
            .collect()
    }

    /// Closeness (DESIGN section 4) of the curve samples `us` (within each curve's active
    /// range): distance to `surface` over its bbox diagonal.
    pub fn closeness(&self, surface: &dyn Surface, us: &[Real]) -> Vec<Real> {
        let diag = surface.bbox().diagonal();
        self.curve_parameters(us)
            .into_iter()
            .flat_map(|(i, u)| self.polyline(i, &u))
            .map(|p| (surface.closest_point(&p).point - p).norm() / diag)
            .collect()
    }

    /// Fairness (DESIGN section 4) of the sampled model, along the curves (over their active
    /// ranges) and across them (the polylines through corresponding samples of two strips that
    /// share a curve, over their common range), `|a − 2b + c|` over the mean spacing.
    pub fn fairness(&self, us: &[Real]) -> Vec<Real> {
        let rows: Vec<Vec<Vec3>> = self
            .curve_parameters(us)
            .into_iter()
            .map(|(i, u)| self.polyline(i, &u))
            .collect();
        let mut spacing = Vec::new();
        for r in &rows {
            spacing.extend(r.windows(2).map(|w| (w[1] - w[0]).norm()));
        }
        for s in &self.strips {
            let u = self.restrict(s.range, us);
            let (a, b) = (self.polyline(s.a, &u), self.polyline(s.b, &u));
            spacing.extend(a.iter().zip(&b).map(|(a, b)| (b - a).norm()));
        }
        let mean = spacing.iter().sum::<Real>() / spacing.len().max(1) as Real;
        let mut out = Vec::new();
        for r in &rows {
            out.extend(
                r.windows(3)
                    .map(|w| (w[0] - 2.0 * w[1] + w[2]).norm() / mean),
            );
        }
        for (k, l, common) in self.across_pairs() {
            let u = self.restrict(common, us);
            let (s, t) = (self.strips[k], self.strips[l]);
            let (a, b, c) = (
                self.polyline(s.a, &u),
                self.polyline(s.b, &u),
                self.polyline(t.b, &u),
            );
            for ((a, b), c) in a.iter().zip(&b).zip(&c) {
                out.push((a - 2.0 * b + c).norm() / mean);
            }
        }
        out
    }

    /// Fairness of the control net as triples for [`crate::solver::fairness::Fairness`] (vertex
    /// `i · n + j` is `b_ij`): second differences along every curve over its active control
    /// points, and across the curves (control points of equal index) of two strips sharing a
    /// curve, over the control points of their common range.
    pub fn fairness_triples(&self) -> Vec<[usize; 3]> {
        let n = self.control_count();
        let mut t = Vec::new();
        for i in 0..self.curves.len() {
            let Some(range) = self.curve_range(i) else {
                continue;
            };
            let c = self.controls(range);
            for j in c.start + 1..c.end.saturating_sub(1) {
                t.push([i * n + j - 1, i * n + j, i * n + j + 1]);
            }
        }
        for (k, l, common) in self.across_pairs() {
            let (s, u) = (self.strips[k], self.strips[l]);
            for j in self.controls(common) {
                t.push([s.a * n + j, s.b * n + j, u.b * n + j]);
            }
        }
        t
    }

    /// Per control point (`i · n + j`), whether it takes no part in the model: its support
    /// misses its curve's active range.
    pub fn inactive_controls(&self) -> Vec<bool> {
        let n = self.control_count();
        let mut out = vec![true; self.curves.len() * n];
        for i in 0..self.curves.len() {
            if let Some(range) = self.curve_range(i) {
                for j in self.controls(range) {
                    out[i * n + j] = false;
                }
            }
        }
        out
    }

    /// The figures of the model, by report name: `strip_developability_deg` (per sample),
    /// `closeness` (per curve sample) and `strip_fairness`.
    pub fn figures(&self, surface: &dyn Surface, per_span: usize) -> Vec<(&'static str, Stats)> {
        let us = self.sample_parameters(per_span);
        let dev: Vec<Real> = self.developability_deg(&us).concat();
        vec![
            ("strip_developability_deg", Stats::of(&dev)),
            ("closeness", Stats::of(&self.closeness(surface, &us))),
            ("strip_fairness", Stats::of(&self.fairness(&us))),
        ]
    }

    /// Design by subdivision (the paper's Figure 8): one curve inserted into every strip over
    /// the strip's range (the four-point rule across where the strips on both sides cover
    /// it, so the old curves stay as they are; else the middle), and every curve's spans
    /// halved by exact knot insertion (the curves keep their shape). See
    /// [`Self::subdivide_map`] for where the old curves go.
    pub fn subdivide(&self) -> StripModel {
        self.subdivide_map().0
    }

    /// [`Self::subdivide`], and the new index of every old curve. In the plain model
    /// ([`Self::full`]) curve `i` becomes curve `2i`, strip `k` strips `2k` and `2k + 1`.
    pub fn subdivide_map(&self) -> (StripModel, Vec<usize>) {
        let covers = |s: &Strip, t: &Strip| {
            s.range[0] <= t.range[0] + SAME_PARAMETER && s.range[1] >= t.range[1] - SAME_PARAMETER
        };
        let mid: Vec<Vec<Vec3>> = self
            .strips
            .iter()
            .map(|s| {
                let (b, c) = (&self.curves[s.a], &self.curves[s.b]);
                let below = self.strips.iter().find(|t| t.b == s.a && covers(t, s));
                let above = self.strips.iter().find(|t| t.a == s.b && covers(t, s));
                (0..b.len())
                    .map(|j| match (below, above) {
                        (Some(x), Some(y)) => {
                            let (a, d) = (&self.curves[x.a], &self.curves[y.b]);
                            (-a[j] + 9.0 * b[j] + 9.0 * c[j] - d[j]) / 16.0
                        }
                        _ => (b[j] + c[j]) * 0.5,
                    })
                    .collect()
            })
            .collect();
        let mut curves = Vec::with_capacity(self.curves.len() + mid.len());
        let mut old = Vec::with_capacity(self.curves.len());
        let mut new_mid = vec![0; mid.len()];
        for i in 0..self.curves.len() {
            old.push(curves.len());
            curves.push(refine_curve(&self.curves[i]));
            for (k, _) in self.strips.iter().enumerate().filter(|(_, s)| s.a == i) {
                new_mid[k] = curves.len();
                curves.push(refine_curve(&mid[k]));
            }
        }
        let strips = self
            .strips
            .iter()
            .enumerate()
            .flat_map(|(k, s)| {
                [
                    Strip {
                        a: old[s.a],
                        b: new_mid[k],
                        range: s.range,
                    },
                    Strip {
                        a: new_mid[k],
                        b: old[s.b],
                        range: s.range,
                    },
                ]
            })
            .collect();
        (StripModel { curves, strips }, old)
    }

    /// The samples `g / count` of `[0, 1]` within `range`, with its ends ([`Self::restrict`]).
    pub fn grid(&self, range: [Real; 2], count: usize) -> Vec<Real> {
        let count = count.max(1);
        let us: Vec<Real> = (0..=count).map(|g| g as Real / count as Real).collect();
        self.restrict(range, &us)
    }

    /// The fabrication hand-off of strip `k`: both boundary curves sampled at the same
    /// parameters, the samples `g / count` of `[0, 1]` within the strip's range and its ends
    /// ([`Self::grid`]), so point `s` of one and point `s` of the other are the ends of
    /// ruling `s`.
    pub fn strip_boundaries(&self, k: usize, count: usize) -> (Vec<Vec3>, Vec<Vec3>) {
        let s = self.strips[k];
        let us = self.grid(s.range, count);
        (self.polyline(s.a, &us), self.polyline(s.b, &us))
    }

    /// Samples over `[0, 1]` for which the polyline's length is within `relative` of the
    /// curve's, on every curve over its active range: doubled from one per span until two
    /// successive lengths agree (chords converge quadratically, so the difference bounds the
    /// error).
    pub fn fabrication_samples(&self, relative: Real) -> usize {
        let mut count = self.basis().spans().max(1);
        let length = |c: usize| -> Real {
            (0..self.curves.len())
                .filter_map(|i| {
                    let p = self.polyline(i, &self.grid(self.curve_range(i)?, c));
                    Some(p.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<Real>())
                })
                .fold(Real::INFINITY, Real::min)
        };
        let mut last = length(count);
        while count < 1 << 16 {
            count *= 2;
            let next = length(count);
            if (next - last).abs() <= relative * next / 3.0 {
                return count;
            }
            last = next;
        }
        count
    }
}

/// The control points (of `control` over `[0, 1]`) that shape a uniform cubic curve over
/// `range`: those of the spans it meets.
pub fn controls_over(control: usize, range: [Real; 2]) -> std::ops::Range<usize> {
    let spans = control.saturating_sub(3).max(1);
    let g = spans as Real;
    let first = ((range[0] * g + 1e-9).floor().max(0.0) as usize).min(spans - 1);
    let last = ((range[1] * g - 1e-9).ceil().max(1.0) as usize).clamp(first + 1, spans);
    first..(last + 3).min(control)
}

/// Point and derivative of a curve with control points `c` in basis `b`.
pub fn eval_curve(b: &UniformCubic, c: &[Vec3], u: Real) -> (Vec3, Vec3) {
    let (j, w) = b.eval(u);
    let mut p = Vec3::zeros();
    let mut d = Vec3::zeros();
    for k in 0..4 {
        p += w[0][k] * c[j + k];
        d += w[1][k] * c[j + k];
    }
    (p, d)
}

/// Control points of the same uniform cubic curve with its spans halved (`n` → `2n − 3`).
pub fn refine_curve(c: &[Vec3]) -> Vec<Vec3> {
    let n = c.len();
    let mut out = Vec::with_capacity(2 * n - 3);
    for j in 0..n - 1 {
        if j > 0 {
            out.push((c[j - 1] + 6.0 * c[j] + c[j + 1]) / 8.0);
        }
        out.push((c[j] + c[j + 1]) * 0.5);
    }
    out
}

/// Weights, targets and limits of a strip solve.
#[derive(Debug, Clone, PartialEq)]
pub struct StripSettings {
    /// Iteration limit.
    pub max_iterations: usize,
    /// Converged once the max strip developability (degrees) is at or below this.
    pub developability_target_deg: Real,
    /// Soft terms (closeness, fairness) are switched off once the max developability is at or
    /// below this (degrees), for the final projection steps.
    pub polish_below_deg: Real,
    /// Developability samples per span.
    pub samples_per_span: usize,
    /// Weight of closeness to the design surface.
    pub closeness_weight: Real,
    /// Weight of fairness (second differences of control points, along and across).
    pub fairness_weight: Real,
    /// Factor on the fairness weight after every iteration.
    pub fairness_decay: Real,
    /// Damping toward the current iterate (in units of the mean control spacing).
    pub damping: Real,
    /// In the final projection steps, moving a curve sample along the design surface's
    /// normal costs this many times the damping of a control point's move (0: the plain
    /// smallest projection, which may lift the strips off the surface).
    pub projection_normal_stiffness: Real,
    /// The same for moving a curve sample along the surface across its curve (which narrows
    /// or widens the strips on either side).
    pub projection_across_stiffness: Real,
}

impl Default for StripSettings {
    fn default() -> Self {
        StripSettings {
            max_iterations: 60,
            developability_target_deg: 1e-3,
            polish_below_deg: 1.0,
            samples_per_span: 3,
            closeness_weight: 1.0,
            fairness_weight: 1e-2,
            fairness_decay: 0.5,
            damping: 0.05,
            projection_normal_stiffness: 6.0,
            projection_across_stiffness: 0.18,
        }
    }
}

/// One iteration of a strip solve.
#[derive(Debug, Clone, PartialEq)]
pub struct StripIteration {
    /// 1-based iteration.
    pub iteration: usize,
    /// Max strip developability (degrees) after it.
    pub max_developability_deg: Real,
    /// Weighted energy after it.
    pub energy: Real,
}

/// Result of a strip solve.
#[derive(Debug, Clone)]
pub struct StripOutcome {
    /// The optimised model.
    pub model: StripModel,
    /// Per-iteration history.
    pub history: Vec<StripIteration>,
    /// Whether the developability target was met.
    pub converged: bool,
}

/// Optimises `model` toward developable strips, close to `surface` and fair, with the curves
/// of `planes` kept in their planes. Works in units of the mean control spacing.
pub fn solve(
    model: &StripModel,
    surface: &dyn Surface,
    planes: &[CurvePlane],
    settings: &StripSettings,
) -> Result<StripOutcome, String> {
    let (nc, n) = (model.curves.len(), model.control_count());
    if nc < 2 || n < MIN_CONTROL_POINTS || model.curves.iter().any(|c| c.len() != n) {
        return Err(format!(
            "a strip model needs at least 2 curves of at least {MIN_CONTROL_POINTS} control points each, all with the same count"
        ));
    }
    model.check_strips()?;
    if model.strips.is_empty() {
        return Err("a strip model needs at least one strip".into());
    }
    if model
        .curves
        .iter()
        .flatten()
        .any(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err("a control point is not finite".into());
    }
    let all: Vec<Vec3> = model.curves.iter().flatten().copied().collect();
    let origin = all.iter().sum::<Vec3>() / all.len() as Real;
    let mut spacing = 0.0;
    let mut count = 0usize;
    for c in &model.curves {
        for w in c.windows(2) {
            spacing += (w[1] - w[0]).norm();
            count += 1;
        }
    }
    let scale = spacing / count.max(1) as Real;
    if !(scale.is_finite() && scale > 0.0) {
        return Err("the control points of a curve coincide".into());
    }
    let frame = Frame { origin, scale };
    let pos: Vec<Vec3> = all.iter().map(|p| frame.local(p)).collect();
    let basis = model.basis();
    let us = model.sample_parameters(settings.samples_per_span);
    // Each strip sampled over its own range, each curve over its active range.
    let strip_us: Vec<Vec<Real>> = model
        .strips
        .iter()
        .map(|s| model.restrict(s.range, &us))
        .collect();
    let per_strip: Vec<(usize, usize, Vec<Real>)> = model
        .strips
        .iter()
        .zip(&strip_us)
        .map(|(s, u)| (s.a, s.b, u.clone()))
        .collect();
    let per_curve = model.curve_parameters(&us);
    let mut families: Vec<Box<dyn ResidualFamily + '_>> = vec![
        Box::new(Developability::new(basis, n, &per_strip)),
        Box::new(Closeness::new(
            surface,
            frame.origin,
            frame.scale,
            basis,
            n,
            &per_curve,
            settings.closeness_weight,
        )),
        Box::new(Fairness::new(
            model.fairness_triples(),
            settings.fairness_weight,
            settings.fairness_decay,
        )),
    ];
    let stiffness = [
        settings.projection_normal_stiffness,
        settings.projection_across_stiffness,
    ];
    let hold = (stiffness.iter().any(|&k| k > 0.0)).then(|| {
        let [normal, across] = stiffness;
        let h = NormalHold::new(
            surface,
            frame.origin,
            frame.scale,
            basis,
            n,
            &per_curve,
            normal,
            across,
        );
        let on = h.on.clone();
        families.push(Box::new(h));
        on
    });
    if !planes.is_empty() {
        families.push(Box::new(PlanarCurves::new(
            planes
                .iter()
                .map(|p| CurvePlane {
                    curve: p.curve,
                    normal: p.normal,
                    offset: (p.offset - p.normal.dot(&frame.origin)) / frame.scale,
                })
                .collect(),
            n,
        )));
    }
    let fail = |e: engine::StepError| format!("the strip system could not be solved: {}", e.0);
    // Control points that shape no strip are held where they are.
    let mut eng = Engine::new(families, pos, &model.inactive_controls()).map_err(fail)?;
    eng.max_step = 0.2;
    let developability = |eng: &Engine| -> Real {
        let m = to_model(&eng.vars.pos, model, &frame);
        (0..m.strips())
            .flat_map(|k| m.strip_developability_deg(k, &strip_us[k]))
            .fold(
                0.0,
                |w: Real, d| {
                    if d.is_nan() { Real::INFINITY } else { w.max(d) }
                },
            )
    };
    let mut history = Vec::new();
    let mut current = developability(&eng);
    let mut converged = current <= settings.developability_target_deg;
    let mut base = settings.damping * settings.damping;
    let mut damping = base;
    let mut energy = eng.linearize(0);
    let mut k = 0;
    let mut rejected = 0;
    while !converged && k < settings.max_iterations {
        match eng
            .safeguarded_step(damping, energy, k, rejected >= 8)
            .map_err(fail)?
        {
            engine::Safeguarded::Accepted(_) => {}
            engine::Safeguarded::Rejected => {
                damping = (damping * 8.0).max(1e-6);
                rejected += 1;
                continue;
            }
            engine::Safeguarded::NonFinite => return Err("a control point left the reals".into()),
        }
        rejected = 0;
        damping = (damping / 4.0).max(base);
        energy = eng.linearize(k + 1);
        k += 1;
        current = developability(&eng);
        if eng.soft_terms && current <= settings.polish_below_deg {
            eng.soft_terms = false;
            base *= 1e-4;
            damping = base;
            energy = match &hold {
                Some(on) => {
                    on.store(base.to_bits(), std::sync::atomic::Ordering::Relaxed);
                    eng.linearize(k)
                }
                None => eng.evaluate(k),
            };
        }
        history.push(StripIteration {
            iteration: k,
            max_developability_deg: current,
            energy,
        });
        converged = current <= settings.developability_target_deg;
    }
    Ok(StripOutcome {
        model: to_model(&eng.vars.pos, model, &frame),
        history,
        converged,
    })
}

/// Solver units: positions relative to `origin`, in units of `scale`.
#[derive(Debug, Clone, Copy)]
struct Frame {
    origin: Vec3,
    scale: Real,
}

impl Frame {
    fn local(&self, p: &Vec3) -> Vec3 {
        (p - self.origin) / self.scale
    }
    fn world(&self, p: &Vec3) -> Vec3 {
        self.origin + p * self.scale
    }
}

fn to_model(pos: &[Vec3], like: &StripModel, frame: &Frame) -> StripModel {
    let (nc, n) = (like.curves.len(), like.control_count());
    StripModel {
        strips: like.strips.clone(),
        curves: (0..nc)
            .map(|i| {
                pos[i * n..(i + 1) * n]
                    .iter()
                    .map(|p| frame.world(p))
                    .collect()
            })
            .collect(),
    }
}

/// Optimise, subdivide, optimise again: `levels` rounds (the paper's Figure 8). Curves in
/// `planes` keep their planes (followed through [`StripModel::subdivide_map`]).
pub fn design_by_subdivision(
    model: &StripModel,
    surface: &dyn Surface,
    planes: &[CurvePlane],
    settings: &StripSettings,
    levels: usize,
) -> Result<Vec<StripOutcome>, String> {
    let mut outcomes = Vec::new();
    let mut current = model.clone();
    let mut planes = planes.to_vec();
    for level in 0..levels.max(1) {
        let out = solve(&current, surface, &planes, settings)?;
        current = out.model.clone();
        outcomes.push(out);
        if level + 1 < levels {
            let (next, moved) = current.subdivide_map();
            current = next;
            for p in &mut planes {
                p.curve = moved[p.curve];
            }
        }
    }
    Ok(outcomes)
}

#[cfg(test)]
mod tests;
