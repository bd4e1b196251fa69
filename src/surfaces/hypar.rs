//! Hyperbolic paraboloid over a rectangular plan: the classic doubly ruled shell roof.

use super::{ParametricSurface, SurfaceError, finite, positive};
use crate::math::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// `[surface.hypar]`: `z = height + rise · (2x / span_x) · (2y / span_y)` over the rectangle
/// `|x| <= span_x / 2`, `|y| <= span_y / 2`; two opposite corners rise by `rise`, the other two
/// drop by it.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct HyparParams {
    /// Plan size along x, mm.
    pub span_x: Real,
    /// Plan size along y, mm.
    pub span_y: Real,
    /// Height of the high corners above the centre, mm (may be negative to swap corners).
    pub rise: Real,
    /// Height of the centre, mm.
    pub height: Real,
}

impl Default for HyparParams {
    fn default() -> Self {
        HyparParams {
            span_x: 24000.0,
            span_y: 24000.0,
            rise: 4000.0,
            height: 6000.0,
        }
    }
}

/// Validated hypar. `u` = x, `v` = y (mm); `du × dv` points up.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypar {
    params: HyparParams,
    k: Real,
}

impl Hypar {
    /// Checks the parameters and builds the surface.
    pub fn new(params: HyparParams) -> Result<Hypar, SurfaceError> {
        positive("hypar", "span_x", params.span_x)?;
        positive("hypar", "span_y", params.span_y)?;
        finite("hypar", "rise", params.rise)?;
        finite("hypar", "height", params.height)?;
        Ok(Hypar {
            k: 4.0 * params.rise / (params.span_x * params.span_y),
            params,
        })
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &HyparParams {
        &self.params
    }
}

impl ParametricSurface for Hypar {
    fn domain(&self) -> ([Real; 2], [Real; 2]) {
        let (a, b) = (0.5 * self.params.span_x, 0.5 * self.params.span_y);
        ([-a, a], [-b, b])
    }
    fn eval(&self, u: Real, v: Real) -> Vec3 {
        Vec3::new(u, v, self.params.height + self.k * u * v)
    }
    fn du(&self, _u: Real, v: Real) -> Vec3 {
        Vec3::new(1.0, 0.0, self.k * v)
    }
    fn dv(&self, u: Real, _v: Real) -> Vec3 {
        Vec3::new(0.0, 1.0, self.k * u)
    }
    fn duu(&self, _u: Real, _v: Real) -> Vec3 {
        Vec3::zeros()
    }
    fn duv(&self, _u: Real, _v: Real) -> Vec3 {
        Vec3::new(0.0, 0.0, self.k)
    }
    fn dvv(&self, _u: Real, _v: Real) -> Vec3 {
        Vec3::zeros()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        super::super::test_util::check_derivatives(
            &Hypar::new(HyparParams::default()).unwrap(),
            1e-6,
        );
    }

    #[test]
    fn corners_at_rise() {
        let h = Hypar::new(HyparParams::default()).unwrap();
        let ([u0, u1], [v0, v1]) = h.domain();
        assert!((h.eval(u1, v1).z - 10000.0).abs() < 1e-9);
        assert!((h.eval(u0, v1).z - 2000.0).abs() < 1e-9);
        assert!((h.eval(u0, v0).z - 10000.0).abs() < 1e-9);
    }

    #[test]
    fn bad_parameters_are_errors() {
        assert!(
            Hypar::new(HyparParams {
                span_x: 0.0,
                ..Default::default()
            })
            .is_err()
        );
        assert!(
            Hypar::new(HyparParams {
                rise: Real::INFINITY,
                ..Default::default()
            })
            .is_err()
        );
    }
}
