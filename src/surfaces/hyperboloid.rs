//! Built-in surface: a hyperboloid of one sheet about the z axis, doubly ruled (its two
//! families of asymptotic curves are straight lines).

use super::{ParametricSurface, SurfaceError, finite, positive};
use crate::math::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// `[surface.hyperboloid]`: `(x² + y²) / a² − (z − height)² / c² = 1` with `a = waist_radius`,
/// between `z_min` and `z_min + z_span`, over an azimuth range. Its rulings rise by `c / a` per
/// unit of horizontal run. Parameters: `u` the azimuth (radians), `v = z` (mm); `du × dv`
/// points outward.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct HyperboloidParams {
    /// Radius of the waist circle, mm.
    pub waist_radius: Real,
    /// `c`: the radius grows as `a √(1 + (z − height)² / c²)`, mm.
    pub c: Real,
    /// Height of the waist, mm.
    pub height: Real,
    /// Lowest z, mm.
    pub z_min: Real,
    /// Height of the patch above `z_min`, mm.
    pub z_span: Real,
    /// Start of the azimuth range, degrees from the x axis.
    pub azimuth_min_deg: Real,
    /// End of the azimuth range, degrees.
    pub azimuth_max_deg: Real,
}

impl Default for HyperboloidParams {
    fn default() -> Self {
        HyperboloidParams {
            waist_radius: 6000.0,
            c: 9000.0,
            height: 6000.0,
            z_min: 0.0,
            z_span: 12000.0,
            azimuth_min_deg: 0.0,
            azimuth_max_deg: 90.0,
        }
    }
}

/// Validated hyperboloid of one sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct Hyperboloid {
    params: HyperboloidParams,
}

impl Hyperboloid {
    /// Checks the parameters and builds the surface.
    pub fn new(params: HyperboloidParams) -> Result<Hyperboloid, SurfaceError> {
        let p = &params;
        positive("hyperboloid", "waist_radius", p.waist_radius)?;
        positive("hyperboloid", "c", p.c)?;
        finite("hyperboloid", "height", p.height)?;
        finite("hyperboloid", "z_min", p.z_min)?;
        positive("hyperboloid", "z_span", p.z_span)?;
        super::angle_range(
            "hyperboloid",
            ("azimuth_min_deg", "azimuth_max_deg"),
            (p.azimuth_min_deg, p.azimuth_max_deg),
            (-720.0, 720.0),
        )?;
        Ok(Hyperboloid { params })
    }

    /// `(r, r', r'')` at height `z`.
    fn radius(&self, z: Real) -> (Real, Real, Real) {
        let (a, c) = (self.params.waist_radius, self.params.c);
        let t = z - self.params.height;
        let r = a * (1.0 + t * t / (c * c)).sqrt();
        let r1 = a * a * t / (c * c * r);
        let r2 = a * a / (c * c * r) * (1.0 - t * r1 / r);
        (r, r1, r2)
    }
}

impl ParametricSurface for Hyperboloid {
    fn domain(&self) -> ([Real; 2], [Real; 2]) {
        let p = &self.params;
        (
            [
                p.azimuth_min_deg.to_radians(),
                p.azimuth_max_deg.to_radians(),
            ],
            [p.z_min, p.z_min + p.z_span],
        )
    }
    fn eval(&self, u: Real, v: Real) -> Vec3 {
        let (r, _, _) = self.radius(v);
        Vec3::new(r * u.cos(), r * u.sin(), v)
    }
    fn du(&self, u: Real, v: Real) -> Vec3 {
        let (r, _, _) = self.radius(v);
        Vec3::new(-r * u.sin(), r * u.cos(), 0.0)
    }
    fn dv(&self, u: Real, v: Real) -> Vec3 {
        let (_, r1, _) = self.radius(v);
        Vec3::new(r1 * u.cos(), r1 * u.sin(), 1.0)
    }
    fn duu(&self, u: Real, v: Real) -> Vec3 {
        let (r, _, _) = self.radius(v);
        Vec3::new(-r * u.cos(), -r * u.sin(), 0.0)
    }
    fn duv(&self, u: Real, v: Real) -> Vec3 {
        let (_, r1, _) = self.radius(v);
        Vec3::new(-r1 * u.sin(), r1 * u.cos(), 0.0)
    }
    fn dvv(&self, u: Real, v: Real) -> Vec3 {
        let (_, _, r2) = self.radius(v);
        Vec3::new(r2 * u.cos(), r2 * u.sin(), 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        super::super::test_util::check_derivatives(
            &Hyperboloid::new(HyperboloidParams::default()).unwrap(),
            1e-6,
        );
    }

    #[test]
    fn points_lie_on_the_quadric() {
        let p = HyperboloidParams::default();
        let h = Hyperboloid::new(p.clone()).unwrap();
        for (u, v) in [(0.1, 0.0), (1.2, 7000.0), (0.7, 12000.0)] {
            let q = h.eval(u, v);
            let t = q.z - p.height;
            let f =
                (q.x * q.x + q.y * q.y) / (p.waist_radius * p.waist_radius) - t * t / (p.c * p.c);
            assert!((f - 1.0).abs() < 1e-12, "{f}");
        }
    }
}
