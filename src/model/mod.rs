//! Model initialisation: initial meshes from parametrisations and principal curvature lines,
//! and subdivision for coarse-to-fine optimisation.

pub mod fill;
pub mod init;
pub mod plan;
pub mod principal;
pub mod subdivide;
pub mod trim;

pub use init::{grid_size_for_panel, param_grid};
pub use principal::{
    PrincipalFrame, PrincipalInit, PrincipalOptions, principal_frame, principal_grid,
};
pub use subdivide::subdivide;

use crate::math::Real;

/// Why an initial mesh could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InitError {
    /// A target length is zero, negative or not a number.
    #[error("{param} = {value} mm, but it must be a positive length; give a value > 0")]
    BadLength { param: &'static str, value: Real },
    /// The seed of the principal-line trace lies outside the parameter domain.
    #[error(
        "principal seed ({u}, {v}) lies outside the parameter domain [{u0}, {u1}] × [{v0}, {v1}]; \
         give a seed inside it or leave it out to use the domain centre"
    )]
    SeedOutsideDomain {
        u: Real,
        v: Real,
        u0: Real,
        u1: Real,
        v0: Real,
        v1: Real,
    },
    /// The requested mesh would be unreasonably large.
    #[error("{what}: {count} faces would be needed; use a larger target edge length or panel size")]
    TooLarge { what: &'static str, count: usize },
    /// Tracing the principal lines gave no complete quad.
    #[error(
        "the principal curvature lines gave no complete quad ({reason}); use a smaller target edge \
         length or another seed"
    )]
    NoFaces { reason: String },
    /// The mesh to refine is not a valid quad mesh.
    #[error("cannot subdivide: {0}")]
    InvalidMesh(#[from] crate::mesh::MeshError),
    /// Subdivision needs a quad mesh.
    #[error("face {face} has {n} vertices; quad subdivision needs quadrilaterals only")]
    NotQuad { face: usize, n: usize },
}
