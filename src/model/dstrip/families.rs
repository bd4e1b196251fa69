//! Residual families of D-strip models on the solver engine: the unknowns are the control
//! points `b_ij`, vertex `i · n + j` of the engine (curve `i`, `n` control points per curve).
//! Fairness reuses the mesh solver's second-difference family on control-point triples.

use crate::math::{Real, Vec3};
use crate::solver::engine::{ResidualFamily, Rows, Var, Vars};
use crate::surfaces::Surface;
use crate::surfaces::bspline::UniformCubic;

pub use super::CurvePlane;

/// Basis weights at one sample: first control index, values and first derivatives.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sample {
    pub(crate) first: usize,
    pub(crate) n: [Real; 4],
    pub(crate) d: [Real; 4],
}

/// The basis weights of every parameter in `us` (shared with the ruled strip families).
pub(crate) fn samples(basis: &UniformCubic, us: &[Real]) -> Vec<Sample> {
    us.iter()
        .map(|&u| {
            let (first, w) = basis.eval(u);
            Sample {
                first,
                n: w[0],
                d: w[1],
            }
        })
        .collect()
}

/// One row per curve sample `(i, s)` (curve `i` of curves with `n` control points each), on
/// the four control points the sample weighs.
fn push_sample_rows(r: &mut Rows, n: usize, points: &[(usize, Sample)]) {
    for (i, s) in points {
        let b: [Var; 4] = std::array::from_fn(|k| Var::Vertex((i * n + s.first + k) as u32));
        r.push(&b);
    }
}

/// The curve samples `(i, s)` of `per_curve`: curve `i` at its parameters, curve after curve.
fn curve_points(basis: &UniformCubic, per_curve: &[(usize, Vec<Real>)]) -> Vec<(usize, Sample)> {
    per_curve
        .iter()
        .flat_map(|(i, us)| samples(basis, us).into_iter().map(move |s| (*i, s)))
        .collect()
}

/// Point and first derivative of the curve whose control points start at vertex `base`.
pub(crate) fn point(vars: &Vars, base: usize, s: &Sample) -> (Vec3, Vec3) {
    let mut p = Vec3::zeros();
    let mut d = Vec3::zeros();
    for k in 0..4 {
        let c = vars.pos[base + s.first + k];
        p += s.n[k] * c;
        d += s.d[k] * c;
    }
    (p, d)
}

/// Developability: at every sample `u` of strip `i`, with `a = p(i, u)`, `c = p(i + 1, u)`,
/// `r = c − a`, the residual `det[a', r, c'] · |r| / (|r × a'| |r × c'|)`: the sine of the angle
/// between the tangent planes `r × a'` and `r × c'` at the ruling's two ends (DESIGN's strip
/// developability), zero exactly when `∂u p`, `Δ_i p` and `Δ_i ∂u p` are dependent. The
/// normalising factor is taken from the current iterate (frozen in the Jacobian), so the rows
/// are trilinear in the control points.
pub struct Developability {
    n: usize,
    /// Per row: the strip's two curves and the sample.
    rows: Vec<(usize, usize, Sample)>,
}

impl Developability {
    /// Rows for the strips `(a, b, us)` between curves `a` and `b` (of `n` control points
    /// each), at their own samples `us`.
    pub fn new(basis: UniformCubic, n: usize, strips: &[(usize, usize, Vec<Real>)]) -> Self {
        Developability {
            n,
            rows: strips
                .iter()
                .flat_map(|(a, b, us)| samples(&basis, us).into_iter().map(move |s| (*a, *b, s)))
                .collect(),
        }
    }
}

