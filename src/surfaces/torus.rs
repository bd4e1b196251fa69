//! Torus patch: a doubly curved shell with one family of circles of each size.

use super::{ParametricSurface, SurfaceError, angle_range, positive};
use crate::math::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// `[surface.torus]`: torus around the z axis, centre at the origin.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct TorusParams {
    /// Distance from the axis to the tube centre, mm.
    pub major_radius: Real,
    /// Tube radius, mm; must be smaller than `major_radius`.
    pub minor_radius: Real,
    /// Start of the angle around the axis, degrees from the x axis.
    pub major_min_deg: Real,
    /// End of the angle around the axis, degrees.
    pub major_max_deg: Real,
    /// Start of the angle around the tube, degrees (0 = outer equator, 90 = top).
    pub minor_min_deg: Real,
    /// End of the angle around the tube, degrees.
    pub minor_max_deg: Real,
}

impl Default for TorusParams {
    fn default() -> Self {
        TorusParams {
            major_radius: 20000.0,
            minor_radius: 8000.0,
            major_min_deg: -40.0,
            major_max_deg: 40.0,
            minor_min_deg: 0.0,
            minor_max_deg: 140.0,
        }
    }
}

/// Validated torus patch. `u` = angle around the axis, `v` = angle around the tube (radians);
/// `du × dv` points away from the tube centre.
#[derive(Debug, Clone, PartialEq)]
pub struct Torus {
    params: TorusParams,
    big: Real,
    small: Real,
    dom: ([Real; 2], [Real; 2]),
}

impl Torus {
    /// Checks the parameters and builds the surface.
    pub fn new(params: TorusParams) -> Result<Torus, SurfaceError> {
        positive("torus", "major_radius", params.major_radius)?;
        positive("torus", "minor_radius", params.minor_radius)?;
        if params.minor_radius >= params.major_radius {
            return Err(SurfaceError::TubeTooThick {
                minor: params.minor_radius,
                major: params.major_radius,
            });
        }
        angle_range(
            "torus",
            ("major_min_deg", "major_max_deg"),
            (params.major_min_deg, params.major_max_deg),
            (-360.0, 720.0),
        )?;
        angle_range(
            "torus",
            ("minor_min_deg", "minor_max_deg"),
            (params.minor_min_deg, params.minor_max_deg),
            (-360.0, 720.0),
        )?;
        Ok(Torus {
            big: params.major_radius,
            small: params.minor_radius,
            dom: (
                [
                    params.major_min_deg.to_radians(),
                    params.major_max_deg.to_radians(),
                ],
                [
                    params.minor_min_deg.to_radians(),
                    params.minor_max_deg.to_radians(),
                ],
            ),
            params,
        })
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &TorusParams {
        &self.params
    }
}

impl ParametricSurface for Torus {
    fn domain(&self) -> ([Real; 2], [Real; 2]) {
        self.dom
    }
    fn eval(&self, u: Real, v: Real) -> Vec3 {
        let (su, cu) = u.sin_cos();
        let (sv, cv) = v.sin_cos();
        let w = self.big + self.small * cv;
        Vec3::new(w * cu, w * su, self.small * sv)
    }
    fn du(&self, u: Real, v: Real) -> Vec3 {
        let (su, cu) = u.sin_cos();
        let w = self.big + self.small * v.cos();
        Vec3::new(-w * su, w * cu, 0.0)
    }
    fn dv(&self, u: Real, v: Real) -> Vec3 {
        let (su, cu) = u.sin_cos();
        let (sv, cv) = v.sin_cos();
        Vec3::new(
            -self.small * sv * cu,
            -self.small * sv * su,
            self.small * cv,
        )
    }
    fn duu(&self, u: Real, v: Real) -> Vec3 {
        let (su, cu) = u.sin_cos();
        let w = self.big + self.small * v.cos();
        Vec3::new(-w * cu, -w * su, 0.0)
    }
    fn duv(&self, u: Real, v: Real) -> Vec3 {
        let (su, cu) = u.sin_cos();
        let sv = v.sin();
        Vec3::new(self.small * sv * su, -self.small * sv * cu, 0.0)
    }
    fn dvv(&self, u: Real, v: Real) -> Vec3 {
        let (su, cu) = u.sin_cos();
        let (sv, cv) = v.sin_cos();
        Vec3::new(
            -self.small * cv * cu,
            -self.small * cv * su,
            -self.small * sv,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        super::super::test_util::check_derivatives(
            &Torus::new(TorusParams::default()).unwrap(),
            1e-6,
        );
    }

    #[test]
    fn bad_parameters_are_errors() {
        let p = TorusParams {
            minor_radius: 20000.0,
            ..Default::default()
        };
        assert!(matches!(
            Torus::new(p),
            Err(SurfaceError::TubeTooThick { .. })
        ));
        let p = TorusParams {
            major_min_deg: 10.0,
            major_max_deg: -10.0,
            ..Default::default()
        };
        assert!(matches!(
            Torus::new(p),
            Err(SurfaceError::BadAngleRange { .. })
        ));
        let p = TorusParams {
            minor_min_deg: 0.0,
            minor_max_deg: 400.0,
            ..Default::default()
        };
        assert!(Torus::new(p).is_err());
    }
}
