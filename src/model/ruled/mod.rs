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

/// `model.kind = "ruled"`: Ruled strip models, declared to the job reader.
pub struct Ruled;

impl crate::model::kind::Declared for Ruled {
    fn name(&self) -> &'static str {
        "ruled"
    }
    fn reports(&self, name: &str, _job: &crate::job::Job) -> bool {
        REPORTED_FIGURES.contains(&name)
    }
    fn table_use(&self, table: &str) -> crate::model::kind::TableUse {
        // Moulds are cut by hot wire from foam blocks: no beams, no sheets; `[solver]` gives
        // the iteration limit.
        match table {
            "beams" | "nc1" | "axes" | "fabrication" => crate::model::kind::TableUse::Unread,
            _ => crate::model::kind::TableUse::Read,
        }
    }
}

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
    /// Weight of the kink rows (the target the solve is held to; the shaping terms below are
    /// small beside it).
    pub kink_weight: Real,
    /// Weight of closeness of the rulings to the design surface, a band (see
    /// [`families::RulingCloseness::banded`]).
    pub closeness_weight: Real,
    /// Slack of the closeness band beyond every station's start distance, mm.
    pub closeness_slack_mm: Real,
    /// Weight of fairness of the control net.
    pub fairness_weight: Real,
    /// Factor on the fairness weight after every iteration.
    pub fairness_decay: Real,
    /// Damping toward the current iterate (in units of the mean control spacing).
    pub damping: Real,
    /// Kink samples per span and rulings per strip of the figures the result is judged by
    /// ([`figures`], as the report computes them): the solve hands back the iterate with the
    /// least max kink among those no worse than the start on both max kink and max ruling
    /// deviation.
    pub figure_samples_per_span: usize,
    /// See `figure_samples_per_span`.
    pub figure_rulings: usize,
    /// The solve stops once the max kink fell by less than this factor over the last
    /// `stall_window` iterations (it has reached what the held boundary and the closeness band
    /// allow).
    pub stall_ratio: Real,
    /// See `stall_ratio`.
    pub stall_window: usize,
}

