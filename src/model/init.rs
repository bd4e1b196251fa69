//! Initial meshes from a parametrisation: the parameter-line grid.

use super::{InitError, MAX_LAYOUT_FACES, check_panel_layout, finest_faces};
use crate::math::{Real, Vec3};
use crate::mesh::{Grid, PolyMesh};
use crate::surfaces::ParametricSurface;

/// Samples along a parameter line when measuring its length.
const LENGTH_SAMPLES: usize = 256;
/// Parameter lines measured per direction.
const LINES_MEASURED: usize = 9;
/// Most levels of a coarse-to-fine layout (`model.levels`); more would only overflow counts.
pub const MAX_LEVELS: usize = 6;

/// Quad grid of `rows × cols` faces along the parameter lines: column `c` runs along `u`, row
/// `r` along `v`, so face normals agree with `du × dv`. Zero counts are raised to 1.
pub fn param_grid(surface: &dyn ParametricSurface, rows: usize, cols: usize) -> PolyMesh {
    let (rows, cols) = (rows.max(1), cols.max(1));
    let ([u0, u1], [v0, v1]) = surface.domain();
    PolyMesh::from_grid(rows, cols, |r, c| {
        let v = v0 + (v1 - v0) * r as Real / rows as Real;
        let u = u0 + (u1 - u0) * c as Real / cols as Real;
        surface.eval(u, v)
    })
}

/// Faces of a row-major grid as documented on [`Grid`].
pub(crate) fn grid_faces(rows: usize, cols: usize) -> Vec<Vec<usize>> {
    Grid { rows, cols }.faces()
}

/// Grid size `(rows, cols)` whose edges are at most about `panel_size` long: the longest of
/// several measured `u` lines sets `cols`, the longest `v` line sets `rows` (panel size is a
/// stock limit, so the largest panel decides). Refuses grids over
/// [`MAX_LAYOUT_FACES`](super::MAX_LAYOUT_FACES), naming `model.panel_size`.
pub fn grid_size_for_panel(
    surface: &dyn ParametricSurface,
    panel_size: Real,
) -> Result<(usize, usize), InitError> {
    let (rows, cols) = grid_size_unchecked(surface, panel_size)?;
    let lengths = line_lengths(surface);
    check_panel_layout(panel_size, &|p| {
        let (r, c) = counts(lengths, p);
        r * c
    })?;
    Ok((rows as usize, cols as usize))
}

/// Rows and columns (as reals: they may be astronomically large) of a grid spaced by
/// `panel_size`.
fn grid_size_unchecked(
    surface: &dyn ParametricSurface,
    panel_size: Real,
) -> Result<(Real, Real), InitError> {
    if !(panel_size.is_finite() && panel_size > 0.0) {
        return Err(InitError::BadLength {
            param: "panel_size",
            value: panel_size,
        });
    }
    Ok(counts(line_lengths(surface), panel_size))
}

/// Rows and columns from the longest `u` and `v` line lengths at a panel size.
fn counts((lu, lv): (Real, Real), panel_size: Real) -> (Real, Real) {
    let n = |l: Real| (l / panel_size).ceil().max(1.0);
    (n(lv), n(lu))
}

/// The longest of the measured `u` lines and of the `v` lines, mm.
pub fn line_lengths(surface: &dyn ParametricSurface) -> (Real, Real) {
    let ([u0, u1], [v0, v1]) = surface.domain();
    let length = |f: &dyn Fn(Real) -> Vec3| {
        let mut l = 0.0;
        let mut prev = f(0.0);
        for k in 1..=LENGTH_SAMPLES {
            let p = f(k as Real / LENGTH_SAMPLES as Real);
            l += (p - prev).norm();
            prev = p;
        }
        l
    };
    let mut lu: Real = 0.0;
    let mut lv: Real = 0.0;
    for k in 0..LINES_MEASURED {
        let s = k as Real / (LINES_MEASURED - 1) as Real;
        let v = v0 + (v1 - v0) * s;
        let u = u0 + (u1 - u0) * s;
        lu = lu.max(length(&|t| surface.eval(u0 + (u1 - u0) * t, v)));
        lv = lv.max(length(&|t| surface.eval(u, v0 + (v1 - v0) * t)));
    }
    (lu, lv)
}

