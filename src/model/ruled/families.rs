//! Residual families of ruled strip models on the solver engine: the unknowns are the control
//! points of the curves `p(i, u)` (vertex `i · n + j` of the engine, as in D-strip models).

use crate::math::{Real, Vec3};
use crate::model::dstrip::families::{Sample, point, samples};
use crate::solver::engine::{ResidualFamily, Rows, Var, Vars};
use crate::surfaces::Surface;
use crate::surfaces::bspline::UniformCubic;

/// Ruled-strip kink (DESIGN section 4): at every sample `u` of an inner curve `i`, with
/// `x = p_i'(u)`, `y = p_i − p_{i−1}`, `z = p_{i+1} − p_i`, the residual
/// `det[x, y, z] · |x| / (|x × y| |x × z|)`: the sine of the angle between the planes of the two
/// strips meeting along the curve, zero exactly when `Δ_i p`, `∂u p` and `Δ_{i+1} p` are
/// linearly dependent (the strips join tangent-continuously). The normalising factor is taken
/// from the current iterate, so the rows are trilinear in the control points.
pub struct Kink {
    n: usize,
    curves: usize,
    samples: Vec<Sample>,
    weight: Real,
}

impl Kink {
    /// Rows for the inner curves of `curves` curves with `n` control points, at `us`, with
    /// weight 1.
    pub fn new(basis: UniformCubic, curves: usize, n: usize, us: &[Real]) -> Self {
        Kink {
            n,
            curves,
            samples: samples(&basis, us),
            weight: 1.0,
        }
    }

    /// The same rows with weight `weight`: the kink is the target the solve is held to, so it
    /// outweighs the shaping terms (closeness beyond its band, fairness).
    pub fn weighted(mut self, weight: Real) -> Self {
        self.weight = weight;
        self
    }
}

impl ResidualFamily for Kink {
    fn name(&self) -> &'static str {
        "ruled kink"
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for i in 1..self.curves.saturating_sub(1) {
            for s in &self.samples {
                let mut blocks = [Var::Vertex(0); 12];
                for k in 0..4 {
                    blocks[k] = Var::Vertex(((i - 1) * self.n + s.first + k) as u32);
                    blocks[4 + k] = Var::Vertex((i * self.n + s.first + k) as u32);
                    blocks[8 + k] = Var::Vertex(((i + 1) * self.n + s.first + k) as u32);
                }
                r.push(&blocks);
            }
        }
        r
    }
    fn weight(&self, _iteration: usize) -> Real {
        self.weight
    }
    fn figure(&self, vars: &Vars) -> Option<(&'static str, Real)> {
        let mut worst: Real = 0.0;
        for i in 1..self.curves.saturating_sub(1) {
            for s in &self.samples {
                let (a, _) = point(vars, (i - 1) * self.n, s);
                let (b, x) = point(vars, i * self.n, s);
                let (c, _) = point(vars, (i + 1) * self.n, s);
                let (n1, n2) = (x.cross(&(b - a)), x.cross(&(c - b)));
                let deg = n1.cross(&n2).norm().atan2(n1.dot(&n2)).to_degrees();
                worst = if deg.is_nan() {
                    Real::INFINITY
                } else {
                    worst.max(deg)
                };
            }
        }
        Some(("ruled_kink_deg", worst))
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        let ns = self.samples.len();
        for i in 1..self.curves.saturating_sub(1) {
            for (t, s) in self.samples.iter().enumerate() {
                let row = (i - 1) * ns + t;
                let (a, _) = point(vars, (i - 1) * self.n, s);
                let (b, x) = point(vars, i * self.n, s);
                let (c, _) = point(vars, (i + 1) * self.n, s);
                let (y, z) = (b - a, c - b);
                let scale = x.norm() / (x.cross(&y).norm() * x.cross(&z).norm());
                let scale = if scale.is_finite() { scale } else { 0.0 };
                res[row] = scale * x.dot(&y.cross(&z));
                let (yz, zx, xy) = (y.cross(&z), z.cross(&x), x.cross(&y));
                let j = &mut jac[36 * row..36 * row + 36];
                for k in 0..4 {
                    // Curve i − 1: y = b − Σ n_k a_k.
                    let g0 = -scale * s.n[k] * zx;
                    // Curve i: x = Σ d_k b_k, y = Σ n_k b_k − a, z = c − Σ n_k b_k.
                    let g1 = scale * (s.d[k] * yz + s.n[k] * zx - s.n[k] * xy);
                    // Curve i + 1: z = Σ n_k c_k − b.
                    let g2 = scale * s.n[k] * xy;
                    j[3 * k..3 * k + 3].copy_from_slice(g0.as_slice());
                    j[12 + 3 * k..15 + 3 * k].copy_from_slice(g1.as_slice());
                    j[24 + 3 * k..27 + 3 * k].copy_from_slice(g2.as_slice());
                }
            }
        }
    }
}