impl Default for RuledSettings {
    fn default() -> Self {
        RuledSettings {
            max_iterations: 60,
            kink_target_deg: 1e-3,
            polish_below_deg: 0.0,
            samples_per_span: 3,
            kink_weight: 1e4,
            closeness_weight: 1.0,
            closeness_slack_mm: 1e-3,
            fairness_weight: 1e-4,
            fairness_decay: 0.5,
            damping: 0.05,
            figure_samples_per_span: 5,
            figure_rulings: 41,
            stall_ratio: 0.98,
            stall_window: 5,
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
    /// Max kink (degrees) after it as [`figures`] measures it (the settings'
    /// `figure_samples_per_span`).
    pub judged_kink_deg: Real,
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
    /// The iteration handed back (0: the start, when no iterate was at least as good on both
    /// judged figures).
    pub chosen: usize,
    /// The start's judged max kink (degrees) and max ruling deviation (mm).
    pub start_judged: [Real; 2],
    /// The same figures of the model handed back.
    pub judged: [Real; 2],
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

/// The judged figures of a model: max kink (degrees) at `per_span` samples per span and max
/// ruling deviation (mm) of `rulings` rulings per strip, as [`figures`] measures them.
pub fn judged(m: &StripModel, surface: &dyn Surface, per_span: usize, rulings: usize) -> [Real; 2] {
    let samples = m.sample_parameters(per_span);
    let us: Vec<Real> = (0..rulings.max(2))
        .map(|s| s as Real / (rulings.max(2) - 1) as Real)
        .collect();
    let dev = (0..m.strips())
        .flat_map(|k| self::rulings(m, k, &us))
        .map(|r| ruling_deviation_mm(surface, &r, 16))
        .fold(
            0.0,
            |w: Real, d| if d.is_nan() { Real::INFINITY } else { w.max(d) },
        );
    [max_of(&kink_deg(m, &samples)), dev]
}

/// Optimises `model` toward strips that join without kinks, with rulings held near `surface`
/// and a fair control net: the kink rows are the heavily weighted target, closeness a band
/// around every station's start distance (so the rulings do not drift from the surface and
/// are not pulled onto a faceted mesh's creases), fairness small and decaying. Hands back the
/// iterate with the least judged max kink among those no worse than the start on both judged
/// figures (max kink and max ruling deviation, see [`judged`]), the start when none is. A
/// single strip has no kinks and is returned as it is. Works in units of the mean control
/// spacing.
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
    let judge = |m: &StripModel| {
        judged(
            m,
            surface,
            settings.figure_samples_per_span,
            settings.figure_rulings,
        )
    };
    if nc == 2 {
        return Ok(RuledOutcome {
            model: model.clone(),
            history: Vec::new(),
            converged: true,
            chosen: 0,
            start_judged: judge(model),
            judged: judge(model),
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
    let local_start = local.clone();
    let basis = model.basis();
    let families: Vec<Box<dyn ResidualFamily + '_>> = vec![
        Box::new(Kink::new(basis, nc, n, &us).weighted(settings.kink_weight)),
        Box::new(
            RulingCloseness::new(
                surface,
                origin,
                scale,
                basis,
                nc,
                n,
                &us,
                settings.closeness_weight,
            )
            .banded(settings.closeness_slack_mm),
        ),
        Box::new(Fairness::new(
            fairness_triples(nc, n),
            settings.fairness_weight,
            settings.fairness_decay,
        )),
    ];
    let to_model = |pos: &[Vec3]| {
        StripModel::full(
            (0..nc)
                .map(|i| {
                    pos[i * n..(i + 1) * n]
                        .iter()
                        .map(|p| origin + p * scale)
                        .collect()
                })
                .collect(),
        )
    };
    let fail =
        |e: engine::StepError| format!("the ruled strip system could not be solved: {}", e.0);
    // The boundary stays where the design has it: the first and last curves (on the design
    // boundary) and the two end control points of every curve are held, so no strip slides
    // past the edge of the design surface (with only the end control point held, the curve
    // ends slide past the edge of the design within their closeness band). The kinks next to
    // the held points are what the solve cannot remove; it stops when they stall.
    let fixed: Vec<bool> = (0..nc * n)
        .map(|v| {
            let (i, j) = (v / n, v % n);
            i == 0 || i + 1 == nc || j < 2 || j + 2 >= n
        })
        .collect();
    let mut eng = Engine::new(families, local, &fixed).map_err(fail)?;
    eng.max_step = 0.2;
    // The kink family's own figure: the solver's max kink at its samples.
    let kink = |eng: &Engine| {
        eng.families[0]
            .figure(&eng.vars)
            .map_or(Real::INFINITY, |f| f.1)
    };
    let mut history = Vec::new();
    let mut current = kink(&eng);
    let mut converged = current <= settings.kink_target_deg;
    let start_judged = judge(model);
    let judged_kink = |m: &StripModel| {
        max_of(&kink_deg(
            m,
            &m.sample_parameters(settings.figure_samples_per_span),
        ))
    };
    // Every accepted iterate better than the start on the judged kink: (judged kink,
    // iteration, unknowns). The deviation (the costly figure) is judged afterwards, from the
    // least kinked down, until one is no worse than the start.
    let mut candidates: Vec<(Real, usize, Vec<Vec3>)> = Vec::new();
    let mut base = settings.damping * settings.damping;
    let mut damping = base;
    let mut energy = eng.linearize(0);
    let (mut k, mut rejected) = (0, 0);
    let mut recent: Vec<Real> = vec![current];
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
        let jk = judged_kink(&to_model(&eng.vars.pos));
        history.push(RuledIteration {
            iteration: k,
            max_kink_deg: current,
            energy,
            judged_kink_deg: jk,
        });
        converged = current <= settings.kink_target_deg;
        if jk <= start_judged[0] {
            candidates.push((jk, k, eng.vars.pos.clone()));
        }
        // Stalled: the max kink fell by less than the stall ratio over the stall window.
        recent.push(current);
        if recent.len() > settings.stall_window
            && current > settings.stall_ratio * recent[recent.len() - 1 - settings.stall_window]
        {
            break;
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
    let mut best = (start_judged, 0, local_start);
    for (_, it, pos) in candidates {
        let j = judge(&to_model(&pos));
        if j[0] <= start_judged[0] && j[1] <= start_judged[1] {
            best = (j, it, pos);
            break;
        }
    }
    Ok(RuledOutcome {
        // The start as given, not through the solver's units and back.
        model: if best.1 == 0 {
            model.clone()
        } else {
            to_model(&best.2)
        },
        history,
        converged,
        chosen: best.1,
        start_judged,
        judged: best.0,
    })
}

#[cfg(test)]
mod tests;
