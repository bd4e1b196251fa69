//! Initial D-strip models: (a) planar sections of a parametric design surface by parallel
//! planes, corresponding points matched along the surface's second parameter lines; (b) the
//! rows of a quad grid mesh (a PQ mesh is a discrete D-strip model, the paper's Figure 11).

use super::{CurvePlane, MIN_CONTROL_POINTS, StripModel};
use crate::math::{Real, Vec3};
use crate::mesh::PolyMesh;
use crate::surfaces::ParametricSurface;
use crate::surfaces::bspline::UniformCubic;

/// Points per section at which the section is sampled before it is fitted.
const SECTION_SAMPLES_PER_CONTROL: usize = 4;

/// Least-squares uniform cubic B-spline with `control` control points through the points
/// `pts` at parameters `ts` (in `[0, 1]`), with a small second-difference term that keeps the
/// end control points determined.
pub fn fit_curve(pts: &[Vec3], ts: &[Real], control: usize) -> Vec<Vec3> {
    fit_curve_over(pts, ts, control, [0.0, 1.0])
}

/// [`fit_curve`] over the parameters `range` only (the points `pts` lie in it): the control
/// points shaping the curve there are fitted, the others are copies of the nearest fitted one.
pub fn fit_curve_over(pts: &[Vec3], ts: &[Real], control: usize, range: [Real; 2]) -> Vec<Vec3> {
    let n = control.max(MIN_CONTROL_POINTS);
    let basis = UniformCubic::new(0.0, 1.0, n - 3);
    let active = super::controls_over(n, range);
    let (lo, hi) = (active.start, active.end);
    let m = hi - lo;
    let mut a = nalgebra::DMatrix::<Real>::zeros(m, m);
    let mut rhs = nalgebra::DMatrix::<Real>::zeros(m, 3);
    for (p, &t) in pts.iter().zip(ts) {
        let (first, w) = basis.eval(t);
        let at = |k: usize| (first + k).checked_sub(lo).filter(|&x| x < m);
        for k in 0..4 {
            let Some(x) = at(k) else { continue };
            for l in 0..4 {
                if let Some(y) = at(l) {
                    a[(x, y)] += w[0][k] * w[0][l];
                }
            }
            for c in 0..3 {
                rhs[(x, c)] += w[0][k] * p[c];
            }
        }
    }
    // Over a part of the range, the end spans hold few points and a control point there
    // weighs little on them: a firmer second difference keeps it from chasing their noise.
    let firm = if m == n { 1e-9 } else { 1e-2 };
    let lambda = firm * pts.len() as Real / m as Real;
    for j in 1..m - 1 {
        let idx = [j - 1, j, j + 1];
        let coef = [1.0, -2.0, 1.0];
        for x in 0..3 {
            for y in 0..3 {
                a[(idx[x], idx[y])] += lambda * coef[x] * coef[y];
            }
        }
    }
    let solved = a
        .cholesky()
        .map(|c| c.solve(&rhs))
        .unwrap_or_else(|| nalgebra::DMatrix::zeros(m, 3));
    (0..n)
        .map(|j| {
            let r = j.clamp(lo, hi - 1) - lo;
            Vec3::new(solved[(r, 0)], solved[(r, 1)], solved[(r, 2)])
        })
        .collect()
}

/// Most strips of a D-strip model at its finest level. Each strip is unrolled, certified,
/// split into pieces, nested and drawn (a quarter to half a second per strip measured on two
/// cores: 118 strips of a 18 m tower took 35 s of figures and 32 s of outputs), so this is
/// already a quarter of an hour; the ruled models have the same limit.
pub const MAX_DSTRIP_STRIPS: usize = 2000;

/// Most strip spans (strips times curve spans, the strip model's faces) at the finest level:
/// every span couples eight control points on two curves in the solve.
pub const MAX_STRIP_SPANS: usize = 100_000;

/// Strips and strip spans at the finest level of a `levels`-level model that starts with
/// `curves` curves of `control` control points: each level doubles the strips and the spans
/// of every curve.
pub fn finest_strip_size(curves: Real, control: usize, levels: usize) -> (Real, Real) {
    let scale = (2.0 as Real).powi(levels.saturating_sub(1) as i32);
    let strips = (curves - 1.0).max(0.0) * scale;
    (
        strips,
        strips * control.saturating_sub(3).max(1) as Real * scale,
    )
}

/// Most curves a `levels`-level model of `control` control points per curve may start with
/// ([`MAX_DSTRIP_STRIPS`] and [`MAX_STRIP_SPANS`] at the finest level).
pub fn max_start_curves(control: usize, levels: usize) -> usize {
    let (strips, spans) = finest_strip_size(2.0, control, levels);
    let most = (MAX_DSTRIP_STRIPS as Real / strips).min(MAX_STRIP_SPANS as Real / spans);
    most.floor() as usize + 1
}

