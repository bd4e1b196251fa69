//! Planarity as a hard constraint with auxiliary unit face normals.
//!
//! For every face with at least four vertices an auxiliary normal `n_f` and the bilinear rows
//! `n_f · (v_{k+1} − v_k) = 0` for each edge plus `n_f · n_f − 1 = 0`; all at most quadratic,
//! so the Gauss-Newton linearisation is exact up to second order (guided projection).
//! Triangles are planar and get no rows.

use super::engine::{ResidualFamily, Rows, Var, Vars};
use crate::math::{Real, Vec3};

/// Face normals are refreshed from the vertices before each linearisation only when the
/// estimate is at least this long (unnormalised diagonal cross product, solver units²);
/// otherwise the previous normal is kept, so degenerate faces cannot produce NaN.
pub const MIN_NORMAL_ESTIMATE: Real = 1e-12;

/// The planarity family.
pub struct Planarity {
    faces: Vec<Vec<usize>>,
    /// Face index of each auxiliary normal.
    face_of: Vec<usize>,
    aux_base: usize,
    /// Re-estimate normals from vertices before each linearisation (recommended).
    pub reestimate: bool,
}

impl Planarity {
    /// Rows for every face with `n >= 4` vertices.
    pub fn new(faces: &[Vec<usize>]) -> Self {
        let face_of: Vec<usize> = (0..faces.len()).filter(|&f| faces[f].len() >= 4).collect();
        Planarity {
            faces: faces.to_vec(),
            face_of,
            aux_base: 0,
            reestimate: true,
        }
    }

    /// Auxiliary index of the normal of the `k`-th constrained face.
    pub fn normal_var(&self, k: usize) -> usize {
        self.aux_base + k
    }

    /// Face index of each auxiliary normal, in order.
    pub fn constrained_faces(&self) -> &[usize] {
        &self.face_of
    }

    fn estimate(&self, vars: &Vars, f: usize, previous: Vec3) -> Vec3 {
        let face = &self.faces[f];
        let p = |k: usize| vars.pos[face[k]];
        let n = if face.len() == 4 {
            (p(2) - p(0)).cross(&(p(3) - p(1)))
        } else {
            let pts: Vec<Vec3> = face.iter().map(|&i| vars.pos[i]).collect();
            let (_, n) = crate::quality::fit_plane(&pts);
            n
        };
        let len = n.norm();
        if len.is_finite() && len > MIN_NORMAL_ESTIMATE {
            let n = n / len;
            // Keep the orientation stable between iterations.
            if n.dot(&previous) < 0.0 { -n } else { n }
        } else if previous.norm() > 0.0 {
            previous
        } else {
            Vec3::z()
        }
    }
}

impl ResidualFamily for Planarity {
    fn name(&self) -> &'static str {
        "planarity"
    }
    fn figure(&self, vars: &Vars) -> Option<(&'static str, Real)> {
        Some(("planarity", super::max_planarity(&self.faces, &vars.pos)))
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn aux_count(&self) -> usize {
        self.face_of.len()
    }
    fn init_aux(&mut self, aux_base: usize, vars: &mut Vars) {
        self.aux_base = aux_base;
        for (k, &f) in self.face_of.iter().enumerate() {
            vars.aux[aux_base + k] = self.estimate(vars, f, Vec3::zeros());
        }
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for (k, &f) in self.face_of.iter().enumerate() {
            let n = Var::Aux((self.aux_base + k) as u32);
            let face = &self.faces[f];
            for i in 0..face.len() {
                let a = face[i] as u32;
                let b = face[(i + 1) % face.len()] as u32;
                r.push(&[n, Var::Vertex(a), Var::Vertex(b)]);
            }
            r.push(&[n]);
        }
        r
    }
    fn prepare(&mut self, vars: &mut Vars) {
        if !self.reestimate {
            return;
        }
        for (k, &f) in self.face_of.iter().enumerate() {
            let i = self.aux_base + k;
            vars.aux[i] = self.estimate(vars, f, vars.aux[i]);
        }
    }
    fn weight(&self, _iteration: usize) -> Real {
        1.0
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        let mut row = 0;
        let mut e = 0;
        for (k, &f) in self.face_of.iter().enumerate() {
            let n = vars.aux[self.aux_base + k];
            let face = &self.faces[f];
            for i in 0..face.len() {
                let a = vars.pos[face[i]];
                let b = vars.pos[face[(i + 1) % face.len()]];
                let d = b - a;
                res[row] = n.dot(&d);
                jac[3 * e..3 * e + 3].copy_from_slice(d.as_slice());
                jac[3 * e + 3..3 * e + 6].copy_from_slice((-n).as_slice());
                jac[3 * e + 6..3 * e + 9].copy_from_slice(n.as_slice());
                row += 1;
                e += 3;
            }
            res[row] = n.dot(&n) - 1.0;
            jac[3 * e..3 * e + 3].copy_from_slice((2.0 * n).as_slice());
            row += 1;
            e += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::engine::jacobian_fd_error;
    use crate::solver::testing::{jitter, plane_grid};

    #[test]
    fn jacobian_matches_finite_differences() {
        let mut m = plane_grid(3, 2, 1.0);
        // A pentagon and a triangle as well.
        m.vertices.push(Vec3::new(1.5, -1.0, 0.3));
        m.faces.push(vec![0, 1, 2, 12, 13]);
        m.vertices.push(Vec3::new(-1.0, 0.5, 0.2));
        m.faces.push(vec![0, 4, 13]);
        jitter(&mut m, 0.2, 7);
        let mut fam = Planarity::new(&m.faces);
        let mut vars = Vars {
            pos: m.vertices.clone(),
            aux: vec![Vec3::zeros(); fam.aux_count()],
        };
        fam.init_aux(0, &mut vars);
        for a in vars.aux.iter_mut() {
            *a *= 1.1;
        }
        let err = jacobian_fd_error(&fam, &vars, 1e-6);
        assert!(err < 1e-7, "{err}");
    }
}
