//! Curvature of any parametric surface through one API: principal curvatures and directions,
//! Gaussian and mean curvature, asymptotic directions, from the exact first and second
//! derivatives (built-ins and fitted design meshes alike).

use super::ParametricSurface;
use crate::math::{Real, Vec3};

/// Principal curvatures `k1 >= k2` and their directions in parameter space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrincipalFrame {
    /// Larger principal curvature (sign relative to `du × dv`), 1/mm.
    pub k1: Real,
    /// Smaller principal curvature, 1/mm.
    pub k2: Real,
    /// Parameter-space direction of `k1`, scaled to unit length on the surface.
    pub d1: [Real; 2],
    /// Parameter-space direction of `k2`, scaled to unit length on the surface.
    pub d2: [Real; 2],
    /// The tangents `∂u f` and `∂v f` the directions refer to.
    pub tangents: [Vec3; 2],
}

impl PrincipalFrame {
    /// `|k1 - k2| / (|k1| + |k2|)`: 0 at an umbilic (and on a plane), 1 where `k2 = -k1`.
    pub fn anisotropy(&self) -> Real {
        let s = self.k1.abs() + self.k2.abs();
        if s > 0.0 {
            (self.k1 - self.k2) / s
        } else {
            0.0
        }
    }
}

/// Principal curvatures and directions from the fundamental forms at `(u, v)`; `None` where the
/// parametrisation is singular.
pub fn principal_frame(s: &dyn ParametricSurface, u: Real, v: Real) -> Option<PrincipalFrame> {
    let [fu, fv, fuu, fuv, fvv] = s.derivatives(u, v);
    let n = fu.cross(&fv).try_normalize(1e-300)?;
    let (e, f, g) = (fu.norm_squared(), fu.dot(&fv), fv.norm_squared());
    let (l, m, nn) = (fuu.dot(&n), fuv.dot(&n), fvv.dot(&n));
    let det = e * g - f * f;
    if det.is_nan() || det <= 0.0 {
        return None;
    }
    // Shape operator I⁻¹ II.
    let a11 = (g * l - f * m) / det;
    let a12 = (g * m - f * nn) / det;
    let a21 = (e * m - f * l) / det;
    let a22 = (e * nn - f * m) / det;
    let h = 0.5 * (a11 + a22);
    let disc = (0.25 * (a11 - a22) * (a11 - a22) + a12 * a21)
        .max(0.0)
        .sqrt();
    let (k1, k2) = (h + disc, h - disc);
    // Eigenvector of k1: the better conditioned of the two rows of (A - k1 I).
    let c1 = [a12, k1 - a11];
    let c2 = [k1 - a22, a21];
    let w = if c1[0].hypot(c1[1]) >= c2[0].hypot(c2[1]) {
        c1
    } else {
        c2
    };
    let w = if w[0] == 0.0 && w[1] == 0.0 {
        [1.0, 0.0]
    } else {
        w
    };
    // The other direction is I-orthogonal to the first.
    let w2 = [-(f * w[0] + g * w[1]), e * w[0] + f * w[1]];
    let unit = |w: [Real; 2]| {
        let len = (fu * w[0] + fv * w[1]).norm();
        [w[0] / len, w[1] / len]
    };
    Some(PrincipalFrame {
        k1,
        k2,
        d1: unit(w),
        d2: unit(w2),
        tangents: [fu, fv],
    })
}

/// Curvature at one point. Signs are relative to the unit normal `du × dv`: a surface that
/// bends toward its normal has positive normal curvature there (a sphere with outward normals
/// has `k1 = k2 = mean = −1/R`, `gaussian = 1/R²`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Curvature {
    /// Surface point.
    pub point: Vec3,
    /// Unit normal `du × dv / |du × dv|`.
    pub normal: Vec3,
    /// Larger principal curvature, 1/mm.
    pub k1: Real,
    /// Smaller principal curvature, 1/mm.
    pub k2: Real,
    /// `k1 · k2`, 1/mm².
    pub gaussian: Real,
    /// `(k1 + k2) / 2`, 1/mm.
    pub mean: Real,
    /// Unit tangents of the principal directions of `k1` and `k2` (orthogonal; arbitrary
    /// where `k1 = k2`).
    pub principal: [Vec3; 2],
    /// Unit tangents of the two asymptotic directions (normal curvature zero), where the
    /// Gaussian curvature is negative; `None` elsewhere (on an elliptic point there are none,
    /// on a parabolic or flat point they are not two distinct lines).
    pub asymptotic: Option<[Vec3; 2]>,
    /// The same principal frame in parameter space, as the principal-line tracer uses it.
    pub frame: PrincipalFrame,
}

