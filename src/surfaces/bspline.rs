//! Uniform cubic B-splines: the 1D basis (values and derivatives, Gram matrices for fairness)
//! and scalar tensor-product patches built from two of them. Fitted design surfaces use the
//! patch; curves of strip models can use the 1D basis alone.

use crate::math::Real;

/// Uniform cubic B-spline basis on `[t0, t1]` cut into `spans` equal spans, with the knots
/// continued uniformly past both ends (no end multiplicity): `spans + 3` functions, four of
/// them non-zero on every span, C2 everywhere. Beyond the interval every function continues
/// as its second-order Taylor polynomial at the end (value, slope and second derivative of
/// the end kept, C2 across the end): a fit evaluated past its data bends on as it ended
/// instead of following the cubic term of its last span, which grows without bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UniformCubic {
    t0: Real,
    spans: usize,
    h: Real,
}

/// Gauss-Legendre nodes on `[0, 1]` with four points: exact for the degree-6 products of two
/// cubic pieces that the Gram matrices integrate.
const GAUSS4: [(Real, Real); 4] = [
    (0.069_431_844_202_973_71, 0.173_927_422_568_726_93),
    (0.330_009_478_207_571_9, 0.326_072_577_431_273_07),
    (0.669_990_521_792_428_1, 0.326_072_577_431_273_07),
    (0.930_568_155_797_026_3, 0.173_927_422_568_726_93),
];

impl UniformCubic {
    /// Basis on `[t0, t1]` (`t1 > t0`) with `spans >= 1` spans.
    pub fn new(t0: Real, t1: Real, spans: usize) -> UniformCubic {
        let spans = spans.max(1);
        UniformCubic {
            t0,
            spans,
            h: (t1 - t0) / spans as Real,
        }
    }

    /// Number of basis functions (control points along this direction).
    pub fn count(&self) -> usize {
        self.spans + 3
    }

    /// Number of spans.
    pub fn spans(&self) -> usize {
        self.spans
    }

    /// Span length.
    pub fn span_length(&self) -> Real {
        self.h
    }

    /// Index of the first of the four functions non-zero at `t`, and their values, first and
    /// second derivatives (`[values, d/dt, d²/dt²]`).
    pub fn eval(&self, t: Real) -> (usize, [[Real; 4]; 3]) {
        let t1 = self.t0 + self.spans as Real * self.h;
        continued(t, self.t0, t1, |t| self.eval_inside(t))
    }

    /// [`Self::eval`] by the span polynomials (the end spans' continued past the ends).
    fn eval_inside(&self, t: Real) -> (usize, [[Real; 4]; 3]) {
        let x = (t - self.t0) / self.h;
        let j = (x.floor().max(0.0) as usize).min(self.spans - 1);
        let s = x - j as Real;
        let r = 1.0 - s;
        let (s2, s3) = (s * s, s * s * s);
        let values = [
            r * r * r / 6.0,
            (3.0 * s3 - 6.0 * s2 + 4.0) / 6.0,
            (-3.0 * s3 + 3.0 * s2 + 3.0 * s + 1.0) / 6.0,
            s3 / 6.0,
        ];
        let ih = 1.0 / self.h;
        let first = [
            -0.5 * r * r * ih,
            (1.5 * s2 - 2.0 * s) * ih,
            (-1.5 * s2 + s + 0.5) * ih,
            0.5 * s2 * ih,
        ];
        let ih2 = ih * ih;
        let second = [
            r * ih2,
            (3.0 * s - 2.0) * ih2,
            (1.0 - 3.0 * s) * ih2,
            s * ih2,
        ];
        (j, [values, first, second])
    }

    /// Gram matrix of the `d`-th derivatives (`d` ≤ 2), `G[i][k] = ∫ N_i^(d) N_{i+k}^(d) dt`
    /// over `[t0, t1]` for `k = 0..=3` (the band: functions further apart do not overlap).
    pub fn gram(&self, d: usize) -> Vec<[Real; 4]> {
        let d = d.min(2);
        let mut g = vec![[0.0; 4]; self.count()];
        for j in 0..self.spans {
            for &(s, w) in &GAUSS4 {
                let t = self.t0 + (j as Real + s) * self.h;
                let (first, b) = self.eval(t);
                for a in 0..4 {
                    for c in a..4 {
                        g[first + a][c - a] += w * self.h * b[d][a] * b[d][c];
                    }
                }
            }
        }
        g
    }
}

