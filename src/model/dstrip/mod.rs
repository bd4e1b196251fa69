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

use crate::math::{Real, Vec3};
use crate::quality::Stats;
use crate::solver::engine::{self, Engine, ResidualFamily};
use crate::solver::fairness::Fairness;
use crate::surfaces::Surface;
use crate::surfaces::bspline::UniformCubic;
use families::{Closeness, Developability, NormalHold, PlanarCurves, fairness_triples};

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
}

/// Fewest control points per curve (one span).
pub const MIN_CONTROL_POINTS: usize = 4;

/// A D-strip model: control points of every curve, curve after curve.
#[derive(Debug, Clone, PartialEq)]
pub struct StripModel {
    /// `curves[i][j]` is the control point `b_ij`; every curve has the same count (≥ 4).
    pub curves: Vec<Vec<Vec3>>,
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

impl StripModel {
    /// Control points per curve.
    pub fn control_count(&self) -> usize {
        self.curves.first().map_or(0, Vec::len)
    }

    /// Number of strips (curves − 1).
    pub fn strips(&self) -> usize {
        self.curves.len().saturating_sub(1)
    }

    /// The B-spline basis of every curve: `u ∈ [0, 1]`, `control_count − 3` spans
    /// (`γ = spans`).
    pub fn basis(&self) -> UniformCubic {
        UniformCubic::new(0.0, 1.0, self.control_count().saturating_sub(3).max(1))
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

    /// Strip developability (DESIGN section 4) in degrees at every sample `us` of every strip,
    /// strip after strip: the angle between `r × p_i'(u)` and `r × p_{i+1}'(u)`,
    /// `r = p_{i+1}(u) − p_i(u)`.
    pub fn developability_deg(&self, us: &[Real]) -> Vec<Vec<Real>> {
        let b = self.basis();
        (0..self.strips())
            .map(|i| {
                us.iter()
                    .map(|&u| {
                        let (a, da) = eval_curve(&b, &self.curves[i], u);
                        let (c, dc) = eval_curve(&b, &self.curves[i + 1], u);
                        let r = c - a;
                        let (na, nc) = (r.cross(&da), r.cross(&dc));
                        na.cross(&nc).norm().atan2(na.dot(&nc)).to_degrees()
                    })
                    .collect()
            })
            .collect()
    }

    /// Closeness (DESIGN section 4) of the curve samples `us`: distance to `surface` over its
    /// bbox diagonal.
    pub fn closeness(&self, surface: &dyn Surface, us: &[Real]) -> Vec<Real> {
        let diag = surface.bbox().diagonal();
        (0..self.curves.len())
            .flat_map(|i| self.polyline(i, us))
            .map(|p| (surface.closest_point(&p).point - p).norm() / diag)
            .collect()
    }

    /// Fairness (DESIGN section 4) of the sampled model, along the curves and across them
    /// (the polylines through corresponding samples), `|a − 2b + c|` over the mean spacing.
    pub fn fairness(&self, us: &[Real]) -> Vec<Real> {
        let rows: Vec<Vec<Vec3>> = (0..self.curves.len())
            .map(|i| self.polyline(i, us))
            .collect();
        let mut spacing = Vec::new();
        for r in &rows {
            spacing.extend(r.windows(2).map(|w| (w[1] - w[0]).norm()));
        }
        for w in rows.windows(2) {
            spacing.extend(w[0].iter().zip(&w[1]).map(|(a, b)| (b - a).norm()));
        }
        let mean = spacing.iter().sum::<Real>() / spacing.len().max(1) as Real;
        let mut out = Vec::new();
        for r in &rows {
            out.extend(
                r.windows(3)
                    .map(|w| (w[0] - 2.0 * w[1] + w[2]).norm() / mean),
            );
        }
        for w in rows.windows(3) {
            for ((a, b), c) in w[0].iter().zip(&w[1]).zip(&w[2]) {
                out.push((a - 2.0 * b + c).norm() / mean);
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

    /// Design by subdivision (the paper's Figure 8): one curve inserted between every two
    /// (the four-point rule across, so the old curves stay as they are), and every curve's
    /// spans halved by exact knot insertion (the curves keep their shape). Curve `i` becomes
    /// curve `2i`.
    pub fn subdivide(&self) -> StripModel {
        let n = self.curves.len();
        let mut across = Vec::with_capacity(2 * n - 1);
        for i in 0..n {
            across.push(self.curves[i].clone());
            if i + 1 < n {
                let at = |k: isize| -> &Vec<Vec3> {
                    // Beyond the ends: reflect (a linear continuation).
                    &self.curves[k.clamp(0, n as isize - 1) as usize]
                };
                let (a, b, c, d) = (
                    at(i as isize - 1),
                    at(i as isize),
                    at(i as isize + 1),
                    at(i as isize + 2),
                );
                let ends = i == 0 || i + 2 >= n;
                let mid: Vec<Vec3> = (0..b.len())
                    .map(|j| {
                        if ends {
                            (b[j] + c[j]) * 0.5
                        } else {
                            (-a[j] + 9.0 * b[j] + 9.0 * c[j] - d[j]) / 16.0
                        }
                    })
                    .collect();
                across.push(mid);
            }
        }
        StripModel {
            curves: across.iter().map(|c| refine_curve(c)).collect(),
        }
    }

    /// The fabrication hand-off of strip `k` (between curves `k` and `k + 1`): both boundary
    /// curves sampled at the same `count + 1` parameters, so point `s` of one and point `s`
    /// of the other are the ends of ruling `s`.
    pub fn strip_boundaries(&self, k: usize, count: usize) -> (Vec<Vec3>, Vec<Vec3>) {
        let us: Vec<Real> = (0..=count.max(1))
            .map(|s| s as Real / count.max(1) as Real)
            .collect();
        (self.polyline(k, &us), self.polyline(k + 1, &us))
    }

    /// Samples per strip boundary for which the polyline's length is within `relative` of the
    /// curve's, on every curve: doubled from one per span until two successive lengths agree
    /// (chords converge quadratically, so the difference bounds the error).
    pub fn fabrication_samples(&self, relative: Real) -> usize {
        let mut count = self.basis().spans().max(1);
        let length = |c: usize| -> Real {
            (0..self.curves.len())
                .map(|i| {
                    let us: Vec<Real> = (0..=c).map(|s| s as Real / c as Real).collect();
                    let p = self.polyline(i, &us);
                    p.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<Real>()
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
    let mut families: Vec<Box<dyn ResidualFamily + '_>> = vec![
        Box::new(Developability::new(basis, nc, n, &us)),
        Box::new(Closeness::new(
            surface,
            frame.origin,
            frame.scale,
            basis,
            nc,
            n,
            &us,
            settings.closeness_weight,
        )),
        Box::new(Fairness::new(
            fairness_triples(nc, n),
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
            nc,
            n,
            &us,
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
    let mut eng = Engine::new(families, pos, &[]).map_err(fail)?;
    eng.max_step = 0.2;
    let developability = |eng: &Engine| -> Real {
        let m = to_model(&eng.vars.pos, nc, n, &frame);
        m.developability_deg(&us)
            .iter()
            .flatten()
            .fold(0.0, |w: Real, d| {
                if d.is_nan() {
                    Real::INFINITY
                } else {
                    w.max(*d)
                }
            })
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
        model: to_model(&eng.vars.pos, nc, n, &frame),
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

fn to_model(pos: &[Vec3], nc: usize, n: usize, frame: &Frame) -> StripModel {
    StripModel {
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
/// `planes` keep their planes (curve `i` of one level is curve `2i` of the next).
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
            current = current.subdivide();
            for p in &mut planes {
                p.curve *= 2;
            }
        }
    }
    Ok(outcomes)
}

#[cfg(test)]
mod tests;
