//! Closeness to the design surface (soft) and boundary handling.
//!
//! Closeness is the tangent-plane distance `n_s · (v − s)` to the closest surface point `s`,
//! re-projected before every linearisation: vertices may slide along the surface freely,
//! which is what lets a non-conjugate layout become planar. Sliding boundary vertices get two
//! rows perpendicular to the boundary direction toward the closest point on the surface's
//! boundary curve.

use super::engine::{ResidualFamily, Rows, Var, Vars};
use crate::math::{Real, Vec3};
use crate::surfaces::Surface;

/// A vertex whose offset from its closest surface point has a tangential part longer than
/// this (solver units, i.e. mean edge lengths) lies beyond the surface's boundary.
pub const BEYOND_BOUNDARY: Real = 1e-6;

/// A closest point this close to the surface's boundary curve (relative to the mean edge
/// length) lies on it.
pub const ON_BOUNDARY: Real = 1e-9;

/// Maps solver units (mean edge length 1, origin at the mesh centre) to surface units.
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    /// Surface-space point at solver origin.
    pub origin: Vec3,
    /// Surface units per solver unit.
    pub scale: Real,
}

impl Frame {
    /// Solver units to surface units.
    pub fn to_world(&self, p: &Vec3) -> Vec3 {
        self.origin + p * self.scale
    }
    /// Surface units to solver units.
    pub fn to_local(&self, p: &Vec3) -> Vec3 {
        (p - self.origin) / self.scale
    }
}

/// Runs `f` over `0..n` on all cores, filling `out` (closest-point queries dominate).
fn par_fill<T: Send, F: Fn(usize) -> T + Sync>(out: &mut [T], f: F) {
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(8);
    if threads <= 1 || out.len() < 256 {
        for (i, o) in out.iter_mut().enumerate() {
            *o = f(i);
        }
        return;
    }
    let chunk = out.len().div_ceil(threads);
    std::thread::scope(|s| {
        for (c, part) in out.chunks_mut(chunk).enumerate() {
            let f = &f;
            s.spawn(move || {
                for (i, o) in part.iter_mut().enumerate() {
                    *o = f(c * chunk + i);
                }
            });
        }
    });
}

/// Tangent-plane closeness for a set of vertices.
pub struct Closeness<'a> {
    surface: &'a dyn Surface,
    frame: Frame,
    vertices: Vec<usize>,
    /// Closest point, unit normal and whether the point lies on the surface's boundary curve,
    /// per vertex (solver units), refreshed in `prepare`.
    foot: Vec<(Vec3, Vec3, bool)>,
    /// Weight of every row at iteration 0.
    pub weight: Real,
    /// Factor per iteration: the surface guides the first steps, then the planarity
    /// constraint must win (a fixed penalty ratio leaves a residual ∝ the weight).
    pub decay: Real,
    /// Lowest weight the decay may reach (keeps the mesh anchored to the surface).
    pub floor: Real,
    /// Rows at a constant weight (until polishing), with the bands.
    pub held: bool,
    /// Distance from the surface (solver units) within which a vertex feels no pull.
    pub band: Real,
    /// The same for a vertex beyond the surface's boundary curve (solver units): a layout that
    /// must become conjugate near a boundary may need to reach a little past it.
    pub boundary_band: Real,
}

impl<'a> Closeness<'a> {
    /// Rows for `vertices`.
    pub fn new(surface: &'a dyn Surface, frame: Frame, vertices: Vec<usize>, weight: Real) -> Self {
        let foot = vec![(Vec3::zeros(), Vec3::zeros(), false); vertices.len()];
        Closeness {
            surface,
            frame,
            vertices,
            foot,
            weight,
            decay: 1.0,
            floor: 0.0,
            held: false,
            band: 0.0,
            boundary_band: 0.0,
        }
    }
}

impl ResidualFamily for Closeness<'_> {
    fn name(&self) -> &'static str {
        "closeness"
    }
    /// Never a constraint, held or not: held closeness keeps its weight until the planarity is
    /// within `solver.polish_below`, and then steps off like the other soft terms, so the last
    /// steps are the plain projection onto planarity that converges quadratically (they move
    /// vertices by about the remaining residual times the edge length, far inside the band).
    /// Kept on, its band rows switch on and off from step to step and the finest level of a
    /// 200 × 200 designer grid converged linearly, 35-45 iterations.
    fn is_constraint(&self) -> bool {
        false
    }
    /// The feet serve only this family's rows.
    fn prepare_when_unweighted(&self) -> bool {
        false
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for &v in &self.vertices {
            r.push(&[Var::Vertex(v as u32)]);
        }
        r
    }
    fn prepare(&mut self, vars: &mut Vars) {
        let (surface, frame, verts, held) = (self.surface, self.frame, &self.vertices, self.held);
        par_fill(&mut self.foot, |i| {
            let c = surface.closest_point(&frame.to_world(&vars.pos[verts[i]]));
            let n = c.normal;
            let nn = n.norm();
            if nn.is_finite() && nn > 0.0 && c.point.iter().all(|x| x.is_finite()) {
                let on_boundary = held
                    && surface
                        .closest_boundary_point(&c.point)
                        .is_some_and(|b| (b - c.point).norm() <= ON_BOUNDARY * frame.scale);
                (frame.to_local(&c.point), n / nn, on_boundary)
            } else {
                // No usable answer: a zero row leaves the vertex to the other terms.
                (Vec3::zeros(), Vec3::zeros(), false)
            }
        });
    }
    fn weight(&self, iteration: usize) -> Real {
        if self.held {
            return self.weight;
        }
        (self.weight * self.decay.powi(iteration.min(i32::MAX as usize) as i32))
            .max(self.floor.min(self.weight))
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        for (i, &v) in self.vertices.iter().enumerate() {
            let (s, n, on_boundary) = self.foot[i];
            let off = vars.pos[v] - s;
            let d = n.dot(&off);
            let tangential = (off - n * d).norm();
            // A foot on the surface's boundary with the vertex beyond it: the tangent-plane
            // distance would let the vertex leave the surface sideways, so the whole distance
            // counts, toward the foot.
            let (dist, dir, band) = if self.held && on_boundary && tangential > BEYOND_BOUNDARY {
                let l = off.norm();
                (l, off / l, self.boundary_band.max(self.band))
            } else {
                (d, n, self.band)
            };
            // Zero inside the band, the distance to the band outside: continuous, and its
            // derivative is the row's direction wherever the row is active.
            let (r, g) = if dist.abs() < band {
                (0.0, Vec3::zeros())
            } else {
                (dist - band.copysign(dist), dir)
            };
            res[i] = r;
            jac[3 * i..3 * i + 3].copy_from_slice(g.as_slice());
        }
    }
}

