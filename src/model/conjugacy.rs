//! Where a quad layout is not conjugate, and what to tell the user when it cannot become a
//! planar-quad mesh.
//!
//! A quad mesh close to a smooth surface has planar faces only where its two families of lines
//! follow a conjugate network: `II(u, v) = 0` for the second fundamental form `II` and the two
//! line directions `u`, `v`. Along asymptotic directions (`II(u, u) = II(v, v) = 0`) the
//! opposite holds, and no nearby planar face exists. Each quad measures it from its own corners
//! and its neighbours: `II(u, v)` from the face's twist `p0 − p1 + p2 − p3` (the mixed
//! derivative of its bilinear patch), `II(u, u)` and `II(v, v)` from the second differences of
//! the centroids of the faces beside it across opposite edges, all projected on the face
//! normal and divided by the squared lengths involved. The *conjugacy defect*
//! `|II(u, v)| / max(|II(u, u)|, |II(v, v)|, |II(u, v)|)` is 0 on a conjugate net and 1 on an
//! asymptotic one.

use crate::math::{Real, Vec3};
use crate::mesh::{PolyMesh, vector_area};

/// Above this conjugacy defect a face's lines count as following asymptotic directions (the
/// twist term dominates both normal curvatures).
pub const ASYMPTOTIC_DEFECT: Real = 0.7;

/// Share of the failing faces from which a region where the lines follow asymptotic
/// directions is named as a cause next to the layout's being not conjugate elsewhere: on a
/// surface of domes and saddles (an egg crate) a grid's lines are asymptotic only near the
/// saddles, and those regions hold the whole net from sliding toward a conjugate one.
pub const ASYMPTOTIC_SHARE: Real = 0.1;

/// Plan extent (min, max) of the vertices of `faces`.
fn extent(mesh: &PolyMesh, faces: &[usize]) -> (Vec3, Vec3) {
    let mut lo = Vec3::repeat(Real::INFINITY);
    let mut hi = Vec3::repeat(Real::NEG_INFINITY);
    for &f in faces {
        for &v in &mesh.faces[f] {
            lo = lo.inf(&mesh.vertices[v]);
            hi = hi.sup(&mesh.vertices[v]);
        }
    }
    (lo, hi)
}

/// Conjugacy defect of every face (0 for faces that are not quads, lack a neighbour across
/// two opposite edges, or where the surface is flat to round-off).
pub fn conjugacy_defects(mesh: &PolyMesh) -> Vec<Real> {
    let edge_faces = mesh.edge_faces();
    let centroid = |f: usize| {
        let face = &mesh.faces[f];
        face.iter().map(|&v| mesh.vertices[v]).sum::<Vec3>() / face.len() as Real
    };
    let across = |f: usize, k: usize| -> Option<usize> {
        let face = &mesh.faces[f];
        let (a, b) = (face[k], face[(k + 1) % face.len()]);
        edge_faces
            .get(&(a.min(b), a.max(b)))?
            .iter()
            .copied()
            .find(|&g| g != f)
    };
    let scale = mesh.mean_edge_length();
    (0..mesh.faces.len())
        .map(|f| {
            let face = &mesh.faces[f];
            if face.len() != 4 {
                return 0.0;
            }
            let p: Vec<Vec3> = face.iter().map(|&v| mesh.vertices[v]).collect();
            let n = vector_area(&p);
            if n.norm() == 0.0 {
                return 0.0;
            }
            let n = n.normalize();
            let c = centroid(f);
            // u runs along edge 0 (p0 → p1), v along edge 3 (p0 → p3).
            let u = (p[1] + p[2] - p[0] - p[3]) * 0.5;
            let v = (p[2] + p[3] - p[0] - p[1]) * 0.5;
            let second = |e1: usize, e2: usize| -> Option<Real> {
                let (a, b) = (centroid(across(f, e1)?), centroid(across(f, e2)?));
                let h = (a - b).norm() * 0.5;
                (h > 0.0).then(|| n.dot(&(a + b - c * 2.0)) / (h * h))
            };
            let (Some(uu), Some(vv)) = (second(1, 3), second(0, 2)) else {
                return 0.0;
            };
            let uv = n.dot(&(p[0] - p[1] + p[2] - p[3])) / (u.norm() * v.norm());
            let top = uu.abs().max(vv.abs()).max(uv.abs());
            // Flat to round-off: every direction is conjugate.
            if !top.is_finite() || top * scale < 1e-9 {
                return 0.0;
            }
            uv.abs() / top
        })
        .collect()
}