impl ResidualFamily for Developability {
    fn name(&self) -> &'static str {
        "developability"
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for (a, b, s) in &self.rows {
            let mut blocks = [Var::Vertex(0); 8];
            for k in 0..4 {
                blocks[k] = Var::Vertex((a * self.n + s.first + k) as u32);
                blocks[4 + k] = Var::Vertex((b * self.n + s.first + k) as u32);
            }
            r.push(&blocks);
        }
        r
    }
    fn weight(&self, _iteration: usize) -> Real {
        1.0
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        for (row, (ia, ib, s)) in self.rows.iter().enumerate() {
            let (a, da) = point(vars, ia * self.n, s);
            let (c, dc) = point(vars, ib * self.n, s);
            let r = c - a;
            let scale = r.norm() / (r.cross(&da).norm() * r.cross(&dc).norm());
            let scale = if scale.is_finite() { scale } else { 0.0 };
            // det[x, y, z] with x = a', y = r, z = c'.
            let (x, y, z) = (da, r, dc);
            res[row] = scale * x.dot(&y.cross(&z));
            let (yz, zx, xy) = (y.cross(&z), z.cross(&x), x.cross(&y));
            let j = &mut jac[24 * row..24 * row + 24];
            for k in 0..4 {
                // Curve i: x = Σ d_k b, y = −Σ n_k b.
                let g = scale * (s.d[k] * yz - s.n[k] * zx);
                // Curve i + 1: y = Σ n_k b, z = Σ d_k b.
                let h = scale * (s.n[k] * zx + s.d[k] * xy);
                j[3 * k..3 * k + 3].copy_from_slice(g.as_slice());
                j[12 + 3 * k..15 + 3 * k].copy_from_slice(h.as_slice());
            }
        }
    }
}

/// Closeness of the curve samples to the design surface: the tangent-plane distance
/// `n_q · (p(i, u) − q)` to the closest surface point `q`, re-projected before every
/// linearisation (so the curves may slide along the surface).
pub struct Closeness<'a> {
    surface: &'a dyn Surface,
    origin: Vec3,
    scale: Real,
    n: usize,
    /// Curve and sample per row.
    points: Vec<(usize, Sample)>,
    /// Closest point (solver units) and unit normal per curve sample.
    foot: Vec<(Vec3, Vec3)>,
    weight: Real,
}

impl<'a> Closeness<'a> {
    /// Rows at the samples `us` of every curve `(i, us)` of `per_curve` (curves of `n`
    /// control points); positions are solver units (`world = origin + scale · local`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        surface: &'a dyn Surface,
        origin: Vec3,
        scale: Real,
        basis: UniformCubic,
        n: usize,
        per_curve: &[(usize, Vec<Real>)],
        weight: Real,
    ) -> Self {
        let points = curve_points(&basis, per_curve);
        Closeness {
            surface,
            origin,
            scale,
            n,
            foot: vec![(Vec3::zeros(), Vec3::z()); points.len()],
            points,
            weight,
        }
    }
}

impl ResidualFamily for Closeness<'_> {
    fn name(&self) -> &'static str {
        "closeness"
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        push_sample_rows(&mut r, self.n, &self.points);
        r
    }
    fn prepare(&mut self, vars: &mut Vars) {
        for (row, (i, s)) in self.points.iter().enumerate() {
            let p = point(vars, i * self.n, s).0;
            let c = self.surface.closest_point(&(self.origin + p * self.scale));
            self.foot[row] = ((c.point - self.origin) / self.scale, c.normal);
        }
    }
    fn weight(&self, _iteration: usize) -> Real {
        self.weight
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        for (row, (i, s)) in self.points.iter().enumerate() {
            let (q, nq) = self.foot[row];
            res[row] = nq.dot(&(point(vars, i * self.n, s).0 - q));
            for k in 0..4 {
                let g = s.n[k] * nq;
                jac[12 * row + 3 * k..12 * row + 3 * k + 3].copy_from_slice(g.as_slice());
            }
        }
    }
}

/// Given curves in given planes: `n · b_ij = d` for every control point of each such curve
/// (then the whole curve lies in the plane).
pub struct PlanarCurves {
    planes: Vec<CurvePlane>,
    n: usize,
}

impl PlanarCurves {
    /// Rows for every control point of every planar curve (planes in solver units).
    pub fn new(planes: Vec<CurvePlane>, n: usize) -> Self {
        PlanarCurves { planes, n }
    }
}

impl ResidualFamily for PlanarCurves {
    fn name(&self) -> &'static str {
        "planar curves"
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for p in &self.planes {
            for j in 0..self.n {
                r.push(&[Var::Vertex((p.curve * self.n + j) as u32)]);
            }
        }
        r
    }
    fn weight(&self, _iteration: usize) -> Real {
        1.0
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        for (k, p) in self.planes.iter().enumerate() {
            for j in 0..self.n {
                let row = k * self.n + j;
                res[row] = p.normal.dot(&vars.pos[p.curve * self.n + j]) - p.offset;
                jac[3 * row..3 * row + 3].copy_from_slice(p.normal.as_slice());
            }
        }
    }
}

