//! Model initialisation: initial meshes from parametrisations and principal curvature lines,
//! and subdivision for coarse-to-fine optimisation.

pub mod bays;
pub mod conical;
pub mod conjugacy;
pub mod dstrip;
pub mod fill;
pub mod gridshell;
pub mod hierarchy;
pub mod init;
pub mod kind;
pub mod plan;
pub mod pq;
pub mod principal;
pub mod ruled;
pub mod slivers;
pub mod subdivide;
pub mod trim;

pub use hierarchy::Hierarchy;
pub use init::{grid_size_for_panel, param_grid, parameter_layout};
pub use kind::Kind;
pub use principal::{
    PrincipalFrame, PrincipalInit, PrincipalOptions, principal_frame, principal_grid,
    principal_layout,
};
pub use subdivide::subdivide;

use crate::math::Real;

/// Largest layout a run builds and optimises, in faces at the finest level: fifty times the
/// 40,000-panel benchmark job (about 5 s). The sparse factorisation grows as n^1.5, so this is
/// already tens of minutes per level; far beyond it a run could only end by exhausting the
/// machine's memory. Every generated layout (from `model.panel_size`,
/// `model.rows`/`model.cols` or a plan grid) and every given one is checked against it
/// before anything is allocated.
pub const MAX_LAYOUT_FACES: usize = 2_000_000;

/// Faces of the finest level of a `levels`-level run whose coarsest level has `coarse` faces:
/// every subdivision quadruples them.
pub fn finest_faces(coarse: Real, levels: usize) -> Real {
    coarse * (4.0 as Real).powi(levels.saturating_sub(1) as i32)
}

/// Refuses a layout spaced by `model.panel_size` whose finest level would have more than
/// [`MAX_LAYOUT_FACES`] faces; `area` (mm²) is what the panels cover, which sets the smallest
/// panel size that fits.
pub fn check_panel_layout(faces: Real, area: Real) -> Result<(), InitError> {
    if faces <= MAX_LAYOUT_FACES as Real {
        return Ok(());
    }
    let needed = (area / MAX_LAYOUT_FACES as Real).sqrt();
    Err(InitError::TooLarge {
        what: "model.panel_size".into(),
        faces,
        advice: format!(
            "give model.panel_size of at least {} mm",
            three_digits_up(needed * 1.01)
        ),
    })
}

/// Refuses a given layout (`model.init`, a quad design mesh, a gridshell's design mesh) with
/// more than [`MAX_LAYOUT_FACES`] faces.
pub fn check_layout_faces(faces: usize) -> Result<(), InitError> {
    if faces <= MAX_LAYOUT_FACES {
        return Ok(());
    }
    Err(InitError::TooLarge {
        what: "the layout".into(),
        faces: faces as Real,
        advice: "give a coarser layout".into(),
    })
}

/// `x` rounded up to three significant digits and written so, for sizes quoted in messages.
fn three_digits_up(x: Real) -> String {
    if !(x.is_finite() && x > 0.0) {
        return format!("{x}");
    }
    let exponent = x.log10().floor() as i32 - 2;
    let unit = (10.0 as Real).powi(exponent);
    let decimals = (-exponent).max(0) as usize;
    format!("{:.*}", decimals, (x / unit).ceil() * unit)
}

/// A face count for a message: exact below a trillion, else in scientific notation.
fn faces_text(faces: &Real) -> String {
    if *faces < 1e12 {
        format!("{faces:.0}")
    } else {
        format!("{faces:.2e}")
    }
}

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
    /// The requested layout would be larger than [`MAX_LAYOUT_FACES`].
    #[error(
        "{what}: the layout would have {} faces at the finest level, more than the limit of \
         {MAX_LAYOUT_FACES}; {advice}",
        faces_text(faces)
    )]
    TooLarge {
        /// The key (and value) that sets the size.
        what: String,
        /// Faces it would need.
        faces: Real,
        /// What to give instead.
        advice: String,
    },
    /// The design mesh is a vertical strip or a single point in plan.
    #[error("the design surface has no extent in plan (x/y); give a quad layout as `model.init`")]
    NoPlanExtent,
    /// No cell of a plan grid lies fully on the design mesh.
    #[error(
        "no grid cell of the plan lies fully on the design surface; reduce `model.panel_size` \
         or give `model.init`"
    )]
    PlanMissesSurface,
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
