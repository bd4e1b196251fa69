//! Surface of revolution of a free profile: vaults, towers and vases; its meridians and
//! parallels are exactly the principal curvature lines.

use super::{ParametricSurface, SurfaceError, angle_range, finite};
use crate::math::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// Samples per spline segment when checking that the radius stays positive and the height
/// keeps rising.
const RADIUS_CHECK_SAMPLES: usize = 32;

/// `[surface.revolution]`: the profile `(radius_mm, z_mm)` points, interpolated by a natural C2
/// cubic spline in chord length, turned about the z axis over an azimuth range. List the points
/// from the base upward so the normal points outward.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct RevolutionParams {
    /// Profile points `[radius_mm, z_mm]`, at least 2; every radius > 0, z rising from point
    /// to point (and along the spline between them): then every height has one parallel, so
    /// the surface cannot fold onto itself and its normal points outward.
    pub profile: Vec<[Real; 2]>,
    /// Start of the azimuth range, degrees from the x axis.
    pub azimuth_min_deg: Real,
    /// End of the azimuth range, degrees; at most 360 more than the start.
    pub azimuth_max_deg: Real,
}

impl Default for RevolutionParams {
    fn default() -> Self {
        RevolutionParams {
            profile: vec![
                [16000.0, 0.0],
                [13000.0, 5000.0],
                [10500.0, 10000.0],
                [10000.0, 14000.0],
                [11500.0, 18000.0],
            ],
            azimuth_min_deg: 0.0,
            azimuth_max_deg: 180.0,
        }
    }
}

/// Natural cubic spline through `(t_i, y_i)`: value and exact first and second derivatives.
#[derive(Debug, Clone, PartialEq)]
struct Spline {
    t: Vec<Real>,
    y: Vec<Real>,
    m: Vec<Real>,
}