/// Finest-level faces of a `levels`-level parameter grid spaced by any panel size (the size
/// check of [`parameter_layout`] without `rows` and `cols`): the coarsest level's counts
/// rounded up, quadrupled per level.
pub fn parameter_faces(surface: &dyn ParametricSurface, levels: usize) -> impl Fn(Real) -> Real {
    let lengths = line_lengths(surface);
    let coarsen = (1usize << (levels.clamp(1, MAX_LEVELS) - 1)) as Real;
    move |p| {
        let (r, c) = counts(lengths, p);
        let coarse = |n: Real| (n / coarsen).ceil().max(1.0);
        finest_faces(coarse(r) * coarse(c), levels.clamp(1, MAX_LEVELS))
    }
}

/// Samples per direction of [`surface_area`]: within a few per cent on the built-in surfaces,
/// which is all a size estimate needs.
const AREA_SAMPLES: usize = 32;

/// Area of a parametric surface (mm²), by the midpoint rule on `|∂u f × ∂v f|`.
pub fn surface_area(surface: &dyn ParametricSurface) -> Real {
    let ([u0, u1], [v0, v1]) = surface.domain();
    let n = AREA_SAMPLES;
    let (du, dv) = ((u1 - u0) / n as Real, (v1 - v0) / n as Real);
    let mut area = 0.0;
    for i in 0..n {
        for j in 0..n {
            let (u, v) = (u0 + (i as Real + 0.5) * du, v0 + (j as Real + 0.5) * dv);
            area += surface.du(u, v).cross(&surface.dv(u, v)).norm();
        }
    }
    (area * du * dv).abs()
}