/// Curvature of `s` at `(u, v)`; `None` where the parametrisation is singular.
pub fn at(s: &dyn ParametricSurface, u: Real, v: Real) -> Option<Curvature> {
    let frame = principal_frame(s, u, v)?;
    let [fu, fv] = frame.tangents;
    let normal = fu.cross(&fv).normalize();
    let t = |w: [Real; 2]| (fu * w[0] + fv * w[1]).normalize();
    let (t1, t2) = (t(frame.d1), t(frame.d2));
    let (k1, k2) = (frame.k1, frame.k2);
    // Euler: k(θ) = k1 cos²θ + k2 sin²θ vanishes at tan²θ = −k1 / k2.
    let asymptotic = (k1 > 0.0 && k2 < 0.0).then(|| {
        let th = (-k1 / k2).sqrt().atan();
        let (sn, cs) = th.sin_cos();
        [cs * t1 + sn * t2, cs * t1 - sn * t2]
    });
    Some(Curvature {
        point: s.eval(u, v),
        normal,
        k1,
        k2,
        gaussian: k1 * k2,
        mean: 0.5 * (k1 + k2),
        principal: [t1, t2],
        asymptotic,
        frame,
    })
}

/// The two asymptotic directions at `(u, v)` in parameter space, each scaled to unit length on
/// the surface (`cos θ d1 ± sin θ d2` with `tan² θ = −k1 / k2`), where the Gaussian curvature is
/// negative; `None` elsewhere or where the parametrisation is singular.
pub fn asymptotic_parameter_directions(
    s: &dyn ParametricSurface,
    u: Real,
    v: Real,
) -> Option<[[Real; 2]; 2]> {
    let f = principal_frame(s, u, v)?;
    if !(f.k1 > 0.0 && f.k2 < 0.0) {
        return None;
    }
    let th = (-f.k1 / f.k2).sqrt().atan();
    let (sn, cs) = th.sin_cos();
    let d = |sign: Real| {
        [
            cs * f.d1[0] + sign * sn * f.d2[0],
            cs * f.d1[1] + sign * sn * f.d2[1],
        ]
    };
    Some([d(1.0), d(-1.0)])
}

/// A region of the parameter domain, as a box of grid cells, with what was found there.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Parameter box `([u0, u1], [v0, v1])`.
    pub u: [Real; 2],
    /// Parameter box along `v`.
    pub v: [Real; 2],
    /// Surface point at the box's sample of the largest Gaussian curvature.
    pub point: Vec3,
    /// Largest Gaussian curvature in the region, 1/mm².
    pub max_gaussian: Real,
    /// Grid samples in the region.
    pub samples: usize,
}

/// Gaussian curvature sampled on an `n × n` grid of the parameter domain (cell centres).
#[derive(Debug, Clone, PartialEq)]
pub struct CurvatureGrid {
    /// Samples per side.
    pub n: usize,
    /// Parameter domain.
    pub domain: ([Real; 2], [Real; 2]),
    /// Curvature per sample, row by row (`v` outer, `u` inner); `None` where singular.
    pub samples: Vec<Option<Curvature>>,
}

impl CurvatureGrid {
    /// Samples `s` on an `n × n` grid of cell centres (`n ≥ 2`).
    pub fn sample(s: &dyn ParametricSurface, n: usize) -> CurvatureGrid {
        let n = n.max(2);
        let domain = s.domain();
        let ([u0, u1], [v0, v1]) = domain;
        let mut samples = Vec::with_capacity(n * n);
        for j in 0..n {
            let v = v0 + (v1 - v0) * (j as Real + 0.5) / n as Real;
            for i in 0..n {
                let u = u0 + (u1 - u0) * (i as Real + 0.5) / n as Real;
                samples.push(at(s, u, v));
            }
        }
        CurvatureGrid { n, domain, samples }
    }

    /// Share of the samples with `K < 0`.
    pub fn negative_share(&self) -> Real {
        let neg = self
            .samples
            .iter()
            .filter(|c| c.is_some_and(|c| c.gaussian < 0.0))
            .count();
        neg as Real / self.samples.len().max(1) as Real
    }