impl Spline {
    /// Natural end conditions (zero second derivative); `t` strictly increasing, `len >= 2`.
    fn natural(t: &[Real], y: &[Real]) -> Spline {
        let n = t.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // Tridiagonal system for the interior second derivatives (Thomas algorithm).
            let k = n - 2;
            let mut diag = vec![0.0; k];
            let mut rhs = vec![0.0; k];
            let mut upper = vec![0.0; k];
            for i in 0..k {
                let (h0, h1) = (t[i + 1] - t[i], t[i + 2] - t[i + 1]);
                diag[i] = 2.0 * (h0 + h1);
                upper[i] = h1;
                rhs[i] = 6.0 * ((y[i + 2] - y[i + 1]) / h1 - (y[i + 1] - y[i]) / h0);
            }
            for i in 1..k {
                let lower = t[i + 1] - t[i];
                let w = lower / diag[i - 1];
                diag[i] -= w * upper[i - 1];
                rhs[i] -= w * rhs[i - 1];
            }
            for i in (0..k).rev() {
                let next = if i + 1 < k { m[i + 2] } else { 0.0 };
                m[i + 1] = (rhs[i] - upper[i] * next) / diag[i];
            }
        }
        Spline {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    /// `(value, first, second)` derivative at `t` (cubic extrapolation outside the knots).
    fn eval(&self, t: Real) -> (Real, Real, Real) {
        let n = self.t.len();
        let i = self.t.partition_point(|&k| k <= t).clamp(1, n - 1) - 1;
        let h = self.t[i + 1] - self.t[i];
        let a = (self.t[i + 1] - t) / h;
        let b = (t - self.t[i]) / h;
        let (y0, y1, m0, m1) = (self.y[i], self.y[i + 1], self.m[i], self.m[i + 1]);
        let val = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let d1 =
            (y1 - y0) / h - (3.0 * a * a - 1.0) / 6.0 * h * m0 + (3.0 * b * b - 1.0) / 6.0 * h * m1;
        let d2 = a * m0 + b * m1;
        (val, d1, d2)
    }
}

/// Validated surface of revolution. `u` = azimuth (radians), `v` = chord-length profile
/// parameter (mm, 0 at the first point).
#[derive(Debug, Clone, PartialEq)]
pub struct Revolution {
    params: RevolutionParams,
    radius: Spline,
    height: Spline,
    dom: ([Real; 2], [Real; 2]),
}

impl Revolution {
    /// Checks the parameters and builds the surface.
    pub fn new(params: RevolutionParams) -> Result<Revolution, SurfaceError> {
        let pts = &params.profile;
        if pts.len() < 2 {
            return Err(SurfaceError::TooFewProfilePoints { n: pts.len() });
        }
        for p in pts {
            finite("revolution", "profile", p[0])?;
            finite("revolution", "profile", p[1])?;
        }
        angle_range(
            "revolution",
            ("azimuth_min_deg", "azimuth_max_deg"),
            (params.azimuth_min_deg, params.azimuth_max_deg),
            (-360.0, 720.0),
        )?;
        let mut t = vec![0.0];
        for (i, w) in pts.windows(2).enumerate() {
            let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            let scale = w[0][0].abs().max(w[0][1].abs()).max(1.0);
            if d <= 1e-9 * scale {
                return Err(SurfaceError::RepeatedProfilePoint { index: i });
            }
            t.push(t[i] + d);
        }
        for (i, w) in pts.windows(2).enumerate() {
            if w[1][1] <= w[0][1] {
                return Err(SurfaceError::ProfileNotRising {
                    index: i + 1,
                    z: w[1][1],
                    z_prev: w[0][1],
                });
            }
        }
        let rs: Vec<Real> = pts.iter().map(|p| p[0]).collect();
        let zs: Vec<Real> = pts.iter().map(|p| p[1]).collect();
        let radius = Spline::natural(&t, &rs);
        let height = Spline::natural(&t, &zs);
        for i in 0..t.len() - 1 {
            for k in 0..=RADIUS_CHECK_SAMPLES {
                let s = t[i] + (t[i + 1] - t[i]) * k as Real / RADIUS_CHECK_SAMPLES as Real;
                let r = radius.eval(s).0;
                if r <= 0.0 {
                    return Err(SurfaceError::ProfileCrossesAxis {
                        index: i,
                        radius: r,
                    });
                }
                if height.eval(s).1 <= 0.0 {
                    return Err(SurfaceError::ProfileTurnsDown { index: i });
                }
            }
        }
        let dom = (
            [
                params.azimuth_min_deg.to_radians(),
                params.azimuth_max_deg.to_radians(),
            ],
            [0.0, *t.last().unwrap_or(&1.0)],
        );
        Ok(Revolution {
            params,
            radius,
            height,
            dom,
        })
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &RevolutionParams {
        &self.params
    }

    /// Profile radius and height with their first and second derivatives at parameter `v`.
    pub fn profile_at(&self, v: Real) -> ((Real, Real, Real), (Real, Real, Real)) {
        (self.radius.eval(v), self.height.eval(v))
    }
}

impl ParametricSurface for Revolution {
    fn domain(&self) -> ([Real; 2], [Real; 2]) {
        self.dom
    }
    fn eval(&self, u: Real, v: Real) -> Vec3 {
        let (s, c) = u.sin_cos();
        let (r, _, _) = self.radius.eval(v);
        Vec3::new(r * c, r * s, self.height.eval(v).0)
    }
    fn du(&self, u: Real, v: Real) -> Vec3 {
        let (s, c) = u.sin_cos();
        let (r, _, _) = self.radius.eval(v);
        Vec3::new(-r * s, r * c, 0.0)
    }
    fn dv(&self, u: Real, v: Real) -> Vec3 {
        let (s, c) = u.sin_cos();
        let (_, r1, _) = self.radius.eval(v);
        Vec3::new(r1 * c, r1 * s, self.height.eval(v).1)
    }
    fn duu(&self, u: Real, v: Real) -> Vec3 {
        let (s, c) = u.sin_cos();
        let (r, _, _) = self.radius.eval(v);
        Vec3::new(-r * c, -r * s, 0.0)
    }
    fn duv(&self, u: Real, v: Real) -> Vec3 {
        let (s, c) = u.sin_cos();
        let (_, r1, _) = self.radius.eval(v);
        Vec3::new(-r1 * s, r1 * c, 0.0)
    }
    fn dvv(&self, u: Real, v: Real) -> Vec3 {
        let (s, c) = u.sin_cos();
        let (_, _, r2) = self.radius.eval(v);
        Vec3::new(r2 * c, r2 * s, self.height.eval(v).2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        super::super::test_util::check_derivatives(
            &Revolution::new(RevolutionParams::default()).unwrap(),
            1e-6,
        );
    }

    #[test]
    fn spline_interpolates_and_is_c2() {
        let s = Revolution::new(RevolutionParams::default()).unwrap();
        let sp = &s.radius;
        for (i, &t) in sp.t.iter().enumerate() {
            assert!((sp.eval(t).0 - sp.y[i]).abs() < 1e-9);
        }
        // Second derivative is continuous across an interior knot.
        let t = sp.t[2];
        let (l, r) = (sp.eval(t - 1e-7), sp.eval(t + 1e-7));
        assert!((l.2 - r.2).abs() < 1e-9 && (l.1 - r.1).abs() < 1e-9);
        // Natural ends.
        assert!(sp.eval(sp.t[0]).2.abs() < 1e-15);
    }

    #[test]
    fn normal_points_outward() {
        let s = Revolution::new(RevolutionParams::default()).unwrap();
        let (u, v) = (0.3, 5000.0);
        let n = s.du(u, v).cross(&s.dv(u, v));
        let p = s.eval(u, v);
        assert!(n.dot(&Vec3::new(p.x, p.y, 0.0)) > 0.0);
    }

    #[test]
    fn bad_profiles_are_errors() {
        let p = RevolutionParams {
            profile: vec![[1000.0, 0.0]],
            ..Default::default()
        };
        assert!(matches!(
            Revolution::new(p),
            Err(SurfaceError::TooFewProfilePoints { n: 1 })
        ));
        let p = RevolutionParams {
            profile: vec![[1000.0, 0.0], [1000.0, 0.0], [900.0, 50.0]],
            ..Default::default()
        };
        assert!(matches!(
            Revolution::new(p),
            Err(SurfaceError::RepeatedProfilePoint { index: 0 })
        ));
        let p = RevolutionParams {
            profile: vec![[1000.0, 0.0], [-10.0, 500.0]],
            ..Default::default()
        };
        assert!(matches!(
            Revolution::new(p),
            Err(SurfaceError::ProfileCrossesAxis { .. })
        ));
        // z going back down: the meridian would fold over itself.
        let p = RevolutionParams {
            profile: vec![[10000.0, 0.0], [12000.0, 5000.0], [9000.0, 3000.0]],
            ..Default::default()
        };
        assert!(matches!(
            Revolution::new(p),
            Err(SurfaceError::ProfileNotRising { index: 2, .. })
        ));
        // Rising points whose spline overshoots downward between them.
        let p = RevolutionParams {
            profile: vec![
                [10000.0, 0.0],
                [30000.0, 1.0],
                [10000.0, 2.0],
                [10000.0, 8000.0],
            ],
            ..Default::default()
        };
        assert!(matches!(
            Revolution::new(p),
            Err(SurfaceError::ProfileTurnsDown { .. })
        ));
        let p = RevolutionParams {
            azimuth_min_deg: 10.0,
            azimuth_max_deg: 10.0,
            ..Default::default()
        };
        assert!(Revolution::new(p).is_err());
    }
}
