//! Ellipsoid cap: a dome over an elliptical plan, standing on the plane z = 0.

use super::{ParametricSurface, SurfaceError, angle_range, positive};
use crate::math::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// `[surface.dome]`: ellipsoid with semi-axes `semi_axis_x`, `semi_axis_y`, `semi_axis_z`, cut
/// between two polar angles (measured from the top); the cut at `polar_max_deg` lies on z = 0.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct DomeParams {
    /// Semi-axis along x, mm.
    pub semi_axis_x: Real,
    /// Semi-axis along y, mm.
    pub semi_axis_y: Real,
    /// Semi-axis along z (height of the full half-ellipsoid), mm.
    pub semi_axis_z: Real,
    /// Polar angle of the top opening (oculus), degrees from the top; 0 closes the top in a
    /// singular pole, which grid meshes cannot panel.
    pub polar_min_deg: Real,
    /// Polar angle of the base cut, degrees from the top (90 = the equator); at most 180.
    pub polar_max_deg: Real,
    /// Start of the azimuth range, degrees from the x axis.
    pub azimuth_min_deg: Real,
    /// End of the azimuth range, degrees; at most 360 more than the start.
    pub azimuth_max_deg: Real,
}

impl Default for DomeParams {
    fn default() -> Self {
        DomeParams {
            semi_axis_x: 18000.0,
            semi_axis_y: 18000.0,
            semi_axis_z: 12000.0,
            polar_min_deg: 12.0,
            polar_max_deg: 75.0,
            azimuth_min_deg: 0.0,
            azimuth_max_deg: 360.0,
        }
    }
}

/// Validated dome. Parameters: `u` = polar angle (radians, from the top), `v` = azimuth; the
/// normal `du × dv` points outward.
#[derive(Debug, Clone, PartialEq)]
pub struct Dome {
    params: DomeParams,
    a: Real,
    b: Real,
    c: Real,
    z0: Real,
    dom: ([Real; 2], [Real; 2]),
}

impl Dome {
    /// Checks the parameters and builds the surface.
    pub fn new(params: DomeParams) -> Result<Dome, SurfaceError> {
        positive("dome", "semi_axis_x", params.semi_axis_x)?;
        positive("dome", "semi_axis_y", params.semi_axis_y)?;
        positive("dome", "semi_axis_z", params.semi_axis_z)?;
        angle_range(
            "dome",
            ("polar_min_deg", "polar_max_deg"),
            (params.polar_min_deg, params.polar_max_deg),
            (0.0, 180.0),
        )?;
        angle_range(
            "dome",
            ("azimuth_min_deg", "azimuth_max_deg"),
            (params.azimuth_min_deg, params.azimuth_max_deg),
            (-360.0, 720.0),
        )?;
        let t1 = params.polar_max_deg.to_radians();
        Ok(Dome {
            a: params.semi_axis_x,
            b: params.semi_axis_y,
            c: params.semi_axis_z,
            z0: params.semi_axis_z * t1.cos(),
            dom: (
                [params.polar_min_deg.to_radians(), t1],
                [
                    params.azimuth_min_deg.to_radians(),
                    params.azimuth_max_deg.to_radians(),
                ],
            ),
            params,
        })
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &DomeParams {
        &self.params
    }
}

impl ParametricSurface for Dome {
    fn domain(&self) -> ([Real; 2], [Real; 2]) {
        self.dom
    }
    fn eval(&self, u: Real, v: Real) -> Vec3 {
        let (su, cu) = u.sin_cos();
        let (sv, cv) = v.sin_cos();
        Vec3::new(self.a * su * cv, self.b * su * sv, self.c * cu - self.z0)
    }
    fn du(&self, u: Real, v: Real) -> Vec3 {
        let (su, cu) = u.sin_cos();
        let (sv, cv) = v.sin_cos();
        Vec3::new(self.a * cu * cv, self.b * cu * sv, -self.c * su)
    }
    fn dv(&self, u: Real, v: Real) -> Vec3 {
        let su = u.sin();
        let (sv, cv) = v.sin_cos();
        Vec3::new(-self.a * su * sv, self.b * su * cv, 0.0)
    }
    fn duu(&self, u: Real, v: Real) -> Vec3 {
        let (su, cu) = u.sin_cos();
        let (sv, cv) = v.sin_cos();
        Vec3::new(-self.a * su * cv, -self.b * su * sv, -self.c * cu)
    }
    fn duv(&self, u: Real, v: Real) -> Vec3 {
        let cu = u.cos();
        let (sv, cv) = v.sin_cos();
        Vec3::new(-self.a * cu * sv, self.b * cu * cv, 0.0)
    }
    fn dvv(&self, u: Real, v: Real) -> Vec3 {
        let su = u.sin();
        let (sv, cv) = v.sin_cos();
        Vec3::new(-self.a * su * cv, -self.b * su * sv, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        let mut p = DomeParams::default();
        super::super::test_util::check_derivatives(&Dome::new(p.clone()).unwrap(), 1e-6);
        p.semi_axis_y = 25000.0;
        super::super::test_util::check_derivatives(&Dome::new(p).unwrap(), 1e-6);
    }

    #[test]
    fn base_on_ground_and_outward_normal() {
        let d = Dome::new(DomeParams::default()).unwrap();
        let ([_, t1], _) = d.domain();
        assert!(d.eval(t1, 0.3).z.abs() < 1e-9);
        let (u, v) = (0.8, 1.0);
        let n = d.du(u, v).cross(&d.dv(u, v));
        assert!(n.dot(&(d.eval(u, v) + Vec3::new(0.0, 0.0, d.z0))) > 0.0);
    }

    #[test]
    fn bad_parameters_are_errors() {
        let p = DomeParams {
            semi_axis_x: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            Dome::new(p),
            Err(SurfaceError::NonPositive {
                param: "semi_axis_x",
                ..
            })
        ));
        let p = DomeParams {
            polar_min_deg: 50.0,
            polar_max_deg: 50.0,
            ..Default::default()
        };
        assert!(matches!(
            Dome::new(p),
            Err(SurfaceError::BadAngleRange { .. })
        ));
        let p = DomeParams {
            azimuth_max_deg: Real::NAN,
            ..Default::default()
        };
        assert!(matches!(Dome::new(p), Err(SurfaceError::NonFinite { .. })));
    }
}
