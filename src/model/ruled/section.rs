//! `[model.ruled]`: the job keys of `kind = "ruled"` (the model and its hot-wire cut).

use crate::math::Real;
use serde::{Deserialize, Serialize};

/// `[model.ruled]`: keys of ruled strip models and their hot-wire moulds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RuledSection {
    /// Strip count; default: the least count for `tolerances.ruling_deviation_mm` from the
    /// curvature of the rulings' asymptotic curves.
    pub strips: Option<usize>,
    /// One patch over the whole surface (refused where the asymptotic curves bend too much).
    pub single_patch: bool,
    /// Asymptotic curves traced across the surface for the initial curves.
    pub traced_curves: usize,
    /// Control points per curve.
    pub control_points: usize,
    /// Kink samples per span.
    pub samples_per_span: usize,
    /// Weight of closeness of the rulings to the design surface.
    pub closeness_weight: Real,
    /// Weight of fairness of the control net.
    pub fairness_weight: Real,
    /// Max kink (degrees) the solver stops at.
    pub kink_target_deg: Real,
    /// Rulings per strip handed to the hot-wire cut (and written to `rulings.csv`).
    pub rulings: usize,
    /// Hot-wire machine profile: a built-in name or a profile file (relative to the job).
    pub machine: String,
    /// Feed of the faster tower, mm/min; default the profile's nominal feed.
    pub feed_mm_min: Option<Real>,
    /// Foam around the strip on every side, mm.
    pub margin_mm: Real,
    /// Lead-in length, mm (at least 20).
    pub lead_in_mm: Real,
    /// Lead-out length, mm (at least 20).
    pub lead_out_mm: Real,
}

impl Default for RuledSection {
    fn default() -> Self {
        RuledSection {
            strips: None,
            single_patch: false,
            traced_curves: 33,
            control_points: 12,
            samples_per_span: 3,
            closeness_weight: 1.0,
            fairness_weight: 1e-3,
            kink_target_deg: 1e-3,
            rulings: 41,
            machine: "linuxcnc-xyuv".into(),
            feed_mm_min: None,
            margin_mm: 20.0,
            lead_in_mm: 25.0,
            lead_out_mm: 25.0,
        }
    }
}

impl RuledSection {
    /// Range checks: the first bad key (`model.ruled.<key>`) and what to give instead.
    pub fn check(&self) -> Result<(), (String, String)> {
        let bad = |k: &str, m: &str| Err((format!("model.ruled.{k}"), m.to_string()));
        if let Some(n) = self.strips
            && !(1..=super::init::MAX_STRIPS).contains(&n)
        {
            return bad("strips", "must be between 1 and 2000");
        }
        if self.strips.is_some_and(|n| n != 1) && self.single_patch {
            return bad(
                "single_patch",
                "one patch is one strip; remove `strips` or this key",
            );
        }
        if !(3..=1000).contains(&self.traced_curves) {
            return bad("traced_curves", "must be between 3 and 1000");
        }
        if !(4..=1000).contains(&self.control_points) {
            return bad("control_points", "must be between 4 and 1000");
        }
        if self.control_points > self.traced_curves {
            return bad(
                "control_points",
                "must not exceed `traced_curves` (each curve is fitted to one point per traced curve)",
            );
        }
        if !(1..=64).contains(&self.samples_per_span) {
            return bad("samples_per_span", "must be between 1 and 64");
        }
        for (k, v) in [
            ("closeness_weight", self.closeness_weight),
            ("fairness_weight", self.fairness_weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(k, "must be zero or a positive weight");
            }
        }
        if !(self.kink_target_deg.is_finite() && self.kink_target_deg > 0.0) {
            return bad("kink_target_deg", "must be a positive angle in degrees");
        }
        if !(2..=10_000).contains(&self.rulings) {
            return bad("rulings", "must be between 2 and 10,000 per strip");
        }
        if self.machine.trim().is_empty() {
            return bad(
                "machine",
                "give a built-in profile (`linuxcnc-xyuv`, `grbl-xyza`) or a profile file",
            );
        }
        let [lo, hi] = crate::fabricate::hotwire::FEED_RANGE_MM_MIN;
        if let Some(f) = self.feed_mm_min
            && !(f.is_finite() && (lo..=hi).contains(&f))
        {
            return Err((
                "model.ruled.feed_mm_min".into(),
                format!("must be a feed in mm/min from {lo} to {hi}"),
            ));
        }
        if !(self.margin_mm.is_finite() && (0.0..=1000.0).contains(&self.margin_mm)) {
            return bad("margin_mm", "must be between 0 and 1000 mm");
        }
        for (k, v) in [
            ("lead_in_mm", self.lead_in_mm),
            ("lead_out_mm", self.lead_out_mm),
        ] {
            if !(v.is_finite() && (20.0..=1000.0).contains(&v)) {
                return bad(k, "must be between 20 and 1000 mm");
            }
        }
        Ok(())
    }
}
