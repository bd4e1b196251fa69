//! The conical condition as a hard constraint on vertex positions.
//!
//! At every interior vertex of valence 4 one row `ω1 − ω2 + ω3 − ω4 = 0`, with `ω_k` the face
//! angles at the vertex in ring order: zero iff the four (planar) faces touch a common right
//! circular cone, i.e. iff the mesh has an offset at constant face distance (design reference,
//! section 4). The row touches the vertex and its four neighbours only, so it adds no auxiliary
//! unknowns and keeps the face normals of the planarity family eliminable.
//!
//! Written directly in angles rather than with auxiliary cone axes (`n_f · a_v = c_v`): the
//! residual is then exactly the reported figure, and axes coupling with face normals would
//! force every normal into the global system.

use super::engine::{ResidualFamily, Rows, Var, Vars};
use crate::math::{Real, Vec3};
use crate::mesh::PolyMesh;

/// Below this `sin ω` an angle's gradient is taken as zero (a degenerate corner has no
/// direction that opens it).
const MIN_SINE: Real = 1e-12;

/// The conical family: one row per interior valence-4 vertex.
#[derive(Debug, Clone)]
pub struct Conical {
    /// `[v, r0, r1, r2, r3]`: the vertex and its neighbours in ring order.
    stars: Vec<[usize; 5]>,
}

impl Conical {
    /// Rows for every interior vertex of valence 4 of `mesh`.
    pub fn new(mesh: &PolyMesh) -> Self {
        let boundary = mesh.boundary_vertices();
        let stars = mesh
            .vertex_rings()
            .iter()
            .enumerate()
            .filter(|(v, r)| !boundary[*v] && r.len() == 4)
            .map(|(v, r)| [v, r[0], r[1], r[2], r[3]])
            .collect();
        Conical { stars }
    }

    /// Number of constrained vertices.
    pub fn len(&self) -> usize {
        self.stars.len()
    }

    /// True when no vertex is constrained.
    pub fn is_empty(&self) -> bool {
        self.stars.is_empty()
    }

    /// Largest conical defect (radians) at the given positions.
    pub fn max_defect(&self, pos: &[Vec3]) -> Real {
        self.stars
            .iter()
            .map(|s| star_residual(pos, s).abs())
            .fold(
                0.0,
                |m, d| if d.is_nan() { Real::INFINITY } else { m.max(d) },
            )
    }
}

/// Angle at `v` between the edges to `a` and `b`, with its gradients with respect to `a` and
/// `b` (the gradient with respect to `v` is minus their sum).
fn angle_with_gradient(v: &Vec3, a: &Vec3, b: &Vec3) -> (Real, Vec3, Vec3) {
    let (x, y) = (a - v, b - v);
    let (lx, ly) = (x.norm(), y.norm());
    let s = x.cross(&y).norm();
    let c = x.dot(&y);
    let angle = s.atan2(c);
    if lx == 0.0 || ly == 0.0 {
        return (angle, Vec3::zeros(), Vec3::zeros());
    }
    let (xh, yh) = (x / lx, y / ly);
    let sine = s / (lx * ly);
    if sine < MIN_SINE {
        return (angle, Vec3::zeros(), Vec3::zeros());
    }
    let cosine = c / (lx * ly);
    let ga = (xh * cosine - yh) / (lx * sine);
    let gb = (yh * cosine - xh) / (ly * sine);
    (angle, ga, gb)
}

fn star_residual(pos: &[Vec3], s: &[usize; 5]) -> Real {
    let v = pos[s[0]];
    let mut r = 0.0;
    for k in 0..4 {
        let (a, b) = (pos[s[1 + k]], pos[s[1 + (k + 1) % 4]]);
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        r += sign * crate::quality::corner_angle(&v, &a, &b);
    }
    r
}

/// The conical problem of `mesh`: the conical condition at every interior vertex of valence
/// 4, converged once the max conical defect (radians) and the max planarity are both at or
/// below `solver.conical_target` (and the planarity at or below `solver.planarity_target`).
pub fn conical_problem(
    mesh: &PolyMesh,
    settings: &super::SolverSettings,
) -> super::MeshProblem<'static> {
    super::MeshProblem {
        constraints: vec![Box::new(Conical::new(mesh))],
        targets: vec![
            super::Target {
                figure: "planarity",
                value: settings.planarity_target.min(settings.conical_target),
            },
            super::Target {
                figure: "conical_defect",
                value: settings.conical_target,
            },
        ],
    }
}

impl ResidualFamily for Conical {
    fn name(&self) -> &'static str {
        "conical"
    }
    fn figure(&self, vars: &Vars) -> Option<(&'static str, Real)> {
        Some(("conical_defect", self.max_defect(&vars.pos)))
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for s in &self.stars {
            let b: Vec<Var> = s.iter().map(|&i| Var::Vertex(i as u32)).collect();
            r.push(&b);
        }
        r
    }
    fn weight(&self, _iteration: usize) -> Real {
        1.0
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        for (row, s) in self.stars.iter().enumerate() {
            let v = vars.pos[s[0]];
            let mut g = [Vec3::zeros(); 5];
            let mut r = 0.0;
            for k in 0..4 {
                let (ia, ib) = (1 + k, 1 + (k + 1) % 4);
                let (w, ga, gb) = angle_with_gradient(&v, &vars.pos[s[ia]], &vars.pos[s[ib]]);
                let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                r += sign * w;
                g[ia] += sign * ga;
                g[ib] += sign * gb;
                g[0] -= sign * (ga + gb);
            }
            res[row] = r;
            for (k, gk) in g.iter().enumerate() {
                let e = 15 * row + 3 * k;
                jac[e..e + 3].copy_from_slice(gk.as_slice());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality;
    use crate::solver::engine::jacobian_fd_error;
    use crate::solver::testing::{jitter, plane_grid};

    #[test]
    fn jacobian_matches_finite_differences() {
        let mut m = plane_grid(4, 3, 1.0);
        jitter(&mut m, 0.2, 21);
        for p in m.vertices.iter_mut() {
            p.z += 0.3 * (p.x * 0.7).sin() * (p.y * 0.4).cos();
        }
        let fam = Conical::new(&m);
        assert_eq!(fam.len(), 6);
        let vars = Vars {
            pos: m.vertices.clone(),
            aux: Vec::new(),
        };
        let err = jacobian_fd_error(&fam, &vars, 1e-6);
        assert!(err < 1e-7, "{err}");
    }

    #[test]
    fn residual_is_the_reported_figure() {
        let mut m = plane_grid(4, 4, 1.0);
        jitter(&mut m, 0.3, 5);
        for p in m.vertices.iter_mut() {
            p.z += 0.2 * p.x * p.y;
        }
        let fam = Conical::new(&m);
        let figure = quality::conical_defects(&m)
            .iter()
            .map(|d| d.1)
            .fold(0.0, Real::max);
        assert!(figure > 1e-3);
        assert!((fam.max_defect(&m.vertices) - figure).abs() < 1e-14);
    }
}
