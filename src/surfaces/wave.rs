//! Freeform wave canopy: a smooth height field with alternating domes and saddles.

use super::{ParametricSurface, SurfaceError, finite, positive};
use crate::math::{Real, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// How the two waves combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum WaveForm {
    /// `sin(x wave) · cos(y wave)`: domes and saddles alternate in a checkerboard; the x/y
    /// lines are not conjugate, so a PQ mesh has to follow the principal lines.
    #[default]
    Product,
    /// `sin(x wave) + cos(y wave)`: a translational surface, one profile swept along the
    /// other. Its x/y lines are a conjugate network: the quads of a parameter grid are
    /// exact parallelograms, so planar before any optimisation.
    Translational,
}

/// `[surface.wave]`: `z = height + amplitude · w(x, y) + slope_x · x + slope_y · y` over
/// `0 <= x <= span_x`, `0 <= y <= span_y`, with `a = 2π x / wavelength_x + phase_x`,
/// `b = 2π y / wavelength_y` and `w = sin a · cos b` (`form = "product"`) or
/// `w = sin a + cos b` (`form = "translational"`).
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
    /// Product or sum of the two waves.
    pub form: WaveForm,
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
            form: WaveForm::Product,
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

/// The x and y profiles and their first and second derivatives (per unit amplitude).
struct Profiles {
    x: [Real; 3],
    y: [Real; 3],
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

    /// `sin a` and `cos b` with their derivatives in x and y.
    fn profiles(&self, u: Real, v: Real) -> Profiles {
        let (sx, cx) = (self.kx * u + self.phase).sin_cos();
        let (sy, cy) = (self.ky * v).sin_cos();
        Profiles {
            x: [sx, self.kx * cx, -self.kx * self.kx * sx],
            y: [cy, -self.ky * sy, -self.ky * self.ky * cy],
        }
    }

    /// Height of the wave term (amplitude included) differentiated `i` times in x and `j`
    /// times in y.
    fn w(&self, u: Real, v: Real, i: usize, j: usize) -> Real {
        self.w_of(&self.profiles(u, v), i, j)
    }

    /// [`w`](Self::w) from profiles already evaluated.
    fn w_of(&self, profiles: &Profiles, i: usize, j: usize) -> Real {
        let Profiles { x, y } = profiles;
        let a = self.params.amplitude;
        match self.params.form {
            WaveForm::Product => a * x[i] * y[j],
            WaveForm::Translational => match (i, j) {
                (_, 0) => a * (x[i] + if i == 0 { y[0] } else { 0.0 }),
                (0, _) => a * y[j],
                _ => 0.0,
            },
        }
    }
}

impl ParametricSurface for Wave {
    fn domain(&self) -> ([Real; 2], [Real; 2]) {
        ([0.0, self.params.span_x], [0.0, self.params.span_y])
    }
    fn eval(&self, u: Real, v: Real) -> Vec3 {
        let p = &self.params;
        Vec3::new(
            u,
            v,
            p.height + self.w(u, v, 0, 0) + p.slope_x * u + p.slope_y * v,
        )
    }
    fn du(&self, u: Real, v: Real) -> Vec3 {
        Vec3::new(1.0, 0.0, self.w(u, v, 1, 0) + self.params.slope_x)
    }
    fn dv(&self, u: Real, v: Real) -> Vec3 {
        Vec3::new(0.0, 1.0, self.w(u, v, 0, 1) + self.params.slope_y)
    }
    fn duu(&self, u: Real, v: Real) -> Vec3 {
        Vec3::new(0.0, 0.0, self.w(u, v, 2, 0))
    }
    fn duv(&self, u: Real, v: Real) -> Vec3 {
        Vec3::new(0.0, 0.0, self.w(u, v, 1, 1))
    }
    fn dvv(&self, u: Real, v: Real) -> Vec3 {
        Vec3::new(0.0, 0.0, self.w(u, v, 0, 2))
    }
    /// One evaluation of the two profiles for all five derivatives.
    fn derivatives(&self, u: Real, v: Real) -> [Vec3; 5] {
        let pr = self.profiles(u, v);
        let w = |i, j| self.w_of(&pr, i, j);
        [
            Vec3::new(1.0, 0.0, w(1, 0) + self.params.slope_x),
            Vec3::new(0.0, 1.0, w(0, 1) + self.params.slope_y),
            Vec3::new(0.0, 0.0, w(2, 0)),
            Vec3::new(0.0, 0.0, w(1, 1)),
            Vec3::new(0.0, 0.0, w(0, 2)),
        ]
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
        super::super::test_util::check_derivatives(&Wave::new(p.clone()).unwrap(), 1e-6);
        let p = WaveParams {
            form: WaveForm::Translational,
            ..p
        };
        super::super::test_util::check_derivatives(&Wave::new(p).unwrap(), 1e-6);
    }

    #[test]
    fn derivatives_at_once_match_one_by_one() {
        for form in [WaveForm::Product, WaveForm::Translational] {
            let s = Wave::new(WaveParams {
                form,
                phase_x_deg: 17.0,
                ..Default::default()
            })
            .unwrap();
            for (u, v) in [(0.0, 0.0), (3100.0, 17250.0), (-4000.0, 26000.0)] {
                let one = [
                    s.du(u, v),
                    s.dv(u, v),
                    s.duu(u, v),
                    s.duv(u, v),
                    s.dvv(u, v),
                ];
                assert_eq!(s.derivatives(u, v), one, "{form:?} at ({u}, {v})");
            }
        }
    }

    /// Known answer: the parameter grid of a translational surface `a(x) + b(y)` has
    /// parallelogram quads, planar to rounding, while the product wave's grid is not.
    #[test]
    fn translational_parameter_grid_is_planar() {
        let planarity = |form| {
            let s = Wave::new(WaveParams {
                form,
                ..Default::default()
            })
            .unwrap();
            let (n, m) = (30, 20);
            let vertices: Vec<Vec3> = (0..=m)
                .flat_map(|j| (0..=n).map(move |i| (i, j)))
                .map(|(i, j)| s.eval(1000.0 * i as Real, 1000.0 * j as Real))
                .collect();
            let faces = (0..m)
                .flat_map(|j| (0..n).map(move |i| (i, j)))
                .map(|(i, j)| {
                    let k = j * (n + 1) + i;
                    vec![k, k + 1, k + n + 2, k + n + 1]
                })
                .collect();
            let mesh = crate::mesh::PolyMesh {
                vertices,
                faces,
                grid: None,
            };
            crate::quality::planarity(&mesh)
                .into_iter()
                .fold(0.0, Real::max)
        };
        assert!(planarity(WaveForm::Translational) < 1e-12);
        assert!(planarity(WaveForm::Product) > 1e-3);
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
