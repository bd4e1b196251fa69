//! Keeps panels convex: a one-sided barrier on every corner of every face with four or more
//! vertices.
//!
//! At a corner `(p, v, q)` of a face with unit normal `n` (re-estimated from the vertices before
//! every linearisation, oriented with the face's winding) the measure
//! `s = ((v − p) × (q − v)) · n / (|v − p| |q − v|)` is the sine of the interior angle, signed:
//! positive at convex corners, negative at reflex ones. The row is `max(0, s_min − s)`: zero
//! until a corner comes within [`CONVEX_MARGIN_DEG`] of straight (or of folding shut), so it
//! never acts on a healthy mesh, and glass panels cannot turn non-convex while the solver pulls
//! them toward the surface. Corners that start sharper than the margin keep half their
//! starting value as their own limit.

use super::engine::{ResidualFamily, Rows, Var, Vars};
use crate::math::{Real, Vec3};

/// Corners may come this close (degrees) to 180° (or to 0°) before the barrier acts.
pub const CONVEX_MARGIN_DEG: Real = 5.0;

/// The convexity family.
pub struct Convexity {
    /// `(face, previous, corner, next)` for every corner.
    corners: Vec<(usize, usize, usize, usize)>,
    faces: Vec<Vec<usize>>,
    /// Smallest allowed `s` per corner.
    limit: Vec<Real>,
    /// Unit normal per face, refreshed in `prepare`.
    normal: Vec<Vec3>,
    /// Weight of every row.
    pub weight: Real,
}

/// Unit vector area of a face (no allocation: `prepare` runs before every linearisation).
fn face_normal(pos: &[Vec3], face: &[usize]) -> Vec3 {
    let m = face.len();
    let n = (0..m).fold(Vec3::zeros(), |a, k| {
        a + pos[face[k]].cross(&pos[face[(k + 1) % m]])
    });
    let l = n.norm();
    if l.is_finite() && l > 0.0 {
        n / l
    } else {
        Vec3::zeros()
    }
}

fn corner_measure(p: &Vec3, v: &Vec3, q: &Vec3, n: &Vec3) -> (Real, [Vec3; 3]) {
    let (a, b) = (v - p, q - v);
    let (la, lb) = (a.norm(), b.norm());
    if la == 0.0 || lb == 0.0 {
        return (1.0, [Vec3::zeros(); 3]);
    }
    let c = a.cross(&b).dot(n);
    let s = c / (la * lb);
    let ds_da = b.cross(n) / (la * lb) - a * (c / (la * la * la * lb));
    let ds_db = n.cross(&a) / (la * lb) - b * (c / (la * lb * lb * lb));
    (s, [-ds_da, ds_da - ds_db, ds_db])
}

impl Convexity {
    /// Rows for every corner of every face with at least four vertices, at `positions`.
    pub fn new(faces: &[Vec<usize>], positions: &[Vec3], weight: Real) -> Self {
        let s_min = CONVEX_MARGIN_DEG.to_radians().sin();
        let mut corners = Vec::new();
        let mut limit = Vec::new();
        let normal: Vec<Vec3> = faces.iter().map(|f| face_normal(positions, f)).collect();
        for (fi, f) in faces.iter().enumerate() {
            let m = f.len();
            if m < 4 {
                continue;
            }
            for k in 0..m {
                let (p, v, q) = (f[(k + m - 1) % m], f[k], f[(k + 1) % m]);
                let (s, _) =
                    corner_measure(&positions[p], &positions[v], &positions[q], &normal[fi]);
                corners.push((fi, p, v, q));
                limit.push(if s < s_min { 0.5 * s } else { s_min });
            }
        }
        Convexity {
            corners,
            faces: faces.to_vec(),
            limit,
            normal,
            weight,
        }
    }
}

/// Number of faces (four or more vertices) with a reflex or straight corner: a panel folded
/// shut or inside out, which cannot be cut. Measured with each face's own vector-area normal,
/// so a skew but unfolded quad of an unfinished iterate counts as unfolded.
pub fn folded_faces(faces: &[Vec<usize>], pos: &[Vec3]) -> usize {
    faces
        .iter()
        .filter(|f| f.len() >= 4)
        .filter(|f| {
            let n = face_normal(pos, f);
            let m = f.len();
            (0..m).any(|k| {
                let (p, v, q) = (f[(k + m - 1) % m], f[k], f[(k + 1) % m]);
                corner_measure(&pos[p], &pos[v], &pos[q], &n).0 <= 0.0
            })
        })
        .count()
}

impl ResidualFamily for Convexity {
    fn name(&self) -> &'static str {
        "convexity"
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for &(_, p, v, q) in &self.corners {
            r.push(&[
                Var::Vertex(p as u32),
                Var::Vertex(v as u32),
                Var::Vertex(q as u32),
            ]);
        }
        r
    }
    fn prepare(&mut self, vars: &mut Vars) {
        for (n, f) in self.normal.iter_mut().zip(&self.faces) {
            let e = face_normal(&vars.pos, f);
            if e.norm() > 0.0 {
                *n = e;
            }
        }
    }
    fn weight(&self, _iteration: usize) -> Real {
        self.weight
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        for (row, &(f, p, v, q)) in self.corners.iter().enumerate() {
            let (s, g) = corner_measure(&vars.pos[p], &vars.pos[v], &vars.pos[q], &self.normal[f]);
            let e = 9 * row;
            if s < self.limit[row] {
                res[row] = self.limit[row] - s;
                for k in 0..3 {
                    jac[e + 3 * k..e + 3 * k + 3].copy_from_slice((-g[k]).as_slice());
                }
            } else {
                res[row] = 0.0;
                jac[e..e + 9].iter_mut().for_each(|x| *x = 0.0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::engine::jacobian_fd_error;

    #[test]
    fn jacobian_matches_finite_differences_on_active_corners() {
        // A quad with one corner at about 178° (active) and one reflex-ish neighbour.
        let pos = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.1),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(1.0, 1.02, 0.05),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let faces = vec![vec![0, 1, 2, 3, 4]];
        let mut fam = Convexity::new(&faces, &pos, 1.0);
        // Make every corner active so every Jacobian entry is exercised.
        fam.limit.iter_mut().for_each(|l| *l = 2.0);
        let vars = Vars {
            pos,
            aux: Vec::new(),
        };
        let err = jacobian_fd_error(&fam, &vars, 1e-6);
        assert!(err < 1e-6, "{err}");
    }

    #[test]
    fn healthy_quads_give_no_residual() {
        let pos = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.1),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let faces = vec![vec![0, 1, 2, 3]];
        let fam = Convexity::new(&faces, &pos, 1.0);
        let rows = fam.rows();
        let mut r = vec![1.0; rows.len()];
        let mut j = vec![0.0; 3 * rows.blocks.len()];
        fam.evaluate(
            &Vars {
                pos,
                aux: Vec::new(),
            },
            &mut r,
            &mut j,
        );
        assert!(r.iter().all(|&x| x == 0.0));
    }
}