/// Cubic B-spline basis on increasing breakpoints `x_0 < … < x_S` (any spacing), the knots
/// continued past both ends at the spacing of the end spans (no end multiplicity): `S + 3`
/// functions, four of them non-zero on every span, C2 everywhere, continued past the ends as
/// their second-order Taylor polynomials like [`UniformCubic`]. On uniform breakpoints it is
/// that basis exactly (and evaluates by its span polynomials); refined spans are where a fit
/// needs them (a knot line of the designer's NURBS, where curvature has a kink).
#[derive(Debug, Clone, PartialEq)]
pub struct CubicBasis {
    /// The uniform basis when the breakpoints are uniform (the fast path).
    uniform: Option<UniformCubic>,
    /// Full knot vector: `x_0 - 3h_0, …, x_0, …, x_S, …, x_S + 3h_last`.
    knots: Vec<Real>,
}

impl From<UniformCubic> for CubicBasis {
    fn from(b: UniformCubic) -> CubicBasis {
        let h = b.span_length();
        let knots = (0..b.spans() + 7)
            .map(|k| b.t0 + (k as Real - 3.0) * h)
            .collect();
        CubicBasis {
            uniform: Some(b),
            knots,
        }
    }
}

impl CubicBasis {
    /// Basis on the breakpoints `x` (at least two, strictly increasing); `None` otherwise.
    pub fn new(x: &[Real]) -> Option<CubicBasis> {
        let ok =
            x.len() >= 2 && x.iter().all(|t| t.is_finite()) && x.windows(2).all(|w| w[1] > w[0]);
        if !ok {
            return None;
        }
        let s = x.len() - 1;
        let (h0, h1) = (x[1] - x[0], x[s] - x[s - 1]);
        let mut knots: Vec<Real> = (0..3).map(|k| x[0] - (3 - k) as Real * h0).collect();
        knots.extend_from_slice(x);
        knots.extend((1..=3).map(|k| x[s] + k as Real * h1));
        Some(CubicBasis {
            uniform: None,
            knots,
        })
    }

    /// Number of basis functions.
    pub fn count(&self) -> usize {
        self.spans() + 3
    }

    /// Number of spans.
    pub fn spans(&self) -> usize {
        self.knots.len() - 7
    }

    /// The breakpoints `x_0..=x_S`.
    pub fn breakpoints(&self) -> &[Real] {
        &self.knots[3..self.knots.len() - 3]
    }

    /// Length of span `j`.
    pub fn span_length(&self, j: usize) -> Real {
        self.knots[j + 4] - self.knots[j + 3]
    }

    /// Index of the first of the four functions non-zero at `t`, and their values, first and
    /// second derivatives (`[values, d/dt, d²/dt²]`), as [`UniformCubic::eval`].
    pub fn eval(&self, t: Real) -> (usize, [[Real; 4]; 3]) {
        if let Some(u) = &self.uniform {
            return u.eval(t);
        }
        let x = self.breakpoints();
        let (t0, t1) = (x[0], x[x.len() - 1]);
        continued(t, t0, t1, |t| self.eval_inside(t))
    }

    /// Span of `t` (clamped to the first and last), by bisection.
    fn span_of(&self, t: Real) -> usize {
        let x = self.breakpoints();
        (x.partition_point(|&k| k <= t).max(1) - 1).min(self.spans() - 1)
    }