/// Refuses a start of `curves` curves whose finest level would exceed [`MAX_DSTRIP_STRIPS`]
/// or [`MAX_STRIP_SPANS`]; `what` names the key that sets the count, `advice` what to give
/// instead.
pub fn check_strip_size(
    curves: Real,
    control: usize,
    levels: usize,
    what: &str,
    advice: &str,
) -> Result<(), StripInitError> {
    let (strips, spans) = finest_strip_size(curves, control, levels);
    let count = |x: Real| {
        if x < 1e12 {
            format!("{x:.0}")
        } else {
            format!("{x:.2e}")
        }
    };
    let over = if strips > MAX_DSTRIP_STRIPS as Real {
        format!(
            "{} strips, more than the limit of {MAX_DSTRIP_STRIPS}",
            count(strips)
        )
    } else if spans > MAX_STRIP_SPANS as Real {
        format!(
            "{} strip spans, more than the limit of {MAX_STRIP_SPANS}",
            count(spans)
        )
    } else {
        return Ok(());
    };
    Err(StripInitError::Size(format!(
        "{what}: {} curves of {control} control points over {levels} level(s) make {over} at \
         the finest level; {advice}, or fewer model.levels or model.dstrip.control_points",
        count(curves),
    )))
}

/// The heights of section planes at most `spacing` apart from `lo` to `hi`, both ends
/// included (pulled in by [`END_SECTION_INSET`] of the extent, so a plane through the
/// surface's lowest or highest boundary still crosses it) and evenly spaced between: the
/// strips span the surface's whole extent along the direction, so no band is left bare at
/// either end. Refused, naming `model.dstrip.spacing`, when they are more than a
/// `levels`-level model of `control` control points may start with (counted before any is
/// made: a tiny spacing asks for astronomically many).
pub fn section_heights(
    lo: Real,
    hi: Real,
    spacing: Real,
    control: usize,
    levels: usize,
) -> Result<Vec<Real>, StripInitError> {
    let extent = hi - lo;
    let strips = (extent / spacing * (1.0 - 1e-9)).ceil().max(1.0);
    if strips.is_nan() || extent.is_nan() || extent <= 0.0 {
        return Err(StripInitError::Size(format!(
            "model.dstrip.spacing: the surface has no extent along model.dstrip.direction \
             ({extent:.0} mm) to lay sections across; give another direction"
        )));
    }
    let count = strips + 1.0;
    let most = max_start_curves(control, levels);
    let advice = if most >= 2 {
        format!(
            "give model.dstrip.spacing of at least {} mm",
            crate::model::three_digits_up(1.01 * extent / (most - 1).max(1) as Real)
        )
    } else {
        "no spacing makes it fit".to_string()
    };
    check_strip_size(count, control, levels, "model.dstrip.spacing", &advice)?;
    let strips = strips as usize;
    let inset = END_SECTION_INSET * extent;
    let (a, b) = (lo + inset, hi - inset);
    Ok((0..=strips)
        .map(|k| a + (b - a) * k as Real / strips as Real)
        .collect())
}

/// How far the first and last section planes are pulled in from the surface's extreme
/// points, as a share of the extent: a plane exactly through a level boundary meets it only
/// up to rounding.
pub const END_SECTION_INSET: Real = 1e-7;

/// The heights of the sections before [`section_heights`] reached the boundary: `spacing`
/// apart, inset by half of what is left over at both ends. A design surface whose lowest or
/// highest point is a single point (not a level boundary) has no section there; the route
/// falls back to these.
pub fn inset_section_heights(lo: Real, hi: Real, spacing: Real) -> Vec<Real> {
    let extent = hi - lo;
    let count = (extent / spacing).floor().max(2.0) as usize;
    let step = (extent / (count - 1) as Real).min(spacing);
    let inset = 0.5 * (extent - (count - 1) as Real * step);
    (0..count).map(|k| lo + inset + k as Real * step).collect()
}

/// Why an initial strip model could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StripInitError {
    /// A plane misses the surface along some parameter line.
    #[error(
        "the section plane at height {height:.1} mm misses the surface along a parameter line (at {u:.4} of the range across them); give heights inside the surface's range"
    )]
    PlaneMisses {
        /// Height of the plane.
        height: Real,
        /// The parameter line it misses.
        u: Real,
    },
    /// Too few curves or control points.
    #[error("{0}")]
    Size(String),
    /// The quads of a given mesh cannot be labelled as a grid of rows (names the face or
    /// vertex).
    #[error("{0}")]
    Grid(String),
}