/// The coarsest level of a `levels`-level parameter-line layout (`1 ≤ levels ≤`
/// [`MAX_LEVELS`]): `rows × cols` faces at the finest level, each taken from `panel_size`
/// when not given. Refuses layouts whose finest level would exceed [`MAX_LAYOUT_FACES`],
/// naming the key that sets the size.
pub fn parameter_layout(
    surface: &dyn ParametricSurface,
    rows: Option<usize>,
    cols: Option<usize>,
    panel_size: Real,
    levels: usize,
) -> Result<PolyMesh, InitError> {
    let levels = levels.clamp(1, MAX_LEVELS);
    let coarsen = 1usize << (levels - 1);
    let (r, c) = match (rows, cols) {
        (Some(r), Some(c)) => (r as Real, c as Real),
        _ => {
            let (pr, pc) = grid_size_unchecked(surface, panel_size)?;
            if rows.is_none() && cols.is_none() {
                check_panel_layout(panel_size, &parameter_faces(surface, levels))?;
            }
            (
                rows.map_or(pr, |r| r as Real),
                cols.map_or(pc, |c| c as Real),
            )
        }
    };
    let coarse = |n: Real| (n / coarsen as Real).ceil().max(1.0);
    let (cr, cc) = (coarse(r), coarse(c));
    let faces = finest_faces(cr * cc, levels);
    if faces > MAX_LAYOUT_FACES as Real {
        let what = match (rows, cols) {
            (Some(_), Some(_)) => format!("model.rows × model.cols = {r} × {c}"),
            (Some(_), None) => format!("model.rows = {r} (with {c} columns from model.panel_size)"),
            _ => format!("model.cols = {c} (with {r} rows from model.panel_size)"),
        };
        return Err(InitError::TooLarge {
            what,
            faces,
            advice: format!("give fewer rows and columns (rows × cols at most {MAX_LAYOUT_FACES})"),
        });
    }
    Ok(param_grid(surface, cr as usize, cc as usize))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surfaces::{Hypar, HyparParams, Torus, TorusParams};

    #[test]
    fn grid_follows_convention_and_orientation() {
        let t = Torus::new(TorusParams::default()).unwrap();
        let m = param_grid(&t, 6, 9);
        m.validate_quads().unwrap();
        assert_eq!(m.grid, Some(Grid { rows: 6, cols: 9 }));
        assert_eq!(m.vertices.len(), 7 * 10);
        let ([u0, u1], [v0, v1]) = t.domain();
        // Vertex (r, c) sits at u = u0 + c·du, v = v0 + r·dv.
        let (r, c) = (2, 5);
        let p = t.eval(
            u0 + (u1 - u0) * c as Real / 9.0,
            v0 + (v1 - v0) * r as Real / 6.0,
        );
        assert!((m.vertices[r * 10 + c] - p).norm() < 1e-9);
        // Face normal agrees with du × dv.
        for f in 0..m.faces.len() {
            let q = m.face_points(f);
            let n = crate::mesh::vector_area(&q);
            let (fr, fc) = (f / 9, f % 9);
            let (u, v) = (
                u0 + (u1 - u0) * (fc as Real + 0.5) / 9.0,
                v0 + (v1 - v0) * (fr as Real + 0.5) / 6.0,
            );
            assert!(n.dot(&t.du(u, v).cross(&t.dv(u, v))) > 0.0);
        }
    }

    #[test]
    fn panel_size_sets_grid() {
        let h = Hypar::new(HyparParams::default()).unwrap();
        let (rows, cols) = grid_size_for_panel(&h, 1500.0).unwrap();
        // Edge lines are the longest: 24 m plus the rise; 17 panels of <= 1.5 m.
        assert_eq!((rows, cols), (17, 17));
        let m = param_grid(&h, rows, cols);
        let longest = m
            .edges()
            .iter()
            .map(|&(a, b)| (m.vertices[a] - m.vertices[b]).norm())
            .fold(0.0, Real::max);
        assert!(longest <= 1500.0 * 1.01);
        assert!(grid_size_for_panel(&h, 0.0).is_err());
        assert!(grid_size_for_panel(&h, Real::NAN).is_err());
        assert!(matches!(
            grid_size_for_panel(&h, 1.0),
            Err(InitError::TooLarge { .. })
        ));
    }

    #[test]
    fn layouts_are_bounded_before_they_are_built() {
        let h = Hypar::new(HyparParams::default()).unwrap();
        // 17 × 17 at the finest level, built as 9 × 9 and subdivided once.
        let m = parameter_layout(&h, None, None, 1500.0, 2).unwrap();
        assert_eq!(m.grid, Some(Grid { rows: 9, cols: 9 }));
        let m = parameter_layout(&h, Some(12), None, 1500.0, 1).unwrap();
        assert_eq!(m.grid, Some(Grid { rows: 12, cols: 17 }));
        let e = parameter_layout(&h, None, None, 1e-3, 2).unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with("model.panel_size:"), "{text}");
        // At least the size the message asks for fits.
        let at_least: Real = text
            .rsplit("at least ")
            .next()
            .and_then(|t| t.trim_end_matches(" mm").parse().ok())
            .unwrap();
        assert!(
            parameter_layout(&h, None, None, at_least, 1).is_ok(),
            "{text}"
        );
        let e = parameter_layout(&h, Some(1_000_000_000), None, 1500.0, 2)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("model.rows = 1000000000") && e.contains("17 columns"),
            "{e}"
        );
        let e = parameter_layout(&h, Some(usize::MAX), Some(usize::MAX), 1500.0, 6)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("model.rows × model.cols"), "{e}");
        // Exactly at the limit is fine (a strip, cheap to build).
        assert!(parameter_layout(&h, Some(1), Some(MAX_LAYOUT_FACES), 1500.0, 1).is_ok());
        assert!(parameter_layout(&h, Some(1), Some(MAX_LAYOUT_FACES + 1), 1500.0, 1).is_err());
    }
}