    /// Cox-de Boor recursion on the span of `t`: the non-zero functions of degrees 1, 2 and 3,
    /// then the derivatives from the lower degrees.
    fn eval_inside(&self, t: Real) -> (usize, [[Real; 4]; 3]) {
        let j = self.span_of(t);
        let kn = &self.knots;
        // Knot span [kn[mu], kn[mu + 1]); function i of degree p is non-zero on
        // [kn[i], kn[i + p + 1]); the non-zero ones of degree p are mu - p ..= mu.
        let mu = j + 3;
        let mut n = [[0.0; 4]; 4];
        n[0][0] = 1.0;
        for p in 1..=3 {
            for r in 0..=p {
                // Function i = mu - p + r of degree p from i and i + 1 of degree p - 1 (the
                // non-zero ones of degree p - 1 are mu - p + 1 + s, s = 0..p).
                let i = mu - p + r;
                let lower = |s: isize| {
                    if s >= 0 && (s as usize) < p {
                        n[p - 1][s as usize]
                    } else {
                        0.0
                    }
                };
                let s = r as isize - 1;
                let a = (t - kn[i]) / (kn[i + p] - kn[i]);
                let b = (kn[i + p + 1] - t) / (kn[i + p + 1] - kn[i + 1]);
                n[p][r] = a * lower(s) + b * lower(s + 1);
            }
        }
        // Derivative of function i of degree p: p (N_{i,p-1} / (k_{i+p} - k_i) -
        // N_{i+1,p-1} / (k_{i+p+1} - k_{i+1})); applied to degree-2 values and to the
        // degree-2 derivatives (from degree 1).
        let deriv = |vals: &[Real], p: usize, r: usize| {
            let i = mu - p + r;
            let lower = |s: isize| {
                if s >= 0 && (s as usize) < p {
                    vals[s as usize]
                } else {
                    0.0
                }
            };
            let s = r as isize - 1;
            p as Real
                * (lower(s) / (kn[i + p] - kn[i]) - lower(s + 1) / (kn[i + p + 1] - kn[i + 1]))
        };
        let mut d2_1 = [0.0; 3];
        for (r, d) in d2_1.iter_mut().enumerate() {
            *d = deriv(&n[1][..2], 2, r);
        }
        let mut out = [[0.0; 4]; 3];
        for r in 0..4 {
            out[0][r] = n[3][r];
            out[1][r] = deriv(&n[2][..3], 3, r);
            out[2][r] = deriv(&d2_1, 3, r);
        }
        (j, out)
    }

    /// Third derivatives of the four functions non-zero on span `j` (constant there).
    pub fn third(&self, j: usize) -> [Real; 4] {
        let x = self.breakpoints();
        let h = x[j + 1] - x[j];
        let (_, a) = self.eval_inside(x[j] + 0.25 * h);
        let (_, b) = self.eval_inside(x[j] + 0.75 * h);
        [0, 1, 2, 3].map(|k| (b[2][k] - a[2][k]) / (0.5 * h))
    }

    /// Gram matrix of the `d`-th derivatives (`d` ≤ 2), as [`UniformCubic::gram`].
    pub fn gram(&self, d: usize) -> Vec<[Real; 4]> {
        self.gram_scaled(d, 0)
    }

    /// Gram matrix of the `d`-th derivatives, each span's contribution weighted by its length
    /// to the power `2e`: `∫ (h(t)^e N_i^(d)) (h(t)^e N_{i+k}^(d)) dt` with `h(t)` the length of
    /// the span of `t` (a dimensionless fairness term on uneven spans; on uniform ones `h^2e`
    /// times [`Self::gram`]).
    pub fn gram_scaled(&self, d: usize, e: usize) -> Vec<[Real; 4]> {
        let d = d.min(2);
        let x = self.breakpoints().to_vec();
        let mut g = vec![[0.0; 4]; self.count()];
        for j in 0..self.spans() {
            let h = x[j + 1] - x[j];
            let scale = h.powi(2 * e as i32);
            for &(s, w) in &GAUSS4 {
                let (first, b) = self.eval(x[j] + s * h);
                for a in 0..4 {
                    for c in a..4 {
                        g[first + a][c - a] += scale * w * h * b[d][a] * b[d][c];
                    }
                }
            }
        }
        g
    }
}

/// A scalar tensor-product cubic B-spline `s(u, v) = Σ c_ij N_i(u) M_j(v)`; coefficient
/// `(i, j)` is stored at `j · bu.count() + i`.
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    /// Basis along `u`.
    pub bu: CubicBasis,
    /// Basis along `v`.
    pub bv: CubicBasis,
    /// Coefficients, `u` fastest.
    pub coef: Vec<Real>,
}

impl Patch {
    /// `[s, s_u, s_v, s_uu, s_uv, s_vv]` at `(u, v)`.
    pub fn derivatives(&self, u: Real, v: Real) -> [Real; 6] {
        let (iu, a) = self.bu.eval(u);
        let (iv, b) = self.bv.eval(v);
        let n = self.bu.count();
        let mut out = [0.0; 6];
        for (q, bq) in (0..4).map(|q| (q, [b[0][q], b[1][q], b[2][q]])) {
            let row = &self.coef[(iv + q) * n + iu..(iv + q) * n + iu + 4];
            // Contract along u first: value, first and second u-derivatives of this row.
            let mut r = [0.0; 3];
            for (p, c) in row.iter().enumerate() {
                r[0] += c * a[0][p];
                r[1] += c * a[1][p];
                r[2] += c * a[2][p];
            }
            out[0] += r[0] * bq[0];
            out[1] += r[1] * bq[0];
            out[2] += r[0] * bq[1];
            out[3] += r[2] * bq[0];
            out[4] += r[1] * bq[1];
            out[5] += r[0] * bq[2];
        }
        out
    }

