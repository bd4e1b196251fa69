//! Initial ruled strip models from the curvature of the design surface: the asymptotic curves
//! of both families are traced across the parameter domain, the less curved family gives the
//! rulings, the strip count follows from the tolerance (a chord of length `L` of a curve of
//! curvature `κ` deviates from it by about `κ L² / 8`), and the curves `p_i` join the points
//! that cut every traced ruling curve into equal shares of `∫ √κ ds`.

use crate::math::{Real, Vec3};
use crate::model::dstrip::StripModel;
use crate::model::dstrip::init::{MAX_STRIP_SPANS, fit_curve};
use crate::surfaces::ParametricSurface;
use crate::surfaces::curvature::{self, CurvatureGrid, Region};

/// Largest number of strips a ruled model is built with.
pub const MAX_STRIPS: usize = 2000;

/// How the initial model is made.
#[derive(Debug, Clone, PartialEq)]
pub struct RuledInit {
    /// Largest wire deviation from the design surface, mm (sets the strip count).
    pub tolerance_mm: Real,
    /// Fixed strip count instead of the one from the tolerance.
    pub strips: Option<usize>,
    /// One patch over the whole surface: refused where the asymptotic curves are too curved.
    pub single_patch: bool,
    /// Asymptotic curves traced across the surface (the samples each curve `p_i` is fitted to).
    pub traced_curves: usize,
    /// Control points per curve `p_i`.
    pub control_points: usize,
    /// Curvature grid samples per side for the analysis of the surface.
    pub grid: usize,
}

impl Default for RuledInit {
    fn default() -> Self {
        RuledInit {
            tolerance_mm: 1.0,
            strips: None,
            single_patch: false,
            traced_curves: 33,
            control_points: 12,
            grid: 40,
        }
    }
}

/// What the curvature analysis found.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// Share of the curvature grid samples with `K < 0`.
    pub negative_share: Real,
    /// Extreme Gaussian curvature over the grid, 1/mm².
    pub gaussian_range: [Real; 2],
    /// The strip-count lower bound `max_j ∫ √(κ / (8 tol)) ds` of each asymptotic family.
    pub family_bounds: [Real; 2],
    /// The family of the rulings (the less curved one, the smaller bound).
    pub family: usize,
    /// The chosen family's lower bound on the strip count.
    pub lower_bound: Real,
    /// The bound for curves `p_i` along parameter lines: `∫` of the envelope over the traced
    /// curves of `√(κ / (8 tol))` per unit of the parameter the rulings progress along (at
    /// least the lower bound); the default strip count is its ceiling.
    pub envelope_bound: Real,
    /// Strips chosen.
    pub strips: usize,
    /// Largest curvature of a traced ruling curve, 1/mm.
    pub max_ruling_curvature: Real,
    /// The traced curves of the ruling family (surface points).
    pub traced: Vec<Vec<Vec3>>,
}

/// Why no ruled model can be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RuledInitError {
    /// A region of positive Gaussian curvature.
    #[error(
        "positively curved region {index} of {count} near ({x:.0}, {y:.0}, {z:.0}) mm (parameters u {u0:.4}..{u1:.4}, v {v0:.4}..{v1:.4}, largest Gaussian curvature {k:.3e} /mm², {share:.0}% of the surface): a ruled surface has K ≤ 0, so no ruled strip follows it within {tol} mm; cut it as another model or split the design"
    )]
    Positive {
        /// 1-based index of the region.
        index: usize,
        /// Regions found.
        count: usize,
        /// Point in the region.
        x: Real,
        /// Point in the region.
        y: Real,
        /// Point in the region.
        z: Real,
        /// Parameter box.
        u0: Real,
        /// Parameter box.
        u1: Real,
        /// Parameter box.
        v0: Real,
        /// Parameter box.
        v1: Real,
        /// Largest `K` there.
        k: Real,
        /// Share of the surface (grid samples), percent.
        share: Real,
        /// The tolerance.
        tol: Real,
    },
    /// The tracing failed or the options contradict the surface.
    #[error("{0}")]
    Other(String),
}

