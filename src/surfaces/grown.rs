//! A parametric surface on a parameter domain grown past the design boundary, so that a
//! generated net reaches beyond the boundary and boundary panels can be trimmed to it.

use super::ParametricSurface;
use crate::math::{Real, Vec3};

/// Samples along each domain direction when measuring the slowest parameter speed.
const SPEED_SAMPLES: usize = 9;

/// `inner` evaluated on its domain grown in every open direction; the formulas of the
/// built-ins hold outside their domain, so the extension is the same analytic surface.
pub struct Grown<S: ParametricSurface> {
    inner: S,
    dom: ([Real; 2], [Real; 2]),
}

impl<S: ParametricSurface> Grown<S> {
    /// Grows the domain of `inner` by about `length` (mm, on the surface) on both sides of
    /// each direction that is not `closed`, but never beyond `limits` (where the
    /// parametrisation stops being regular, e.g. a dome's pole).
    pub fn new(inner: S, length: Real, closed: [bool; 2], limits: ([Real; 2], [Real; 2])) -> Self {
        let ([u0, u1], [v0, v1]) = inner.domain();
        // The slowest speed sets the margin, so the grown band is at least `length` wide.
        let mut speed = [Real::INFINITY; 2];
        for i in 0..SPEED_SAMPLES {
            for j in 0..SPEED_SAMPLES {
                let s = |k: usize| k as Real / (SPEED_SAMPLES - 1) as Real;
                let (u, v) = (u0 + (u1 - u0) * s(i), v0 + (v1 - v0) * s(j));
                speed[0] = speed[0].min(inner.du(u, v).norm());
                speed[1] = speed[1].min(inner.dv(u, v).norm());
            }
        }
        let grow = |[a, b]: [Real; 2], speed: Real, closed: bool, [lo, hi]: [Real; 2]| {
            if closed || speed.is_nan() || speed <= 0.0 || !length.is_finite() {
                return [a, b];
            }
            let m = length / speed;
            [(a - m).max(lo.min(a)), (b + m).min(hi.max(b))]
        };
        let dom = (
            grow([u0, u1], speed[0], closed[0], limits.0),
            grow([v0, v1], speed[1], closed[1], limits.1),
        );
        Grown { inner, dom }
    }

    /// The surface on its own domain.
    pub fn inner(&self) -> &S {
        &self.inner
    }
}

impl<S: ParametricSurface> ParametricSurface for Grown<S> {
    fn domain(&self) -> ([Real; 2], [Real; 2]) {
        self.dom
    }
    fn derivatives(&self, u: Real, v: Real) -> [Vec3; 5] {
        self.inner.derivatives(u, v)
    }
    fn eval(&self, u: Real, v: Real) -> Vec3 {
        self.inner.eval(u, v)
    }
    fn du(&self, u: Real, v: Real) -> Vec3 {
        self.inner.du(u, v)
    }
    fn dv(&self, u: Real, v: Real) -> Vec3 {
        self.inner.dv(u, v)
    }
    fn duu(&self, u: Real, v: Real) -> Vec3 {
        self.inner.duu(u, v)
    }
    fn duv(&self, u: Real, v: Real) -> Vec3 {
        self.inner.duv(u, v)
    }
    fn dvv(&self, u: Real, v: Real) -> Vec3 {
        self.inner.dvv(u, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surfaces::{Dome, DomeParams, Wave, WaveParams};

    #[test]
    fn grows_open_directions_and_respects_limits() {
        let w = Wave::new(WaveParams::default()).unwrap();
        let inf = [Real::NEG_INFINITY, Real::INFINITY];
        let g = Grown::new(w, 1500.0, [false, false], (inf, inf));
        let ([u0, u1], [v0, v1]) = g.domain();
        // The wave's u and v are plan x and y: grown by at most the panel size.
        assert!(
            (-1500.0..-1000.0).contains(&u0) && u1 > 31000.0,
            "{u0} {u1}"
        );
        assert!(v0 < -1000.0 && v1 > 21000.0, "{v0} {v1}");
        let d = Dome::new(DomeParams::default()).unwrap();
        let lim = ([0.02, 3.0], inf);
        let g = Grown::new(d, 50000.0, [false, true], lim);
        let ([u0, u1], [v0, v1]) = g.domain();
        assert_eq!([u0, u1], [0.02, 3.0]);
        assert_eq!([v0, v1], [0.0, std::f64::consts::TAU]);
    }
}
