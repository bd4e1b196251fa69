//! Ruled strip models (the paper's section 3): a sequence of curves `p(i, u)`, uniform cubic
//! B-splines over `u ∈ [0, 1]` with the same number of control points (the D-strip models'
//! curve model, [`StripModel`]); the strip between curves `i` and `i + 1` is ruled by the
//! segments `p(i, u) p(i + 1, u)`. Strips join tangent-continuously along curve `i` exactly
//! when `Δ_{i−1} p`, `∂u p` and `Δ_i p` are linearly dependent; the ruled-strip kink of
//! DESIGN section 4 measures the angle between the two strips' planes there.
//!
//! Ruled surfaces have `K ≤ 0`: the rulings are laid along the less curved family of
//! asymptotic curves of the design surface ([`init`]), and a positively curved region is an
//! error naming the region. The control points are the unknowns of the solver engine
//! ([`solve`]) with the kink residuals, closeness of the rulings and fairness ([`families`]).
//! See `docs/ruled.md`.

pub mod families;
pub mod init;
pub mod section;

use crate::math::{Real, Vec3};
use crate::model::dstrip::{StripModel, eval_curve, families::fairness_triples};
use crate::quality::Stats;
use crate::solver::engine::{self, Engine, ResidualFamily};
use crate::solver::fairness::Fairness;
use crate::surfaces::Surface;
use families::{Kink, RulingCloseness};

/// The figures a ruled run reports (tolerances may name these).
pub const REPORTED_FIGURES: &[&str] = &[
    "ruled_kink_deg",
    "ruling_deviation_mm",
    "closeness",
    "strip_fairness",
];

/// Ruled-strip kink (DESIGN section 4) in degrees at every sample `us` of every inner curve,
/// curve after curve: the angle between the planes spanned by `(p_i', p_i − p_{i−1})` and
/// `(p_i', p_{i+1} − p_i)`.
pub fn kink_deg(m: &StripModel, us: &[Real]) -> Vec<Vec<Real>> {
    let b = m.basis();
    (1..m.curves.len().saturating_sub(1))
        .map(|i| {
            us.iter()
                .map(|&u| {
                    let (a, _) = eval_curve(&b, &m.curves[i - 1], u);
                    let (p, x) = eval_curve(&b, &m.curves[i], u);
                    let (c, _) = eval_curve(&b, &m.curves[i + 1], u);
                    let (n1, n2) = (x.cross(&(p - a)), x.cross(&(c - p)));
                    n1.cross(&n2).norm().atan2(n1.dot(&n2)).to_degrees()
                })
                .collect()
        })
        .collect()
}

/// The rulings of strip `k` at the parameters `us`: `[p(k, u), p(k + 1, u)]`.
pub fn rulings(m: &StripModel, k: usize, us: &[Real]) -> Vec<[Vec3; 2]> {
    let (a, b) = (m.polyline(k, us), m.polyline(k + 1, us));
    a.into_iter().zip(b).map(|(a, b)| [a, b]).collect()
}

/// Largest distance (mm) of `samples + 1` points along the segment `a b` from `surface`.
pub fn ruling_deviation_mm(surface: &dyn Surface, r: &[Vec3; 2], samples: usize) -> Real {
    crate::fabricate::hotwire::ruling_deviation(surface, &r[0], &r[1], samples)
}

/// The figures of a ruled model, by report name: `ruled_kink_deg` (per inner-curve sample;
/// absent with one strip), `ruling_deviation_mm` (per ruling at `us`), `closeness` (curve
/// samples) and `strip_fairness`.
pub fn figures(
    m: &StripModel,
    surface: &dyn Surface,
    per_span: usize,
    us: &[Real],
) -> Vec<(&'static str, Stats)> {
    let samples = m.sample_parameters(per_span);
    let kink: Vec<Real> = kink_deg(m, &samples).concat();
    let dev: Vec<Real> = (0..m.strips())
        .flat_map(|k| rulings(m, k, us))
        .map(|r| ruling_deviation_mm(surface, &r, 16))
        .collect();
    let mut out = Vec::new();
    if !kink.is_empty() {
        out.push(("ruled_kink_deg", Stats::of(&kink)));
    }
    out.push(("ruling_deviation_mm", Stats::of(&dev)));
    out.push(("closeness", Stats::of(&m.closeness(surface, &samples))));
    out.push(("strip_fairness", Stats::of(&m.fairness(&samples))));
    out
}

/// Weights, targets and limits of a ruled solve.
#[derive(Debug, Clone, PartialEq)]
pub struct RuledSettings {
    /// Iteration limit.
    pub max_iterations: usize,
    /// Converged once the max kink (degrees) is at or below this.
    pub kink_target_deg: Real,
    /// Soft terms are switched off once the max kink is at or below this (degrees).
    pub polish_below_deg: Real,
    /// Kink samples per span.
    pub samples_per_span: usize,
    /// Weight of closeness of the rulings to the design surface.
    pub closeness_weight: Real,
    /// Weight of fairness of the control net.
    pub fairness_weight: Real,
    /// Factor on the fairness weight after every iteration.
    pub fairness_decay: Real,
    /// Damping toward the current iterate (in units of the mean control spacing).
    pub damping: Real,
}

