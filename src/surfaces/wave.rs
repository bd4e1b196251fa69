//! Freeform wave canopy: a smooth height field with alternating domes and saddles.

use super::{ParametricSurface, SurfaceError, finite, positive};
use crate::math::{Real, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// `[surface.wave]`: `z = height + amplitude · sin(2π x / wavelength_x + phase_x) ·
/// cos(2π y / wavelength_y) + slope_x · x + slope_y · y` over `0 <= x <= span_x`,
/// `0 <= y <= span_y`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct WaveParams {
    /// Plan size along x, mm.
    pub span_x: Real,
    /// Plan size along y, mm.
    pub span_y: Real,
    /// Wave amplitude, mm.
    pub amplitude: Real,
    /// Wavelength along x, mm.
    pub wavelength_x: Real,
    /// Wavelength along y, mm.
    pub wavelength_y: Real,
    /// Phase of the x wave, degrees.
    pub phase_x_deg: Real,
    /// Height of the mean surface at the origin, mm.
    pub height: Real,
    /// Tilt: rise per mm along x (dimensionless).
    pub slope_x: Real,
    /// Tilt: rise per mm along y (dimensionless).
    pub slope_y: Real,
}

impl Default for WaveParams {
    fn default() -> Self {
        WaveParams {
            span_x: 30000.0,
            span_y: 20000.0,
            amplitude: 1500.0,
            wavelength_x: 24000.0,
            wavelength_y: 36000.0,
            phase_x_deg: 0.0,
            height: 6000.0,
            slope_x: 0.05,
            slope_y: 0.0,
        }
    }
}

/// Validated wave. `u` = x, `v` = y (mm); `du × dv` points up.
#[derive(Debug, Clone, PartialEq)]
pub struct Wave {
    params: WaveParams,
    kx: Real,
    ky: Real,
    phase: Real,
}

impl Wave {
    /// Checks the parameters and builds the surface.
    pub fn new(params: WaveParams) -> Result<Wave, SurfaceError> {
        positive("wave", "span_x", params.span_x)?;
        positive("wave", "span_y", params.span_y)?;
        positive("wave", "wavelength_x", params.wavelength_x)?;
        positive("wave", "wavelength_y", params.wavelength_y)?;
        finite("wave", "amplitude", params.amplitude)?;
        finite("wave", "phase_x_deg", params.phase_x_deg)?;
        finite("wave", "height", params.height)?;
        finite("wave", "slope_x", params.slope_x)?;
        finite("wave", "slope_y", params.slope_y)?;
        Ok(Wave {
            kx: TAU / params.wavelength_x,
            ky: TAU / params.wavelength_y,
            phase: params.phase_x_deg.to_radians(),
            params,
        })
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &WaveParams {
        &self.params
    }

    fn trig(&self, u: Real, v: Real) -> (Real, Real, Real, Real) {
        let (sx, cx) = (self.kx * u + self.phase).sin_cos();
        let (sy, cy) = (self.ky * v).sin_cos();
        (sx, cx, sy, cy)
    }
}

impl ParametricSurface for Wave {
    fn domain(&self) -> ([Real; 2], [Real; 2]) {
        ([0.0, self.params.span_x], [0.0, self.params.span_y])
    }
    fn eval(&self, u: Real, v: Real) -> Vec3 {
        let (sx, _, _, cy) = self.trig(u, v);
        let p = &self.params;
        Vec3::new(
            u,
            v,
            p.height + p.amplitude * sx * cy + p.slope_x * u + p.slope_y * v,
        )
    }
    fn du(&self, u: Real, v: Real) -> Vec3 {
        let (_, cx, _, cy) = self.trig(u, v);
        Vec3::new(
            1.0,
            0.0,
            self.params.amplitude * self.kx * cx * cy + self.params.slope_x,
        )
    }
    fn dv(&self, u: Real, v: Real) -> Vec3 {
        let (sx, _, sy, _) = self.trig(u, v);
        Vec3::new(
            0.0,
            1.0,
            -self.params.amplitude * self.ky * sx * sy + self.params.slope_y,
        )
    }
    fn duu(&self, u: Real, v: Real) -> Vec3 {
        let (sx, _, _, cy) = self.trig(u, v);
        Vec3::new(
            0.0,
            0.0,
            -self.params.amplitude * self.kx * self.kx * sx * cy,
        )
    }
    fn duv(&self, u: Real, v: Real) -> Vec3 {
        let (_, cx, sy, _) = self.trig(u, v);
        Vec3::new(
            0.0,
            0.0,
            -self.params.amplitude * self.kx * self.ky * cx * sy,
        )
    }
    fn dvv(&self, u: Real, v: Real) -> Vec3 {
        let (sx, _, _, cy) = self.trig(u, v);
        Vec3::new(
            0.0,
            0.0,
            -self.params.amplitude * self.ky * self.ky * sx * cy,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        super::super::test_util::check_derivatives(
            &Wave::new(WaveParams::default()).unwrap(),
            1e-6,
        );
        let p = WaveParams {
            phase_x_deg: 33.0,
            slope_y: -0.02,
            ..Default::default()
        };
        super::super::test_util::check_derivatives(&Wave::new(p).unwrap(), 1e-6);
    }

    #[test]
    fn bad_parameters_are_errors() {
        assert!(matches!(
            Wave::new(WaveParams {
                wavelength_y: -5.0,
                ..Default::default()
            }),
            Err(SurfaceError::NonPositive {
                param: "wavelength_y",
                ..
            })
        ));
    }
}