/// Fairness of the control net: second differences along every curve and across the curves
/// (control points of equal index), as triples for [`crate::solver::fairness::Fairness`].
pub fn fairness_triples(curves: usize, n: usize) -> Vec<[usize; 3]> {
    let mut t = Vec::new();
    for i in 0..curves {
        for j in 1..n - 1 {
            t.push([i * n + j - 1, i * n + j, i * n + j + 1]);
        }
    }
    for i in 1..curves.saturating_sub(1) {
        for j in 0..n {
            t.push([(i - 1) * n + j, i * n + j, (i + 1) * n + j]);
        }
    }
    t
}

/// The price of moving a curve sample off the design surface, and across the curves along it,
/// during the final projection steps: at every sample, the rows `√k_n · n_q · δp(i, u)` and
/// `√k_a · (n_q × t) · δp(i, u)` (`q` the closest surface point, `t` the unit curve tangent, both
/// refreshed before every linearisation) with zero residual, so they hold no target and only
/// weigh the step. The projection onto developable strips is then the smallest step in a metric
/// where sliding along the curves is cheapest, moving across them (which narrows a strip)
/// dearer and leaving the surface dearest. A constraint in the engine's sense (it keeps its
/// weight when soft terms are switched off); its weight is zero until [`NormalHold::on`] is
/// set.
pub struct NormalHold<'a> {
    surface: &'a dyn Surface,
    origin: Vec3,
    scale: Real,
    n: usize,
    /// Curve and sample per row (of each kind).
    points: Vec<(usize, Sample)>,
    /// Row directions per curve sample: `√k_n n_q` and `√k_a n_q × t`.
    dirs: Vec<[Vec3; 2]>,
    /// Weight as `f64` bits (zero: off), set by the solve when the projection steps begin.
    pub on: std::sync::Arc<std::sync::atomic::AtomicU64>,
    stiffness: [Real; 2],
}

impl<'a> NormalHold<'a> {
    /// Rows at the curve samples of `per_curve` (as for [`Closeness`], in its solver units),
    /// with `normal` and `across` the stiffnesses `k_n` and `k_a`; off.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        surface: &'a dyn Surface,
        origin: Vec3,
        scale: Real,
        basis: UniformCubic,
        n: usize,
        per_curve: &[(usize, Vec<Real>)],
        normal: Real,
        across: Real,
    ) -> Self {
        let points = curve_points(&basis, per_curve);
        NormalHold {
            surface,
            origin,
            scale,
            n,
            dirs: vec![[Vec3::zeros(); 2]; points.len()],
            points,
            on: Default::default(),
            stiffness: [normal.max(0.0).sqrt(), across.max(0.0).sqrt()],
        }
    }
}

impl ResidualFamily for NormalHold<'_> {
    fn name(&self) -> &'static str {
        "normal hold"
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        // Normal rows, then across rows.
        for _ in 0..2 {
            push_sample_rows(&mut r, self.n, &self.points);
        }
        r
    }
    fn prepare(&mut self, vars: &mut Vars) {
        for (row, (i, s)) in self.points.iter().enumerate() {
            let (p, d) = point(vars, i * self.n, s);
            let nq = self
                .surface
                .closest_point(&(self.origin + p * self.scale))
                .normal;
            let across = nq.cross(&d).try_normalize(0.0).unwrap_or_else(Vec3::zeros);
            self.dirs[row] = [self.stiffness[0] * nq, self.stiffness[1] * across];
        }
    }
    fn weight(&self, _iteration: usize) -> Real {
        Real::from_bits(self.on.load(std::sync::atomic::Ordering::Relaxed))
    }
    fn evaluate(&self, _vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        let half = self.points.len();
        for (kind, block) in [0usize, 1].iter().map(|&k| (k, k * half)) {
            for (t, (_, s)) in self.points.iter().enumerate() {
                let row = block + t;
                res[row] = 0.0;
                let dir = self.dirs[t][kind];
                for k in 0..4 {
                    let g = s.n[k] * dir;
                    jac[12 * row + 3 * k..12 * row + 3 * k + 3].copy_from_slice(g.as_slice());
                }
            }
        }
    }
}