/// Curvature analysis and the initial model of `s`.
pub fn initial_model(
    s: &dyn ParametricSurface,
    settings: &RuledInit,
) -> Result<(StripModel, Analysis), RuledInitError> {
    let grid = CurvatureGrid::sample(s, settings.grid);
    let ([u0, u1], [v0, v1]) = s.domain();
    let corners = [
        s.eval(u0, v0),
        s.eval(u1, v0),
        s.eval(u0, v1),
        s.eval(u1, v1),
        s.eval(0.5 * (u0 + u1), 0.5 * (v0 + v1)),
    ];
    let pts: Vec<Vec3> = grid
        .samples
        .iter()
        .flatten()
        .map(|c| c.point)
        .chain(corners)
        .collect();
    let diag = crate::math::Aabb::from_points(&pts).map_or(0.0, |b| b.diagonal());
    let positive = grid.positive_regions(settings.tolerance_mm, diag);
    if let Some(r) = positive.first() {
        return Err(positive_error(r, 1, positive.len(), &grid, settings));
    }
    let gaussian_range = grid
        .samples
        .iter()
        .flatten()
        .fold([Real::INFINITY, Real::NEG_INFINITY], |[a, b], c| {
            [a.min(c.gaussian), b.max(c.gaussian)]
        });
    let tol = settings.tolerance_mm;
    let step = diag / 400.0;
    let mut families = Vec::new();
    for family in 0..2 {
        let (traced, k) = trace_family(s, family, settings.traced_curves.max(2), step)?;
        let pts: Vec<Vec<Vec3>> = traced
            .iter()
            .map(|c| c.iter().map(|n| n.0).collect())
            .collect();
        let bound = pts.iter().map(|c| bound_of(c, tol).0).fold(0.0, Real::max);
        families.push((bound, traced, pts, k));
    }
    let family = if families[1].0 < families[0].0 - 1e-9 {
        1
    } else {
        0
    };
    let (lower_bound, traced, pts, k) = families[family].clone();
    // The curves p_i are parameter lines across the rulings, at equal shares of the
    // envelope (over the traced curves) of √(κ / (8 tol)) per unit of the progress parameter.
    let (lo, hi) = if k == 0 { (u0, u1) } else { (v0, v1) };
    let bins = 400;
    let mut envelope = vec![0.0; bins];
    for (c, p) in traced.iter().zip(&pts) {
        let kap = curvatures(p);
        for i in 0..c.len() - 1 {
            let (a, b) = (c[i].1[k], c[i + 1].1[k]);
            if b <= a {
                continue;
            }
            let w = 0.5
                * ((kap[i] / (8.0 * tol)).sqrt() + (kap[i + 1] / (8.0 * tol)).sqrt())
                * (p[i + 1] - p[i]).norm()
                / (b - a);
            let (ba, bb) = (
                (((a - lo) / (hi - lo)) * bins as Real) as usize,
                (((b - lo) / (hi - lo)) * bins as Real).ceil() as usize,
            );
            for e in envelope
                .iter_mut()
                .take(bb.min(bins))
                .skip(ba.min(bins - 1))
            {
                *e = Real::max(*e, w);
            }
        }
    }
    let h = (hi - lo) / bins as Real;
    let envelope_bound: Real = envelope.iter().map(|w| w * h).sum();
    let strips = match settings.strips {
        Some(n) => n,
        None if settings.single_patch => {
            if lower_bound > 1.0 + 1e-9 {
                return Err(RuledInitError::Other(format!(
                    "model.ruled.single_patch: the asymptotic curves are too curved for one patch within {} mm (at least {lower_bound:.2} strips); remove the key or give `tolerances.ruling_deviation_mm` = {}",
                    crate::model::number_text(tol),
                    tolerance_for(tol, lower_bound, 1)
                )));
            }
            1
        }
        None => {
            // Counted as a real first: a tiny tolerance needs astronomically many strips.
            let needed = (envelope_bound.max(lower_bound) - 1e-9).ceil().max(1.0);
            if needed.is_nan() || needed > MAX_STRIPS as Real {
                return Err(too_many_strips(needed, tol));
            }
            needed as usize
        }
    };
    if strips > MAX_STRIPS {
        return Err(RuledInitError::Other(format!(
            "model.ruled.strips: {strips} strips are more than the {MAX_STRIPS} a ruled model is built with; give at most {MAX_STRIPS}"
        )));
    }
    check_spans(strips, settings.control_points, settings.strips.is_some())?;
    let max_ruling_curvature = pts.iter().map(|c| bound_of(c, tol).1).fold(0.0, Real::max);
    // Split values of the progress parameter: equal shares of ∫ (envelope + η).
    let eta = 0.05 * envelope_bound / (hi - lo) + 1e-12;
    let mut cum = vec![0.0];
    for w in &envelope {
        cum.push(cum[cum.len() - 1] + (w + eta) * h);
    }
    let total = cum[bins];
    let levels: Vec<Real> = (0..=strips)
        .map(|i| {
            let target = total * i as Real / strips as Real;
            let b = cum.partition_point(|c| *c < target).clamp(1, bins);
            let t = ((target - cum[b - 1]) / (cum[b] - cum[b - 1])).clamp(0.0, 1.0);
            lo + h * ((b - 1) as Real + t)
        })
        .collect();
    let m = traced.len();
    let ts: Vec<Real> = (0..m).map(|j| j as Real / (m - 1) as Real).collect();
    let at_level = |c: &[Node], p: &[Vec3], level: Real| -> Vec3 {
        if level <= c[0].1[k] {
            return p[0];
        }
        let i = c.partition_point(|n| n.1[k] < level).clamp(1, c.len() - 1);
        let (a, b) = (c[i - 1].1[k], c[i].1[k]);
        let t = if b > a {
            ((level - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        p[i - 1] + t * (p[i] - p[i - 1])
    };
    let curves = levels
        .iter()
        .enumerate()
        .map(|(i, &level)| {
            let q: Vec<Vec3> = traced
                .iter()
                .zip(&pts)
                .map(|(c, p)| match i {
                    0 => p[0],
                    _ if i == strips => p[p.len() - 1],
                    _ => at_level(c, p, level),
                })
                .collect();
            fit_curve(&q, &ts, settings.control_points)
        })
        .collect();
    let traced = pts;
    Ok((
        StripModel::full(curves),
        Analysis {
            negative_share: grid.negative_share(),
            gaussian_range,
            family_bounds: [families[0].0, families[1].0],
            family,
            lower_bound,
            envelope_bound,
            strips,
            max_ruling_curvature,
            traced,
        },
    ))
}

/// Refuses a model of `strips` strips between curves of `control` control points over
/// [`MAX_STRIP_SPANS`] strip spans (the D-strip models' limit: every span couples eight
/// control points in the solve), before any curve is fitted; `given` says whether the strip
/// count is the job's own (`model.ruled.strips`) or the tolerance's.
pub fn check_spans(strips: usize, control: usize, given: bool) -> Result<(), RuledInitError> {
    let per_strip = control.saturating_sub(3).max(1);
    let spans = strips.saturating_mul(per_strip);
    if spans <= MAX_STRIP_SPANS {
        return Ok(());
    }
    // Most control points that fit this many strips (at least 4: one span per curve).
    let most_control = MAX_STRIP_SPANS / strips + 3;
    let fewer_strips = if given {
        format!(
            ", or at most {} model.ruled.strips",
            MAX_STRIP_SPANS / per_strip
        )
    } else {
        String::new()
    };
    let advice = if most_control >= 4 {
        format!("give model.ruled.control_points of at most {most_control}{fewer_strips}")
    } else {
        format!(
            "give fewer model.ruled.strips (at most {})",
            MAX_STRIP_SPANS / per_strip
        )
    };
    Err(RuledInitError::Other(format!(
        "model.ruled.control_points: {strips} strips between curves of {control} control points \
         make {spans} strip spans, more than the limit of {MAX_STRIP_SPANS}; {advice}"
    )))
}

/// Most rulings of a ruled model, all strips together (`model.ruled.rulings` per strip): each
/// is a wire position of a G-code program, a row of `rulings.csv` and a deviation measured on
/// the design surface.
pub const MAX_RULINGS: usize = 1_000_000;

/// Refuses `rulings` per strip over `strips` strips past [`MAX_RULINGS`], naming the key and
/// the most rulings per strip that fit.
pub fn check_rulings(strips: usize, rulings: usize) -> Result<(), RuledInitError> {
    let total = strips.saturating_mul(rulings);
    if total <= MAX_RULINGS {
        return Ok(());
    }
    Err(RuledInitError::Other(format!(
        "model.ruled.rulings: {rulings} rulings on each of {strips} strips make {total}, more \
         than the limit of {MAX_RULINGS}; give model.ruled.rulings of at most {}",
        (MAX_RULINGS / strips).max(2)
    )))
}

/// The strip count from the curvature falls as `1 / √tol` (a chord of length `L` deviates
/// by `κ L² / 8`): the tolerance at which `needed` strips at `tol` become [`MAX_STRIPS`].
fn too_many_strips(needed: Real, tol: Real) -> RuledInitError {
    let count = if needed < 1e12 {
        format!("{needed:.0}")
    } else {
        format!("{needed:.2e}")
    };
    let works = format!(
        "give `tolerances.ruling_deviation_mm` = {} mm or more",
        tolerance_for(tol, needed, MAX_STRIPS)
    );
    RuledInitError::Other(format!(
        "tolerances.ruling_deviation_mm: a wire deviation of {tol} mm needs {count} strips on this surface, more than the {MAX_STRIPS} a ruled model is built with; {works}, or set model.ruled.strips"
    ))
}

/// A tolerance, rounded up, at which a strip-count bound of `bound` at `tol` falls to
/// `strips` (the bound scales as `1 / √tol`).
fn tolerance_for(tol: Real, bound: Real, strips: usize) -> String {
    let t = tol * (bound / strips as Real).powi(2) * 1.02;
    if !(t.is_finite() && t > 0.0) {
        return "1".into();
    }
    crate::model::three_digits_up(t)
}

fn positive_error(
    r: &Region,
    index: usize,
    count: usize,
    grid: &CurvatureGrid,
    settings: &RuledInit,
) -> RuledInitError {
    RuledInitError::Positive {
        index,
        count,
        x: r.point.x,
        y: r.point.y,
        z: r.point.z,
        u0: r.u[0],
        u1: r.u[1],
        v0: r.v[0],
        v1: r.v[1],
        k: r.max_gaussian,
        share: 100.0 * r.samples as Real / grid.samples.len() as Real,
        tol: settings.tolerance_mm,
    }
}

/// `(∫ √(κ / (8 tol)) ds, max κ)` along a polyline, κ from the circle through three
/// consecutive points.
fn bound_of(c: &[Vec3], tol: Real) -> (Real, Real) {
    let k = curvatures(c);
    let mut total = 0.0;
    for i in 0..c.len() - 1 {
        let ds = (c[i + 1] - c[i]).norm();
        total += 0.5 * ((k[i] / (8.0 * tol)).sqrt() + (k[i + 1] / (8.0 * tol)).sqrt()) * ds;
    }
    (total, k.iter().copied().fold(0.0, Real::max))
}

/// Discrete curvature at every point (ends copy their neighbours).
fn curvatures(c: &[Vec3]) -> Vec<Real> {
    let n = c.len();
    let mut k = vec![0.0; n];
    for i in 1..n.saturating_sub(1) {
        let (a, b) = (c[i] - c[i - 1], c[i + 1] - c[i]);
        let chord = (c[i + 1] - c[i - 1]).norm();
        let v = 2.0 * a.cross(&b).norm() / (a.norm() * b.norm() * chord);
        k[i] = if v.is_finite() { v } else { 0.0 };
    }
    if n >= 3 {
        k[0] = k[1];
        k[n - 1] = k[n - 2];
    }
    k
}

/// Which edge of the domain a traced curve ended on: `0` u = u0, `1` u = u1, `2` v = v0,
/// `3` v = v1; `None` where it stopped inside (the curvature stopped being negative).
type Edge = Option<usize>;

/// A point of a traced curve and its parameters.
type Node = (Vec3, [Real; 2]);

/// The asymptotic curves of one family through `count` seeds on the domain's middle line
/// across the family, each traced both ways to the boundary of the domain. Only seeds whose
/// curves end on the same two edges as the centre curve are used (a strip runs from one edge
/// to the opposite one); where curves run out through a side edge, the seeds are confined to
/// the band of those that do not, and the model covers that band.
fn trace_family(
    s: &dyn ParametricSurface,
    family: usize,
    count: usize,
    step: Real,
) -> Result<(Vec<Vec<Node>>, usize), RuledInitError> {
    let ([u0, u1], [v0, v1]) = s.domain();
    let (uc, vc) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
    let not_negative = |u: Real, v: Real| {
        let p = s.eval(u, v);
        RuledInitError::Other(format!(
            "the surface is not negatively curved at ({:.0}, {:.0}, {:.0}) mm: no asymptotic direction to lay a ruling along there",
            p.x, p.y, p.z
        ))
    };
    let d = curvature::asymptotic_parameter_directions(s, uc, vc)
        .ok_or_else(|| not_negative(uc, vc))?[family];
    // Seeds across the family's direction, on the middle parameter line.
    let along_u = (d[0] / (u1 - u0)).abs() >= (d[1] / (v1 - v0)).abs();
    let seed = |t: Real| {
        if along_u {
            [uc, v0 + t * (v1 - v0)]
        } else {
            [u0 + t * (u1 - u0), vc]
        }
    };
    let curve = |t: Real| -> Result<(Vec<Node>, [Edge; 2]), RuledInitError> {
        let q = seed(t);
        let start = curvature::asymptotic_parameter_directions(s, q[0], q[1])
            .map(|dd| pick(s, q, &dd, d))
            .ok_or_else(|| not_negative(q[0], q[1]))?;
        let (fwd, ef) = trace(s, q, start, step);
        let (back, eb) = trace(s, q, [-start[0], -start[1]], step);
        let mut c: Vec<Node> = back.into_iter().rev().collect();
        c.extend(fwd.into_iter().skip(1));
        Ok((c, [eb, ef]))
    };
    let (_, centre) = curve(0.5)?;
    if centre.iter().any(|e| e.is_none()) || centre[0] == centre[1] {
        let p = s.eval(uc, vc);
        return Err(RuledInitError::Other(format!(
            "the asymptotic curve through the centre ({:.0}, {:.0}, {:.0}) mm does not run from one edge of the surface to another; the surface is not negatively curved along it",
            p.x, p.y, p.z
        )));
    }
    let same = |t: Real| curve(t).map(|(_, e)| e == centre);
    let mut range = [0.0, 1.0];
    for (side, end) in [(0, 0.0), (1, 1.0)] {
        if same(end)? {
            continue;
        }
        let (mut good, mut bad): (Real, Real) = (0.5, end);
        for _ in 0..30 {
            let mid = 0.5 * (good + bad);
            if same(mid)? {
                good = mid;
            } else {
                bad = mid;
            }
        }
        range[side] = good;
    }
    if range[1] - range[0] < 1e-3 {
        return Err(RuledInitError::Other(
            "the asymptotic curves do not run across the surface from one edge to the opposite one"
                .into(),
        ));
    }
    let mut out = Vec::with_capacity(count);
    for j in 0..count {
        let t = range[0] + (range[1] - range[0]) * j as Real / (count - 1) as Real;
        let (c, _) = curve(t)?;
        if c.len() < 3 {
            return Err(RuledInitError::Other(
                "an asymptotic curve could not be traced across the surface".into(),
            ));
        }
        out.push(c);
    }
    // The parameter the curves progress along: it must rise along every curve.
    let k = if along_u { 0 } else { 1 };
    for c in &mut out {
        if c[c.len() - 1].1[k] < c[0].1[k] {
            c.reverse();
        }
        if c.windows(2).any(|w| w[1].1[k] < w[0].1[k]) {
            return Err(RuledInitError::Other(
                "an asymptotic curve turns back across the surface; no strips can follow it".into(),
            ));
        }
    }
    Ok((out, k))
}

/// Of the two asymptotic directions `dd` at `p`, the one nearer (in space) to the parameter
/// direction `want`, signed to agree with it.
fn pick(
    s: &dyn ParametricSurface,
    p: [Real; 2],
    dd: &[[Real; 2]; 2],
    want: [Real; 2],
) -> [Real; 2] {
    let (fu, fv) = (s.du(p[0], p[1]), s.dv(p[0], p[1]));
    let space = |d: [Real; 2]| fu * d[0] + fv * d[1];
    let w = space(want);
    let (a, b) = (space(dd[0]).dot(&w), space(dd[1]).dot(&w));
    let (d, dot) = if a.abs() >= b.abs() {
        (dd[0], a)
    } else {
        (dd[1], b)
    };
    if dot < 0.0 { [-d[0], -d[1]] } else { d }
}

/// Surface points of an asymptotic curve from `p` in parameter direction `dir` (unit speed on
/// the surface), midpoint steps of `step` mm, to the boundary of the domain (and which edge)
/// or to where the curvature stops being negative.
fn trace(s: &dyn ParametricSurface, p: [Real; 2], dir: [Real; 2], step: Real) -> (Vec<Node>, Edge) {
    let ([u0, u1], [v0, v1]) = s.domain();
    let eps = [1e-9 * (u1 - u0), 1e-9 * (v1 - v0)];
    let bounds = [(u0, u1), (v0, v1)];
    let inside =
        |q: [Real; 2]| (0..2).all(|k| q[k] >= bounds[k].0 - eps[k] && q[k] <= bounds[k].1 + eps[k]);
    let mut pts = vec![(s.eval(p[0], p[1]), p)];
    let (mut q, mut d) = (p, dir);
    for _ in 0..100_000 {
        let Some(dd) = curvature::asymptotic_parameter_directions(s, q[0], q[1]) else {
            return (pts, None);
        };
        let d1 = pick(s, q, &dd, d);
        let mid = [q[0] + 0.5 * step * d1[0], q[1] + 0.5 * step * d1[1]];
        let d2 = if inside(mid) {
            match curvature::asymptotic_parameter_directions(s, mid[0], mid[1]) {
                Some(dm) => pick(s, mid, &dm, d1),
                None => d1,
            }
        } else {
            d1
        };
        let next = [q[0] + step * d2[0], q[1] + step * d2[1]];
        if !inside(next) {
            // The last piece up to the edge it crosses first.
            let (mut t, mut edge): (Real, usize) = (1.0, 0);
            for k in 0..2 {
                let (lo, hi) = bounds[k];
                let delta = next[k] - q[k];
                if next[k] > hi + eps[k] && delta > 0.0 && (hi - q[k]) / delta <= t {
                    (t, edge) = ((hi - q[k]) / delta, 2 * k + 1);
                }
                if next[k] < lo - eps[k] && delta < 0.0 && (lo - q[k]) / delta <= t {
                    (t, edge) = ((lo - q[k]) / delta, 2 * k);
                }
            }
            let end = [
                (q[0] + t * (next[0] - q[0])).clamp(u0, u1),
                (q[1] + t * (next[1] - q[1])).clamp(v0, v1),
            ];
            if t > 1e-6 {
                pts.push((s.eval(end[0], end[1]), end));
            }
            return (pts, Some(edge));
        }
        q = [next[0].clamp(u0, u1), next[1].clamp(v0, v1)];
        d = d2;
        pts.push((s.eval(q[0], q[1]), q));
    }
    (pts, None)
}
