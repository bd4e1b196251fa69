//! Fairness as a soft term: second differences `a − 2b + c` along mesh polylines.
//!
//! Its weight decays every iteration: it steers the first steps away from wiggly solutions
//! and then lets the hard constraints be met exactly.

use super::engine::{ResidualFamily, Rows, Var, Vars};
use crate::math::Real;

/// The fairness family (three rows, x/y/z, per polyline triple).
pub struct Fairness {
    triples: Vec<[usize; 3]>,
    /// Weight at iteration 0.
    pub weight: Real,
    /// Factor per iteration.
    pub decay: Real,
    /// Smallest weight the decay may reach: a trace of fairness keeps faces from sliding
    /// into folds along the surface, where nothing else resists tangential motion.
    pub floor: Real,
    /// Use a block-diagonal majorizer of its Hessian so the linear system keeps the mesh's
    /// face-adjacency sparsity (second differences would couple vertices two apart).
    pub diagonal: bool,
}

impl Fairness {
    /// Rows for the given polyline triples.
    pub fn new(triples: Vec<[usize; 3]>, weight: Real, decay: Real) -> Self {
        Fairness {
            triples,
            weight,
            decay,
            floor: 0.0,
            diagonal: true,
        }
    }
}

impl ResidualFamily for Fairness {
    fn name(&self) -> &'static str {
        "fairness"
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for t in &self.triples {
            let b = [
                Var::Vertex(t[0] as u32),
                Var::Vertex(t[1] as u32),
                Var::Vertex(t[2] as u32),
            ];
            for _ in 0..3 {
                r.push(&b);
            }
        }
        r
    }
    fn diagonal_hessian(&self) -> bool {
        self.diagonal
    }
    fn weight(&self, iteration: usize) -> Real {
        (self.weight * self.decay.powi(iteration.min(i32::MAX as usize) as i32))
            .max(self.floor.min(self.weight))
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        for (t, [a, b, c]) in self.triples.iter().enumerate() {
            let d = vars.pos[*a] - 2.0 * vars.pos[*b] + vars.pos[*c];
            for k in 0..3 {
                let row = 3 * t + k;
                res[row] = d[k];
                let j = &mut jac[9 * row..9 * row + 9];
                j.iter_mut().for_each(|v| *v = 0.0);
                j[k] = 1.0;
                j[3 + k] = -2.0;
                j[6 + k] = 1.0;
            }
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
        let mut m = plane_grid(3, 3, 1.0);
        jitter(&mut m, 0.2, 3);
        let fam = Fairness::new(m.polyline_triples(), 1.0, 0.8);
        let vars = Vars {
            pos: m.vertices.clone(),
            aux: Vec::new(),
        };
        assert!(jacobian_fd_error(&fam, &vars, 1e-6) < 1e-7);
        assert!((fam.weight(2) - 0.64).abs() < 1e-12);
    }
}