    /// Value at `(u, v)`.
    pub fn value(&self, u: Real, v: Real) -> Real {
        let (iu, a) = self.bu.eval(u);
        let (iv, b) = self.bv.eval(v);
        let n = self.bu.count();
        let mut s = 0.0;
        for (q, bq) in b[0].iter().enumerate() {
            let row = &self.coef[(iv + q) * n + iu..(iv + q) * n + iu + 4];
            let r: Real = row.iter().zip(&a[0]).map(|(c, w)| c * w).sum();
            s += r * bq;
        }
        s
    }
}

/// The basis at `t` by `inside` on `[t0, t1]`, continued past either end by its second-order
/// Taylor expansion at that end (so values, slopes and curvature stay continuous there).
fn continued(
    t: Real,
    t0: Real,
    t1: Real,
    inside: impl Fn(Real) -> (usize, [[Real; 4]; 3]),
) -> (usize, [[Real; 4]; 3]) {
    let e = if t < t0 {
        t0
    } else if t > t1 {
        t1
    } else {
        return inside(t);
    };
    let (j, [v, d1, d2]) = inside(e);
    let d = t - e;
    let mut out = [[0.0; 4]; 3];
    for k in 0..4 {
        out[0][k] = v[k] + d * d1[k] + 0.5 * d * d * d2[k];
        out[1][k] = d1[k] + d * d2[k];
        out[2][k] = d2[k];
    }
    (j, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_of_unity_and_exact_derivatives() {
        let b = UniformCubic::new(-2.0, 3.0, 7);
        assert_eq!(b.count(), 10);
        // Inside the ends: there the third derivative jumps (to the Taylor continuation), which
        // the central differences below would see.
        for k in 1..500 {
            let t = -2.0 + 5.0 * k as Real / 500.0;
            let (_, w) = b.eval(t);
            assert!((w[0].iter().sum::<Real>() - 1.0).abs() < 1e-14);
            assert!(w[1].iter().sum::<Real>().abs() < 1e-12);
            assert!(w[2].iter().sum::<Real>().abs() < 1e-10);
            // Derivatives against central differences of the whole function set.
            let dt = 1e-6;
            let full = |t: Real, d: usize| {
                let (i, w) = b.eval(t);
                let mut f = vec![0.0; b.count()];
                f[i..i + 4].copy_from_slice(&w[d]);
                f
            };
            let (p, m) = (full(t + dt, 0), full(t - dt, 0));
            let (p1, m1) = (full(t + dt, 1), full(t - dt, 1));
            let (d1, d2) = (full(t, 1), full(t, 2));
            for i in 0..b.count() {
                assert!((d1[i] - (p[i] - m[i]) / (2.0 * dt)).abs() < 1e-7);
                assert!((d2[i] - (p1[i] - m1[i]) / (2.0 * dt)).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn continues_past_the_ends_as_taylor_polynomials() {
        let b = UniformCubic::new(-2.0, 3.0, 7);
        for &(end, dir) in &[(-2.0, -1.0), (3.0, 1.0)] {
            // C2 across the end.
            let (i0, a) = b.eval(end - dir * 1e-9);
            let (i1, c) = b.eval(end + dir * 1e-9);
            assert_eq!(i0, i1);
            for d in 0..3 {
                for k in 0..4 {
                    assert!((a[d][k] - c[d][k]).abs() < 1e-6, "{end} {d} {k}");
                }
            }
            for step in 1..=20 {
                let t = end + dir * 0.1 * step as Real;
                let (_, w) = b.eval(t);
                // Still a partition of unity; second derivatives frozen at the end's.
                assert!((w[0].iter().sum::<Real>() - 1.0).abs() < 1e-12);
                assert!(w[1].iter().sum::<Real>().abs() < 1e-12);
                let (_, e) = b.eval(end);
                assert_eq!(w[2], e[2]);
            }
        }
    }

    #[test]
    fn reproduces_cubics_exactly() {
        // Quasi-interpolation coefficients of t³ (Marsden): a cubic lies in the spline space,
        // so a least-squares fit through many samples must return it to round-off.
        let (t0, t1, spans) = (0.0, 2.0, 5);
        let b = UniformCubic::new(t0, t1, spans);
        let f = |t: Real| 1.0 - 2.0 * t + 0.5 * t * t * t;
        let n = b.count();
        let mut a = vec![vec![0.0; n]; n];
        let mut rhs = vec![0.0; n];
        for k in 0..=200 {
            let t = t1 * k as Real / 200.0;
            let (i, w) = b.eval(t);
            for p in 0..4 {
                rhs[i + p] += w[0][p] * f(t);
                for q in 0..4 {
                    a[i + p][i + q] += w[0][p] * w[0][q];
                }
            }
        }
        // Gaussian elimination (dense, tiny).
        for c in 0..n {
            let piv = a[c][c];
            let pivot_row = a[c].clone();
            for r in c + 1..n {
                let m = a[r][c] / piv;
                for (x, y) in a[r][c..].iter_mut().zip(&pivot_row[c..]) {
                    *x -= m * y;
                }
                rhs[r] -= m * rhs[c];
            }
        }
        let mut x = vec![0.0; n];
        for c in (0..n).rev() {
            let s: Real = (c + 1..n).map(|k| a[c][k] * x[k]).sum();
            x[c] = (rhs[c] - s) / a[c][c];
        }
        for k in 0..=37 {
            let t = t1 * k as Real / 37.0;
            let (i, w) = b.eval(t);
            let v: Real = (0..4).map(|p| x[i + p] * w[0][p]).sum();
            let d2: Real = (0..4).map(|p| x[i + p] * w[2][p]).sum();
            assert!((v - f(t)).abs() < 1e-10, "{t}: {v} vs {}", f(t));
            assert!((d2 - 3.0 * t).abs() < 1e-8);
        }
    }

    #[test]
    fn gram_matrices_integrate_known_functions() {
        // With all coefficients 1 the spline is 1: Σ_ik G0 = length; derivatives vanish.
        let b = UniformCubic::new(1.0, 4.0, 6);
        for d in 0..3 {
            let g = b.gram(d);
            let total: Real = g
                .iter()
                .map(|row| row[0] + 2.0 * row[1..].iter().sum::<Real>())
                .sum();
            let want = if d == 0 { 3.0 } else { 0.0 };
            assert!((total - want).abs() < 1e-12, "d = {d}: {total}");
        }
        // Coefficients i·h reproduce t (up to a shift): ∫ (t')² = length.
        let h = b.span_length();
        let c: Vec<Real> = (0..b.count()).map(|i| i as Real * h).collect();
        let g = b.gram(1);
        let mut e = 0.0;
        for i in 0..b.count() {
            for k in 0..4 {
                if i + k < b.count() {
                    let m = if k == 0 { 1.0 } else { 2.0 };
                    e += m * g[i][k] * c[i] * c[i + k];
                }
            }
        }
        assert!((e - 3.0).abs() < 1e-12, "{e}");
    }

    #[test]
    fn knot_basis_on_uniform_breakpoints_is_the_uniform_basis() {
        let u = UniformCubic::new(-2.0, 3.0, 7);
        let x: Vec<Real> = (0..=7).map(|k| -2.0 + 5.0 * k as Real / 7.0).collect();
        let b = CubicBasis::new(&x).unwrap();
        assert_eq!((b.count(), b.spans()), (u.count(), u.spans()));
        for k in 0..=700 {
            // Inside and past both ends (the Taylor continuation).
            let t = -3.0 + 7.0 * k as Real / 700.0;
            let ((i, w), (j, v)) = (b.eval(t), u.eval(t));
            assert_eq!(i, j, "{t}");
            for d in 0..3 {
                for q in 0..4 {
                    assert!((w[d][q] - v[d][q]).abs() < 1e-10, "{t} {d} {q}");
                }
            }
        }
        let fast = CubicBasis::from(u);
        for d in 0..3 {
            for (g, h) in b.gram(d).iter().zip(&u.gram(d)) {
                for q in 0..4 {
                    assert!((g[q] - h[q]).abs() < 1e-10);
                }
            }
            // Span-length weights on uniform spans: h^2e times the plain matrix.
            let h2 = u.span_length().powi(2 * d as i32);
            for (g, h) in fast.gram_scaled(d, d).iter().zip(&u.gram(d)) {
                for q in 0..4 {
                    assert!((g[q] - h2 * h[q]).abs() < 1e-10 * (1.0 + h2 * h[q].abs()));
                }
            }
        }
        assert!(CubicBasis::new(&[0.0, 1.0, 1.0]).is_none());
        assert!(CubicBasis::new(&[0.0]).is_none());
    }

    #[test]
    fn knot_basis_on_uneven_breakpoints_is_c2_with_exact_derivatives() {
        let x = [0.0, 0.3, 1.5, 1.6, 2.9, 4.0];
        let b = CubicBasis::new(&x).unwrap();
        let full = |t: Real, d: usize| {
            let (i, w) = b.eval(t);
            let mut f = vec![0.0; b.count()];
            f[i..i + 4].copy_from_slice(&w[d]);
            f
        };
        for k in 1..800 {
            let t = 4.0 * k as Real / 800.0;
            let (_, w) = b.eval(t);
            assert!((w[0].iter().sum::<Real>() - 1.0).abs() < 1e-13);
            assert!(w[0].iter().all(|&v| v >= -1e-15));
            assert!(w[1].iter().sum::<Real>().abs() < 1e-11);
            let dt = 1e-6;
            let (p, m) = (full(t + dt, 0), full(t - dt, 0));
            let (p1, m1) = (full(t + dt, 1), full(t - dt, 1));
            let (d1, d2) = (full(t, 1), full(t, 2));
            for i in 0..b.count() {
                assert!((d1[i] - (p[i] - m[i]) / (2.0 * dt)).abs() < 1e-6, "{t} {i}");
                assert!(
                    (d2[i] - (p1[i] - m1[i]) / (2.0 * dt)).abs() < 1e-4,
                    "{t} {i}"
                );
            }
        }
        // C2 across every breakpoint; the third derivative is what jumps.
        for (k, &t) in x.iter().enumerate().take(x.len() - 1).skip(1) {
            for d in 0..3 {
                let (a, c) = (full(t - 1e-10, d), full(t + 1e-10, d));
                for i in 0..b.count() {
                    assert!((a[i] - c[i]).abs() < 1e-6, "breakpoint {k} d {d}");
                }
            }
            // Third derivatives per span: the slope of the (linear) second derivative.
            let h = 1e-3;
            for j in [k - 1, k] {
                let mid = 0.5 * (x[j] + x[j + 1]);
                let (i0, a) = b.eval(mid - h);
                let (_, c) = b.eval(mid + h);
                assert_eq!(i0, j);
                let third = b.third(j);
                for q in 0..4 {
                    assert!((third[q] - (c[2][q] - a[2][q]) / (2.0 * h)).abs() < 1e-6);
                }
            }
        }
        // Gram of the constant: the length; of its derivatives: zero.
        for d in 0..3 {
            let total: Real = b
                .gram(d)
                .iter()
                .map(|row| row[0] + 2.0 * row[1..].iter().sum::<Real>())
                .sum();
            let want = if d == 0 { 4.0 } else { 0.0 };
            assert!((total - want).abs() < 1e-10, "{d}: {total}");
        }
    }

    #[test]
    fn patch_derivatives_match_differences() {
        let (bu, bv) = (
            UniformCubic::new(0.0, 10.0, 4),
            UniformCubic::new(-5.0, 5.0, 3),
        );
        let coef: Vec<Real> = (0..bu.count() * bv.count())
            .map(|k| ((k * 7919) % 13) as Real - 6.0)
            .collect();
        let p = Patch {
            bu: bu.into(),
            bv: bv.into(),
            coef,
        };
        let h = 1e-5;
        for &(u, v) in &[(1.3, -4.1), (5.0, 0.2), (9.7, 3.3), (2.5, 1.25)] {
            let d = p.derivatives(u, v);
            assert!((d[0] - p.value(u, v)).abs() < 1e-12);
            let du = |u: Real, v: Real| p.derivatives(u, v)[1];
            let fd = [
                (p.value(u + h, v) - p.value(u - h, v)) / (2.0 * h),
                (p.value(u, v + h) - p.value(u, v - h)) / (2.0 * h),
                (du(u + h, v) - du(u - h, v)) / (2.0 * h),
                (du(u, v + h) - du(u, v - h)) / (2.0 * h),
                (p.derivatives(u, v + h)[2] - p.derivatives(u, v - h)[2]) / (2.0 * h),
            ];
            for (k, f) in fd.iter().enumerate() {
                assert!((d[k + 1] - f).abs() < 1e-5, "{k}: {} vs {f}", d[k + 1]);
            }
        }
    }
}