    /// The connected regions (4-neighbour grid components) of samples for which `flag` holds,
    /// largest first.
    pub fn regions(&self, flag: impl Fn(&Curvature) -> bool) -> Vec<Region> {
        let n = self.n;
        let on: Vec<bool> = self
            .samples
            .iter()
            .map(|c| c.as_ref().is_some_and(&flag))
            .collect();
        let mut seen = vec![false; n * n];
        let ([u0, u1], [v0, v1]) = self.domain;
        let (du, dv) = ((u1 - u0) / n as Real, (v1 - v0) / n as Real);
        let mut out = Vec::new();
        for start in 0..n * n {
            if !on[start] || seen[start] {
                continue;
            }
            seen[start] = true;
            let mut stack = vec![start];
            let (mut imin, mut imax, mut jmin, mut jmax) = (n, 0, n, 0);
            let mut best = (Real::NEG_INFINITY, Vec3::zeros());
            let mut count = 0;
            while let Some(k) = stack.pop() {
                let (i, j) = (k % n, k / n);
                (imin, imax, jmin, jmax) = (imin.min(i), imax.max(i), jmin.min(j), jmax.max(j));
                count += 1;
                let c = self.samples[k].expect("flagged samples exist");
                if c.gaussian > best.0 {
                    best = (c.gaussian, c.point);
                }
                let mut visit = |i: usize, j: usize| {
                    let q = j * n + i;
                    if on[q] && !seen[q] {
                        seen[q] = true;
                        stack.push(q);
                    }
                };
                if i > 0 {
                    visit(i - 1, j);
                }
                if i + 1 < n {
                    visit(i + 1, j);
                }
                if j > 0 {
                    visit(i, j - 1);
                }
                if j + 1 < n {
                    visit(i, j + 1);
                }
            }
            out.push(Region {
                u: [u0 + imin as Real * du, u0 + (imax + 1) as Real * du],
                v: [v0 + jmin as Real * dv, v0 + (jmax + 1) as Real * dv],
                point: best.1,
                max_gaussian: best.0,
                samples: count,
            });
        }
        out.sort_by_key(|r| std::cmp::Reverse(r.samples));
        out
    }