/// Why a quad layout failed to become a fabricable planar-quad mesh, for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnosis {
    /// Faces that miss the planarity tolerance or are folded.
    pub failing: Vec<usize>,
    /// Of those, the faces whose lines follow asymptotic directions.
    pub asymptotic: Vec<usize>,
    /// Plan extent (min, max) of the failing faces.
    pub region: (Vec3, Vec3),
    /// Plan extent (min, max) of the failing faces whose lines are asymptotic.
    pub asymptotic_region: (Vec3, Vec3),
    /// Conjugacy defect of every face.
    pub defects: Vec<Real>,
}

impl Diagnosis {
    /// The failing faces of `mesh` (planarity above `planarity_tol` or angle-sum defect above
    /// `fold_tol`) and where its lines are asymptotic; `None` when no face fails.
    pub fn of(mesh: &PolyMesh, planarity_tol: Real, fold_tol: Real) -> Option<Diagnosis> {
        let planarity = crate::quality::planarity(mesh);
        let folds = crate::quality::angle_defects(mesh);
        let failing: Vec<usize> = (0..mesh.faces.len())
            .filter(|&f| {
                // NaN fails too.
                let within = |v: Real, tol: Real| v.partial_cmp(&tol).is_some_and(|o| o.is_le());
                !within(planarity[f], planarity_tol)
                    || (mesh.faces[f].len() >= 4 && !within(folds[f], fold_tol))
            })
            .collect();
        if failing.is_empty() {
            return None;
        }
        let defects = conjugacy_defects(mesh);
        let asymptotic: Vec<usize> = failing
            .iter()
            .copied()
            .filter(|&f| defects[f] > ASYMPTOTIC_DEFECT)
            .collect();
        Some(Diagnosis {
            region: extent(mesh, &failing),
            asymptotic_region: extent(mesh, &asymptotic),
            failing,
            asymptotic,
            defects,
        })
    }