/// Keeps boundary vertices on the surface's boundary curve while letting them slide along it.
pub struct BoundarySlide<'a> {
    surface: &'a dyn Surface,
    frame: Frame,
    /// Each sliding vertex with its two boundary neighbours (for the curve direction).
    vertices: Vec<(usize, usize, usize)>,
    /// Closest boundary point and two unit directions perpendicular to the curve.
    foot: Vec<(Vec3, Vec3, Vec3)>,
    /// Weight of every row (a strong soft term).
    pub weight: Real,
}

impl<'a> BoundarySlide<'a> {
    /// Rows for `(vertex, previous boundary neighbour, next boundary neighbour)` triples.
    pub fn new(
        surface: &'a dyn Surface,
        frame: Frame,
        vertices: Vec<(usize, usize, usize)>,
        weight: Real,
    ) -> Self {
        let foot = vec![(Vec3::zeros(), Vec3::zeros(), Vec3::zeros()); vertices.len()];
        BoundarySlide {
            surface,
            frame,
            vertices,
            foot,
            weight,
        }
    }
}

/// Two unit vectors perpendicular to `t` (and to each other).
fn perpendiculars(t: &Vec3) -> (Vec3, Vec3) {
    let a = if t.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let e1 = t.cross(&a).normalize();
    (e1, t.cross(&e1))
}

impl ResidualFamily for BoundarySlide<'_> {
    fn name(&self) -> &'static str {
        "boundary"
    }
    fn is_constraint(&self) -> bool {
        true
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for &(v, _, _) in &self.vertices {
            r.push(&[Var::Vertex(v as u32)]);
            r.push(&[Var::Vertex(v as u32)]);
        }
        r
    }
    fn prepare(&mut self, vars: &mut Vars) {
        let (surface, frame, verts) = (self.surface, self.frame, &self.vertices);
        par_fill(&mut self.foot, |i| {
            let (v, a, b) = verts[i];
            let p = vars.pos[v];
            let Some(q) = surface.closest_boundary_point(&frame.to_world(&p)) else {
                return (p, Vec3::zeros(), Vec3::zeros());
            };
            let q = frame.to_local(&q);
            let t = vars.pos[b] - vars.pos[a];
            let tn = t.norm();
            if !(tn.is_finite() && tn > 0.0 && q.iter().all(|x| x.is_finite())) {
                return (p, Vec3::zeros(), Vec3::zeros());
            }
            let (e1, e2) = perpendiculars(&(t / tn));
            (q, e1, e2)
        });
    }
    fn weight(&self, _iteration: usize) -> Real {
        self.weight
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        for (i, &(v, _, _)) in self.vertices.iter().enumerate() {
            let (q, e1, e2) = self.foot[i];
            let d = vars.pos[v] - q;
            res[2 * i] = e1.dot(&d);
            res[2 * i + 1] = e2.dot(&d);
            jac[6 * i..6 * i + 3].copy_from_slice(e1.as_slice());
            jac[6 * i + 3..6 * i + 6].copy_from_slice(e2.as_slice());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::engine::jacobian_fd_error;
    use crate::solver::testing::{HeightField, Patch, jitter};

    #[test]
    fn jacobians_match_finite_differences() {
        let s = HeightField::wave(4.0, 4.0, 0.5);
        let mut m = s.grid(4, 4);
        jitter(&mut m, 0.1, 5);
        let frame = Frame {
            origin: Vec3::zeros(),
            scale: 1.0,
        };
        let mut vars = Vars {
            pos: m.vertices.clone(),
            aux: Vec::new(),
        };
        let mut c = Closeness::new(&s, frame, (0..m.vertices.len()).collect(), 0.1);
        c.prepare(&mut vars);
        assert!(jacobian_fd_error(&c, &vars, 1e-6) < 1e-7);
        let mut b = BoundarySlide::new(&s, frame, vec![(1, 0, 2), (2, 1, 3)], 1.0);
        b.prepare(&mut vars);
        assert!(jacobian_fd_error(&b, &vars, 1e-6) < 1e-7);
    }
}