impl Default for RuledSettings {
    fn default() -> Self {
        RuledSettings {
            max_iterations: 60,
            kink_target_deg: 1e-3,
            polish_below_deg: 0.0,
            samples_per_span: 3,
            closeness_weight: 1.0,
            fairness_weight: 1e-4,
            fairness_decay: 0.5,
            damping: 0.05,
        }
    }
}

/// One iteration of a ruled solve.
#[derive(Debug, Clone, PartialEq)]
pub struct RuledIteration {
    /// 1-based iteration.
    pub iteration: usize,
    /// Max kink (degrees) after it.
    pub max_kink_deg: Real,
    /// Weighted energy after it.
    pub energy: Real,
}

/// Result of a ruled solve.
#[derive(Debug, Clone)]
pub struct RuledOutcome {
    /// The optimised model.
    pub model: StripModel,
    /// Per-iteration history.
    pub history: Vec<RuledIteration>,
    /// Whether the kink target was met.
    pub converged: bool,
}

fn max_of(v: &[Vec<Real>]) -> Real {
    v.iter().flatten().fold(0.0, |w: Real, d| {
        if d.is_nan() {
            Real::INFINITY
        } else {
            w.max(*d)
        }
    })
}

/// Optimises `model` toward strips that join without kinks, with rulings close to `surface`
/// and a fair control net. A single strip has no kinks and is returned as it is. Works in
/// units of the mean control spacing.
pub fn solve(
    model: &StripModel,
    surface: &dyn Surface,
    settings: &RuledSettings,
) -> Result<RuledOutcome, String> {
    let (nc, n) = (model.curves.len(), model.control_count());
    if nc < 2
        || n < crate::model::dstrip::MIN_CONTROL_POINTS
        || model.curves.iter().any(|c| c.len() != n)
    {
        return Err(format!(
            "a ruled model needs at least 2 curves of at least {} control points each, all with the same count",
            crate::model::dstrip::MIN_CONTROL_POINTS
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
    let us = model.sample_parameters(settings.samples_per_span);
    if nc == 2 {
        return Ok(RuledOutcome {
            model: model.clone(),
            history: Vec::new(),
            converged: true,
        });
    }
    let all: Vec<Vec3> = model.curves.iter().flatten().copied().collect();
    let origin = all.iter().sum::<Vec3>() / all.len() as Real;
    let (mut spacing, mut count) = (0.0, 0usize);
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
    let local: Vec<Vec3> = all.iter().map(|p| (p - origin) / scale).collect();
    let basis = model.basis();
    let families: Vec<Box<dyn ResidualFamily + '_>> = vec![
        Box::new(Kink::new(basis, nc, n, &us)),
        Box::new(RulingCloseness::new(
            surface,
            origin,
            scale,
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
    let to_model = |pos: &[Vec3]| StripModel {
        curves: (0..nc)
            .map(|i| {
                pos[i * n..(i + 1) * n]
                    .iter()
                    .map(|p| origin + p * scale)
                    .collect()
            })
            .collect(),
    };
    let fail =
        |e: engine::StepError| format!("the ruled strip system could not be solved: {}", e.0);
    // The boundary stays where the design has it: the first and last curves (on the design
    // boundary) and the two end control points of every curve are held, so no strip slides
    // past the edge of the design surface.
    let fixed: Vec<bool> = (0..nc * n)
        .map(|v| {
            let (i, j) = (v / n, v % n);
            i == 0 || i + 1 == nc || j < 2 || j + 2 >= n
        })
        .collect();
    let mut eng = Engine::new(families, local, &fixed).map_err(fail)?;
    eng.max_step = 0.2;
    let kink = |eng: &Engine| max_of(&kink_deg(&to_model(&eng.vars.pos), &us));
    let mut history = Vec::new();
    let mut current = kink(&eng);
    let mut converged = current <= settings.kink_target_deg;
    // The iterate with the least max kink so far (the start included): the solve never hands
    // back a model that joins worse than the one it was given.
    let mut best = (current, eng.vars.pos.clone());
    let mut base = settings.damping * settings.damping;
    let mut damping = base;
    let mut energy = eng.linearize(0);
    let (mut k, mut rejected) = (0, 0);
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
        current = kink(&eng);
        if eng.soft_terms && current <= settings.polish_below_deg {
            eng.soft_terms = false;
            energy = eng.evaluate(k);
            base *= 1e-4;
            damping = base;
        }
        history.push(RuledIteration {
            iteration: k,
            max_kink_deg: current,
            energy,
        });
        converged = current <= settings.kink_target_deg;
        if current < best.0 {
            best = (current, eng.vars.pos.clone());
        }
    }
    Ok(RuledOutcome {
        model: to_model(&best.1),
        history,
        converged,
    })
}

#[cfg(test)]
mod tests;