/// Closeness of the strips to the design surface: points `(1 − t) p_i(u) + t p_{i+1}(u)` on
/// the rulings (`t` in [`RULING_STATIONS`]), each held to the tangent plane at its closest
/// surface point `q`, re-projected before every linearisation. Holding points inside the
/// rulings, not only on the curves, keeps the rulings on the surface.
///
/// Held as a band: with `d = n_q · (x − q)` and the station's band half-width `b`, the
/// residual is `d − clamp(d, −b, b)`, zero inside the band. The band of every station is its
/// distance at the first linearisation plus a slack, so no station ends farther from the
/// surface than it started (by more than the slack) while the kink rows move the points
/// inside their bands freely; a station is never pulled onto a faceted design mesh's creases.
pub struct RulingCloseness<'a> {
    surface: &'a dyn Surface,
    origin: Vec3,
    scale: Real,
    n: usize,
    curves: usize,
    samples: Vec<Sample>,
    foot: Vec<(Vec3, Vec3)>,
    /// Band half-width per row (solver units); empty until the first `prepare`.
    band: Vec<Real>,
    /// Slack added to every station's start distance (solver units).
    slack: Real,
    /// Whether the rows are a band (see [`RulingCloseness::banded`]).
    banded: bool,
    weight: Real,
}

/// Stations along every ruling held to the surface.
pub const RULING_STATIONS: [Real; 3] = [0.0, 0.5, 1.0];

impl<'a> RulingCloseness<'a> {
    /// Rows at the samples `us` of every strip; positions in solver units
    /// (`world = origin + scale · local`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        surface: &'a dyn Surface,
        origin: Vec3,
        scale: Real,
        basis: UniformCubic,
        curves: usize,
        n: usize,
        us: &[Real],
        weight: Real,
    ) -> Self {
        let rows = curves.saturating_sub(1) * us.len() * RULING_STATIONS.len();
        RulingCloseness {
            surface,
            origin,
            scale,
            n,
            curves,
            samples: samples(&basis, us),
            foot: vec![(Vec3::zeros(), Vec3::z()); rows],
            band: Vec::new(),
            slack: 0.0,
            banded: false,
            weight,
        }
    }

    /// Holds every station within its start distance plus `slack_mm` instead of pulling it
    /// onto the surface; without it, every row pulls its station onto the tangent plane.
    pub fn banded(mut self, slack_mm: Real) -> Self {
        self.slack = slack_mm / self.scale;
        self.band = Vec::new();
        self.banded = true;
        self
    }

    fn station(&self, vars: &Vars, i: usize, s: &Sample, t: Real) -> Vec3 {
        (1.0 - t) * point(vars, i * self.n, s).0 + t * point(vars, (i + 1) * self.n, s).0
    }
}

impl ResidualFamily for RulingCloseness<'_> {
    fn name(&self) -> &'static str {
        "ruling closeness"
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for i in 0..self.curves.saturating_sub(1) {
            for s in &self.samples {
                for _ in RULING_STATIONS {
                    let mut b = [Var::Vertex(0); 8];
                    for k in 0..4 {
                        b[k] = Var::Vertex((i * self.n + s.first + k) as u32);
                        b[4 + k] = Var::Vertex(((i + 1) * self.n + s.first + k) as u32);
                    }
                    r.push(&b);
                }
            }
        }
        r
    }
    fn prepare(&mut self, vars: &mut Vars) {
        let mut row = 0;
        for i in 0..self.curves.saturating_sub(1) {
            for s in &self.samples {
                for t in RULING_STATIONS {
                    let p = self.station(vars, i, s, t);
                    let c = self.surface.closest_point(&(self.origin + p * self.scale));
                    self.foot[row] = ((c.point - self.origin) / self.scale, c.normal);
                    row += 1;
                }
            }
        }
        // The band is set once, from the start's distances (rows in the order of `rows`).
        if self.banded && self.band.is_empty() {
            let mut band = Vec::with_capacity(row);
            for i in 0..self.curves.saturating_sub(1) {
                for s in &self.samples {
                    for t in RULING_STATIONS {
                        let (q, nq) = self.foot[band.len()];
                        let d = nq.dot(&(self.station(vars, i, s, t) - q));
                        band.push(if d.is_finite() { d.abs() } else { 0.0 } + self.slack);
                    }
                }
            }
            self.band = band;
        }
    }
    fn weight(&self, _iteration: usize) -> Real {
        self.weight
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        let mut row = 0;
        for i in 0..self.curves.saturating_sub(1) {
            for s in &self.samples {
                for t in RULING_STATIONS {
                    let (q, nq) = self.foot[row];
                    let d = nq.dot(&(self.station(vars, i, s, t) - q));
                    let b = self.band.get(row).copied().unwrap_or(0.0);
                    res[row] = d - d.clamp(-b, b);
                    // Inside the band the row neither pulls nor pushes.
                    let on = if d.abs() > b { 1.0 } else { 0.0 };
                    let j = &mut jac[24 * row..24 * row + 24];
                    for k in 0..4 {
                        let g0 = on * (1.0 - t) * s.n[k] * nq;
                        let g1 = on * t * s.n[k] * nq;
                        j[3 * k..3 * k + 3].copy_from_slice(g0.as_slice());
                        j[12 + 3 * k..15 + 3 * k].copy_from_slice(g1.as_slice());
                    }
                    row += 1;
                }
            }
        }
    }
}