    /// Regions where no straight line follows the surface within `tolerance_mm` over a length
    /// `length_mm`: `K > 0` and the smaller principal curvature magnitude above
    /// `8 · tolerance / length²` (the sagitta `κ L² / 8` of the flattest normal section).
    pub fn positive_regions(&self, tolerance_mm: Real, length_mm: Real) -> Vec<Region> {
        let limit = 8.0 * tolerance_mm / (length_mm * length_mm);
        self.regions(|c| c.gaussian > 0.0 && c.k1.abs().min(c.k2.abs()) > limit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surfaces::{Dome, DomeParams, Hypar, HyparParams, Torus, TorusParams};

    fn near(a: Real, b: Real, tol: Real) -> bool {
        (a - b).abs() <= tol * b.abs().max(Real::MIN_POSITIVE) || (a - b).abs() < 1e-18
    }

    /// `|sin|` of the angle between two lines.
    fn line_sin(a: Vec3, b: Vec3) -> Real {
        a.normalize().cross(&b.normalize()).norm()
    }

    #[test]
    fn sphere_is_umbilic_everywhere() {
        let r = 15000.0;
        let s = Dome::new(DomeParams {
            semi_axis_x: r,
            semi_axis_y: r,
            semi_axis_z: r,
            ..Default::default()
        })
        .unwrap();
        for &(u, v) in &[(0.3, 0.4), (1.0, 2.0), (0.9, 5.5)] {
            let c = at(&s, u, v).unwrap();
            assert!(
                near(c.k1, -1.0 / r, 1e-9) && near(c.k2, -1.0 / r, 1e-9),
                "{c:?}"
            );
            assert!(near(c.gaussian, 1.0 / (r * r), 1e-9));
            assert!(near(c.mean, -1.0 / r, 1e-9));
            assert!(c.asymptotic.is_none());
            assert!(c.normal.dot(&s.du(u, v)).abs() < 1e-9 * s.du(u, v).norm());
            assert!((c.principal[0].dot(&c.principal[1])).abs() < 1e-9);
        }
    }

    /// Circular cylinder of radius `r` about the z axis: `f = (r cos u, r sin u, v)`.
    struct Cylinder(Real);
    impl ParametricSurface for Cylinder {
        fn domain(&self) -> ([Real; 2], [Real; 2]) {
            ([0.0, 3.0], [0.0, 1000.0])
        }
        fn eval(&self, u: Real, v: Real) -> Vec3 {
            Vec3::new(self.0 * u.cos(), self.0 * u.sin(), v)
        }
        fn du(&self, u: Real, _: Real) -> Vec3 {
            Vec3::new(-self.0 * u.sin(), self.0 * u.cos(), 0.0)
        }
        fn dv(&self, _: Real, _: Real) -> Vec3 {
            Vec3::z()
        }
        fn duu(&self, u: Real, _: Real) -> Vec3 {
            Vec3::new(-self.0 * u.cos(), -self.0 * u.sin(), 0.0)
        }
        fn duv(&self, _: Real, _: Real) -> Vec3 {
            Vec3::zeros()
        }
        fn dvv(&self, _: Real, _: Real) -> Vec3 {
            Vec3::zeros()
        }
    }

    #[test]
    fn cylinder_is_parabolic() {
        let r = 2500.0;
        let s = Cylinder(r);
        for &u in &[0.2, 1.1, 2.7] {
            let c = at(&s, u, 300.0).unwrap();
            assert!(c.k1.abs() < 1e-15 && near(c.k2, -1.0 / r, 1e-12), "{c:?}");
            assert!(c.gaussian.abs() < 1e-18 && near(c.mean, -0.5 / r, 1e-12));
            // The straight direction is the axis, the curved one the circle.
            assert!(line_sin(c.principal[0], Vec3::z()) < 1e-12);
            assert!(line_sin(c.principal[1], s.du(u, 300.0)) < 1e-12);
            assert!(c.asymptotic.is_none());
        }
    }

    #[test]
    fn hypar_asymptotic_lines_are_its_straight_lines() {
        let p = HyparParams::default();
        let s = Hypar::new(p.clone()).unwrap();
        let c0 = 4.0 * p.rise / (p.span_x * p.span_y);
        for &(x, y) in &[(0.0, 0.0), (3000.0, -7000.0), (-11000.0, 11000.0)] {
            let c = at(&s, x, y).unwrap();
            let w = 1.0 + c0 * c0 * (x * x + y * y);
            assert!(near(c.gaussian, -c0 * c0 / (w * w), 1e-9), "{c:?}");
            assert!((c.mean - (-c0 * c0 * c0 * x * y / w.powf(1.5))).abs() < 1e-9 * c0);
            let [a, b] = c.asymptotic.expect("hyperbolic point");
            let (du, dv) = (s.du(x, y), s.dv(x, y));
            let fits = |t: Vec3| line_sin(t, du).min(line_sin(t, dv));
            assert!(fits(a) < 1e-9 && fits(b) < 1e-9, "{a:?} {b:?}");
            assert!(line_sin(a, b) > 0.1);
            // Principal directions bisect the rulings.
            assert!(c.principal[0].dot(&a).abs() - c.principal[0].dot(&b).abs() < 1e-9);
        }
    }

    #[test]
    fn torus_principal_lines_are_meridians_and_parallels() {
        let p = TorusParams::default();
        let s = Torus::new(p.clone()).unwrap();
        let (big, small) = (p.major_radius, p.minor_radius);
        for &v in &[0.1, 0.8, 1.6, 2.3] {
            let u = 0.2;
            let c = at(&s, u, v).unwrap();
            let parallel = -v.cos() / (big + small * v.cos());
            let tube = -1.0 / small;
            let (k1, k2) = (parallel.max(tube), parallel.min(tube));
            assert!(near(c.k1, k1, 1e-9) && near(c.k2, k2, 1e-9), "v {v}: {c:?}");
            assert!(near(
                c.gaussian,
                v.cos() / (small * (big + small * v.cos())),
                1e-9
            ));
            let along_parallel = if parallel >= tube { 0 } else { 1 };
            assert!(line_sin(c.principal[along_parallel], s.du(u, v)) < 1e-9);
            assert!(line_sin(c.principal[1 - along_parallel], s.dv(u, v)) < 1e-9);
            assert_eq!(c.asymptotic.is_some(), c.gaussian < 0.0);
            if let Some([a, b]) = c.asymptotic {
                // Normal curvature along an asymptotic direction is zero (Euler).
                for t in [a, b] {
                    let ct = t.dot(&c.principal[0]);
                    let kn = c.k1 * ct * ct + c.k2 * (1.0 - ct * ct);
                    assert!(kn.abs() < 1e-12, "{kn}");
                }
            }
        }
    }
    #[test]
    fn hypar_asymptotic_directions_are_its_rulings_and_it_has_no_positive_region() {
        let s = Hypar::new(HyparParams::default()).unwrap();
        let [a, b] = asymptotic_parameter_directions(&s, 3000.0, -2000.0).unwrap();
        // Parameter lines u = const and v = const, in some order.
        let axis = |d: [Real; 2]| d[0].abs().min(d[1].abs()) / d[0].hypot(d[1]);
        assert!(axis(a) < 1e-12 && axis(b) < 1e-12, "{a:?} {b:?}");
        let grid = CurvatureGrid::sample(&s, 12);
        assert_eq!(grid.negative_share(), 1.0);
        assert!(grid.positive_regions(1.0, 1000.0).is_empty());
    }

    #[test]
    fn sphere_is_one_positive_region() {
        let s = Dome::new(DomeParams::default()).unwrap();
        assert!(asymptotic_parameter_directions(&s, 0.3, 0.4).is_none());
        let grid = CurvatureGrid::sample(&s, 10);
        let r = grid.positive_regions(1.0, 1000.0);
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].samples, 100);
        assert!(r[0].max_gaussian > 0.0);
    }
}