/// Sections of `surface` by the planes `direction · x = h` for every `h` in `heights`
/// (ascending), each fitted with `control` control points; point `u` of one section and of
/// the next lie on the same parameter line `u = const`, which on a surface of revolution
/// sectioned across its axis is a meridian, the conjugate direction of the sections; where
/// the planes cannot cross every `u` line (they run along them, as a dome's parallels do),
/// the roles of `u` and `v` swap. Returns the model and, per curve, the plane it lies in.
pub fn from_sections(
    surface: &dyn ParametricSurface,
    direction: Vec3,
    heights: &[Real],
    control: usize,
) -> Result<(StripModel, Vec<CurvePlane>), StripInitError> {
    from_sections_within(surface, None, direction, heights, control)
}

/// [`from_sections`] on the part of the parameter domain where `covers` holds (a surface
/// fitted to a design mesh reaches past the mesh): each section is the longest run of
/// parameter lines whose crossing lies over the mesh, its ends at `u = 0` and `u = 1`.
/// Without `covers`, a plane must cross every parameter line.
pub fn from_sections_within(
    surface: &dyn ParametricSurface,
    covers: Option<&dyn Fn(Real, Real) -> bool>,
    direction: Vec3,
    heights: &[Real],
    control: usize,
) -> Result<(StripModel, Vec<CurvePlane>), StripInitError> {
    if heights.len() < 2 || control < MIN_CONTROL_POINTS {
        return Err(StripInitError::Size(format!(
            "a strip model needs at least 2 sections and {MIN_CONTROL_POINTS} control points per curve"
        )));
    }
    let normal = direction.normalize();
    // Sections across the first parameter's lines, else across the second's (a dome's
    // horizontal sections are its parallels, `u = const`, so they are matched along the
    // meridians `v = const`).
    sections_along(surface, covers, normal, heights, control, false).or_else(|first| {
        sections_along(surface, covers, normal, heights, control, true).map_err(|_| first)
    })
}

/// [`from_sections_within`] with the roles of the parameters swapped when `swap` holds: the
/// crossing is searched along the first parameter, corresponding points share the second.
fn sections_along(
    surface: &dyn ParametricSurface,
    covers: Option<&dyn Fn(Real, Real) -> bool>,
    normal: Vec3,
    heights: &[Real],
    control: usize,
    swap: bool,
) -> Result<(StripModel, Vec<CurvePlane>), StripInitError> {
    let (mut du, mut dv) = surface.domain();
    if swap {
        std::mem::swap(&mut du, &mut dv);
    }
    let ([u0, u1], [v0, v1]) = (du, dv);
    let at = |u: Real, v: Real| if swap { (v, u) } else { (u, v) };
    let m = SECTION_SAMPLES_PER_CONTROL * control;
    let ts: Vec<Real> = (0..=m).map(|s| s as Real / m as Real).collect();
    let mut curves = Vec::new();
    let mut planes = Vec::new();
    for (i, &h) in heights.iter().enumerate() {
        // Per parameter line: the crossing, if it lies on the surface (over the mesh).
        let mut found: Vec<Option<Vec3>> = Vec::with_capacity(ts.len());
        for &t in &ts {
            let u = u0 + t * (u1 - u0);
            let f = |v: Real| {
                let (a, b) = at(u, v);
                normal.dot(&surface.eval(a, b)) - h
            };
            let hit = root_along(&f, v0, v1).map(|v| at(u, v));
            match (hit, covers) {
                (None, None) => return Err(StripInitError::PlaneMisses { height: h, u: t }),
                (Some((a, b)), Some(c)) if !c(a, b) => found.push(None),
                (hit, _) => found.push(hit.map(|(a, b)| surface.eval(a, b))),
            }
        }
        // The longest run of crossings.
        let (mut best, mut start) = ((0, 0), 0);
        for k in 0..=found.len() {
            if k == found.len() || found[k].is_none() {
                if k - start > best.1 - best.0 {
                    best = (start, k);
                }
                start = k + 1;
            }
        }
        if best.1 - best.0 < 2 {
            let at = found.iter().position(Option::is_none).unwrap_or(0);
            return Err(StripInitError::PlaneMisses {
                height: h,
                u: ts[at],
            });
        }
        let pts: Vec<Vec3> = found[best.0..best.1].iter().flatten().copied().collect();
        let (ta, tb) = (ts[best.0], ts[best.1 - 1]);
        let local: Vec<Real> = ts[best.0..best.1]
            .iter()
            .map(|t| (t - ta) / (tb - ta))
            .collect();
        curves.push(fit_curve(&pts, &local, control));
        planes.push(CurvePlane {
            curve: i,
            normal,
            offset: h,
        });
    }
    Ok((StripModel::full(curves), planes))
}