    /// One paragraph for the report and the terminal: what failed, where, the cause and what
    /// to do; `ids` names the faces.
    pub fn message(&self, ids: &[String], faces: usize) -> String {
        let name = |list: &[usize]| {
            let shown: Vec<&str> = list.iter().take(5).map(|&f| ids[f].as_str()).collect();
            let more = if list.len() > 5 { ", …" } else { "" };
            format!("{}{more}", shown.join(", "))
        };
        // `+ 0.0` prints a negative zero as 0.
        let (lo, hi) = (self.region.0.add_scalar(0.0), self.region.1.add_scalar(0.0));
        let mut s = format!(
            "{} of {faces} panels ({:.1} %) are not flat or are folded ({}), in the region \
             x {:.0}…{:.0} mm, y {:.0}…{:.0} mm (previews/conjugacy.png shows the layout's \
             conjugacy defect).",
            self.failing.len(),
            100.0 * self.failing.len() as Real / faces.max(1) as Real,
            name(&self.failing),
            lo.x,
            hi.x,
            lo.y,
            hi.y,
        );
        if self.asymptotic.len() * 2 >= self.failing.len() {
            s.push_str(&format!(
                " Cause: there the layout follows asymptotic directions of the surface ({} of \
                 them have a conjugacy defect above {ASYMPTOTIC_DEFECT}: {}), and no planar-quad \
                 mesh lies close to such lines. What to do: use `model.layout = \"principal\"` \
                 (principal curvature lines are conjugate), turn the grid there (by 45° on a \
                 saddle whose x and y lines are asymptotic), or give the net more freedom \
                 (`solver.closeness_band`, `tolerances.closeness_*`).",
                self.asymptotic.len(),
                name(&self.asymptotic)
            ));
        } else if self.asymptotic.len() as Real >= ASYMPTOTIC_SHARE * self.failing.len() as Real {
            let (lo, hi) = (
                self.asymptotic_region.0.add_scalar(0.0),
                self.asymptotic_region.1.add_scalar(0.0),
            );
            s.push_str(&format!(
                " Cause: the layout is not conjugate there, and in part of it, x {:.0}…{:.0} mm, \
                 y {:.0}…{:.0} mm, the layout follows asymptotic directions of the surface ({} \
                 panels have a conjugacy defect above {ASYMPTOTIC_DEFECT}: {}): no planar-quad \
                 mesh lies close to such lines, and they hold the net from sliding toward a \
                 conjugate one. What to do: use `model.layout = \"principal\"` (principal \
                 curvature lines are conjugate), turn the grid off those directions (by 45° \
                 where the x and y lines are asymptotic at a saddle), or give the net more \
                 freedom (`solver.closeness_band`, `tolerances.closeness_*`).",
                lo.x,
                hi.x,
                lo.y,
                hi.y,
                self.asymptotic.len(),
                name(&self.asymptotic)
            ));
        } else {
            s.push_str(
                " Cause: the layout is not conjugate there, and the net could not slide far \
                 enough along the surface to become so within the closeness tolerances. What to \
                 do: use `model.layout = \"principal\"`, give the net more freedom \
                 (`solver.closeness_band`, `tolerances.closeness_*`), or more iterations \
                 (`solver.max_iterations`).",
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, f: impl Fn(Real, Real) -> Real) -> PolyMesh {
        PolyMesh::from_grid(n, n, |r, c| {
            let (x, y) = (c as Real / n as Real - 0.5, r as Real / n as Real - 0.5);
            Vec3::new(x, y, f(x, y))
        })
    }

    fn interior_mean(m: &PolyMesh, n: usize) -> Real {
        let d = conjugacy_defects(m);
        let inner: Vec<Real> = (0..n * n)
            .filter(|k| (1..n - 1).contains(&(k / n)) && (1..n - 1).contains(&(k % n)))
            .map(|k| d[k])
            .collect();
        inner.iter().sum::<Real>() / inner.len() as Real
    }

    #[test]
    fn principal_grids_are_conjugate_and_asymptotic_grids_are_not() {
        // z = x² + y²/2: x/y lines are principal (conjugate).
        assert!(interior_mean(&grid(20, |x, y| x * x + 0.5 * y * y), 20) < 1e-6);
        // z = xy: x/y lines are its rulings, asymptotic.
        let saddle = interior_mean(&grid(20, |x, y| x * y), 20);
        assert!(saddle > 0.99, "{saddle}");
        // z = x² − y²: the same saddle turned by 45°, x/y lines principal again.
        assert!(interior_mean(&grid(20, |x, y| x * x - y * y), 20) < 1e-6);
        // A plane: conjugate everywhere.
        assert_eq!(interior_mean(&grid(10, |x, y| 0.3 * x - 0.2 * y), 10), 0.0);
    }

    #[test]
    fn diagnosis_names_the_asymptotic_region() {
        let m = grid(12, |x, y| x * y);
        let d = Diagnosis::of(&m, 1e-5, 1e-2).unwrap();
        assert!(!d.failing.is_empty() && d.asymptotic.len() * 2 >= d.failing.len());
        let ids: Vec<String> = (0..m.faces.len()).map(|f| format!("P-{f}")).collect();
        let text = d.message(&ids, m.faces.len());
        assert!(
            text.contains("asymptotic") && text.contains("principal"),
            "{text}"
        );
        assert!(Diagnosis::of(&grid(8, |x, y| x * x + y * y), 1e-2, 1e-2).is_none());
    }

    #[test]
    fn an_asymptotic_part_of_a_non_conjugate_layout_is_named_too() {
        let d = |asymptotic: Vec<usize>| Diagnosis {
            failing: (0..10).collect(),
            asymptotic,
            region: (Vec3::zeros(), Vec3::repeat(1000.0)),
            asymptotic_region: (Vec3::zeros(), Vec3::repeat(500.0)),
            defects: vec![0.0; 10],
        };
        let ids: Vec<String> = (0..10).map(|f| format!("P-{f}")).collect();
        // Three of ten failing panels asymptotic: both causes, with the asymptotic region.
        let text = d(vec![1, 2, 3]).message(&ids, 10);
        assert!(text.contains("not conjugate"), "{text}");
        assert!(
            text.contains("the layout follows asymptotic directions")
                && text.contains("x 0…500 mm")
                && text.contains("P-2"),
            "{text}"
        );
        // None: only the layout's being not conjugate.
        let text = d(vec![]).message(&ids, 10);
        assert!(
            text.contains("not conjugate") && !text.contains("asymptotic"),
            "{text}"
        );
    }
}
