//! Design surfaces: analytic (with exact derivatives) and triangle meshes (with a BVH).

use crate::math::{Aabb, Real, Vec3};
use crate::mesh::PolyMesh;

/// Closest point on a surface and the unit surface normal there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    /// The closest surface point.
    pub point: Vec3,
    /// Unit normal at that point (consistent orientation over the surface).
    pub normal: Vec3,
}

/// What the solver, the quality figures and the exporters need of a design surface.
pub trait Surface: Send + Sync {
    /// Closest point on the surface (including its boundary) to `p`.
    fn closest_point(&self, p: &Vec3) -> Closest;
    /// Closest point on the surface's boundary curve, if it has one.
    fn closest_boundary_point(&self, p: &Vec3) -> Option<Vec3>;
    /// Bounding box of the surface (closeness is divided by its diagonal).
    fn bbox(&self) -> Aabb;
    /// Triangle/quad mesh of the surface, fine enough that distances to it agree with distances
    /// to the true surface within `accuracy` times the bbox diagonal.
    fn tessellate(&self, accuracy: Real) -> PolyMesh;
}

/// A surface given by a parametrisation `f(u, v)` over a rectangular domain, with exact
/// first and second derivatives.
pub trait ParametricSurface: Send + Sync {
    /// Parameter domain `([u0, u1], [v0, v1])`.
    fn domain(&self) -> ([Real; 2], [Real; 2]);
    /// Position.
    fn eval(&self, u: Real, v: Real) -> Vec3;
    /// `∂f/∂u`.
    fn du(&self, u: Real, v: Real) -> Vec3;
    /// `∂f/∂v`.
    fn dv(&self, u: Real, v: Real) -> Vec3;
    /// `∂²f/∂u²`.
    fn duu(&self, u: Real, v: Real) -> Vec3;
    /// `∂²f/∂u∂v`.
    fn duv(&self, u: Real, v: Real) -> Vec3;
    /// `∂²f/∂v²`.
    fn dvv(&self, u: Real, v: Real) -> Vec3;
}