/// A root of `f` on `[a, b]`: the first sign change on a fine scan, refined by bisection.
fn root_along(f: &dyn Fn(Real) -> Real, a: Real, b: Real) -> Option<Real> {
    const SCAN: usize = 256;
    let mut x0 = a;
    let mut f0 = f(a);
    for k in 1..=SCAN {
        let x1 = a + (b - a) * k as Real / SCAN as Real;
        let f1 = f(x1);
        if f0 == 0.0 {
            return Some(x0);
        }
        if f0 * f1 <= 0.0 {
            let (mut lo, mut hi, mut flo) = (x0, x1, f0);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                let fm = f(mid);
                if (fm <= 0.0) == (flo <= 0.0) {
                    lo = mid;
                    flo = fm;
                } else {
                    hi = mid;
                }
            }
            return Some(0.5 * (lo + hi));
        }
        x0 = x1;
        f0 = f1;
    }
    None
}

/// The vertex rows of a grid mesh (`mesh.grid`), each fitted with `control` control points;
/// vertex `c` of every row sits at the same parameter `c / cols`, so the mesh's columns become
/// the rulings of the initial strips.
pub fn from_grid_rows(mesh: &PolyMesh, control: usize) -> Result<StripModel, StripInitError> {
    let Some(g) = mesh.grid else {
        return Err(StripInitError::Size(
            "the quad mesh has no grid structure (rows and columns), so its rows cannot start strips".into(),
        ));
    };
    if g.rows < 1 || g.cols < 1 || mesh.vertices.len() != (g.rows + 1) * (g.cols + 1) {
        return Err(StripInitError::Size("the grid mesh has no rows".into()));
    }
    let ts: Vec<Real> = (0..=g.cols).map(|c| c as Real / g.cols as Real).collect();
    let curves = (0..=g.rows)
        .map(|r| {
            let row = &mesh.vertices[r * (g.cols + 1)..(r + 1) * (g.cols + 1)];
            fit_curve(row, &ts, control.max(MIN_CONTROL_POINTS))
        })
        .collect();
    Ok(StripModel::full(curves))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The section spacing advised for a model too large passes the same check when given,
    /// and the sections reach both ends of the surface.
    #[test]
    fn section_spacing_advice_passes_when_given() {
        for (control, levels) in [(16, 2), (4, 2), (4096, 1), (12, 3)] {
            let e = section_heights(0.0, 18_000.0, 10.0, control, levels)
                .unwrap_err()
                .to_string();
            let advised: Real = e
                .split("at least ")
                .nth(1)
                .and_then(|t| t.split(' ').next())
                .and_then(|t| t.parse().ok())
                .unwrap_or_else(|| panic!("{e}"));
            let h = section_heights(0.0, 18_000.0, advised, control, levels).unwrap();
            assert!(h.len() >= 2, "{e}");
        }
        // A spacing wider than the surface is one strip over all of it; the ends are the
        // surface's own extremes, the sections between evenly spaced at most `spacing` apart.
        let h = section_heights(0.0, 18_000.0, 1e6, 16, 2).unwrap();
        assert_eq!(h.len(), 2);
        let h = section_heights(0.0, 18_000.0, 4000.0, 16, 2).unwrap();
        assert_eq!(h.len(), 6, "{h:?}");
        assert!(h[0].abs() < 0.01 && (h[5] - 18_000.0).abs() < 0.01, "{h:?}");
        assert!(
            h.windows(2).all(|w| (w[1] - w[0] - 3600.0).abs() < 0.01),
            "{h:?}"
        );
        // Astronomically many sections are counted, not made.
        assert!(section_heights(0.0, 18_000.0, 1e-300, 16, 2).is_err());
    }
    use crate::surfaces::dome::{Dome, DomeParams};

    /// A dome's horizontal sections are its parallels (`u = const`): they are matched along
    /// the meridians instead, and every section point lies in its plane and on the dome.
    #[test]
    fn horizontal_sections_of_a_dome_are_matched_along_its_meridians() {
        let dome = Dome::new(DomeParams::default()).unwrap();
        let z = |u: Real| dome.eval(u, 0.0).z;
        let ([u0, u1], _) = dome.domain();
        let heights: Vec<Real> = (1..4)
            .map(|k| z(u1) + (z(u0) - z(u1)) * k as Real / 4.0)
            .collect();
        let (model, planes) = from_sections(&dome, Vec3::z(), &heights, 12).unwrap();
        assert_eq!(model.curves.len(), 3);
        for (i, plane) in planes.iter().enumerate() {
            for u in [0.0, 0.3, 0.7, 1.0] {
                let p = model.eval(i, u).0;
                assert!(
                    (p.z - plane.offset).abs() < 1e-3 * heights[0].abs().max(1.0),
                    "{p}"
                );
            }
        }
        // The ends of every section lie on the first and last meridian.
        let ([_, _], [v0, _]) = dome.domain();
        let start = model.eval(0, 0.0).0;
        let meridian = Vec3::new(v0.cos(), v0.sin(), 0.0);
        assert!(
            start.cross(&meridian).z.abs() < 1e-3 * start.norm(),
            "{start}"
        );
    }
}
