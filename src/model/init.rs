//! Initial meshes from a parametrisation: the parameter-line grid.

use super::InitError;
use crate::math::{Real, Vec3};
use crate::mesh::{Grid, PolyMesh};
use crate::surfaces::ParametricSurface;

/// Samples along a parameter line when measuring its length.
const LENGTH_SAMPLES: usize = 256;
/// Parameter lines measured per direction.
const LINES_MEASURED: usize = 9;
/// Largest grid per direction `grid_size_for_panel` will return.
pub const MAX_GRID: usize = 2000;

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
/// stock limit, so the largest panel decides).
pub fn grid_size_for_panel(
    surface: &dyn ParametricSurface,
    panel_size: Real,
) -> Result<(usize, usize), InitError> {
    if !(panel_size.is_finite() && panel_size > 0.0) {
        return Err(InitError::BadLength {
            param: "panel_size",
            value: panel_size,
        });
    }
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
    let n = |l: Real| (l / panel_size).ceil().max(1.0);
    let (rows, cols) = (n(lv), n(lu));
    if rows > MAX_GRID as Real || cols > MAX_GRID as Real {
        return Err(InitError::TooLarge {
            what: "parameter grid",
            count: (rows * cols) as usize,
        });
    }
    Ok((rows as usize, cols as usize))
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
}
