//! Model initialisation: initial meshes from parametrisations and principal curvature lines,
//! and subdivision for coarse-to-fine optimisation.

pub mod bays;
pub mod conical;
pub mod conjugacy;
pub mod dstrip;
pub mod field;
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

/// Refuses a layout spaced by `model.panel_size = panel_size` whose finest level would have
/// more than [`MAX_LAYOUT_FACES`] faces. `faces` gives the finest level's faces at any panel
/// size, the estimate the layout itself is checked with, so the panel size advised (the
/// smallest with three significant digits that `faces` accepts, [`panel_size_that_fits`])
/// passes when given.
pub fn check_panel_layout(panel_size: Real, faces: &dyn Fn(Real) -> Real) -> Result<(), InitError> {
    let at_given = faces(panel_size);
    if at_given <= MAX_LAYOUT_FACES as Real {
        return Ok(());
    }
    let advice = match panel_size_that_fits(faces, panel_size) {
        Some(p) => format!(
            "give model.panel_size of at least {} mm",
            three_digits_up(p)
        ),
        None => "no panel size makes it fit; give fewer model.levels".to_string(),
    };
    Err(InitError::TooLarge {
        what: "model.panel_size".into(),
        faces: at_given,
        advice,
    })
}

/// Refuses a generated layout's panel size before anything is built: longer than the design
/// surface `design` along both parameter directions (no whole panel lies on it; a trimmed
/// net would be cut to nothing), or a finest level over [`MAX_LAYOUT_FACES`] by
/// `faces_on(p)`, the faces of the layout laid at panel size `p` on the surface it is laid
/// on (grown past the boundary by an amount that depends on `p`, so the advice is searched
/// on the grown surfaces themselves and passes when given).
pub fn check_generated_panel_size(
    design: &dyn crate::surfaces::ParametricSurface,
    panel_size: Real,
    faces_on: &dyn Fn(Real) -> Real,
) -> Result<(), InitError> {
    let (lu, lv) = init::line_lengths(design);
    if panel_size > lu.max(lv) {
        return Err(InitError::PanelLongerThanSurface {
            panel_size,
            lu,
            lv,
            most: three_digits_down(lu.max(lv) / 2.0),
        });
    }
    check_panel_layout(panel_size, faces_on)
}

/// The smallest panel size of three significant digits above `from` at which `faces` is
/// within [`MAX_LAYOUT_FACES`]: started at `from` scaled by the square root of the excess
/// (faces fall as the square of the panel size), then raised 5 % at a time, each candidate
/// checked as it would be when given. `None` past 100 km.
pub fn panel_size_that_fits(faces: &dyn Fn(Real) -> Real, from: Real) -> Option<Real> {
    let limit = MAX_LAYOUT_FACES as Real;
    let excess = faces(from) / limit;
    let mut p = if excess.is_finite() && excess > 1.0 {
        from * excess.sqrt()
    } else {
        from
    };
    while p.is_finite() && p <= 1e8 {
        let rounded: Real = three_digits_up(p).parse().ok()?;
        if faces(rounded) <= limit {
            return Some(rounded);
        }
        p = rounded * 1.05;
    }
    None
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

/// A number for a message: plain in the range people read (`0.01`, `100000`), else in
/// scientific notation (`1e-12`, `1e300`).
pub(crate) fn number_text(v: Real) -> String {
    if v == 0.0 || (1e-3..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `x` rounded up to three significant digits and written so, for sizes quoted in messages.
pub(crate) fn three_digits_up(x: Real) -> String {
    if !(x.is_finite() && x > 0.0) {
        return format!("{x}");
    }
    let exponent = x.log10().floor() as i32 - 2;
    let unit = (10.0 as Real).powi(exponent);
    let decimals = (-exponent).max(0) as usize;
    format!("{:.*}", decimals, (x / unit).ceil() * unit)
}

/// `x` rounded down to three significant digits and written so, for largest values quoted in
/// messages.
pub(crate) fn three_digits_down(x: Real) -> String {
    if !(x.is_finite() && x > 0.0) {
        return format!("{x}");
    }
    let exponent = x.log10().floor() as i32 - 2;
    let unit = (10.0 as Real).powi(exponent);
    let decimals = (-exponent).max(0) as usize;
    format!("{:.*}", decimals, (x / unit).floor() * unit)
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
    /// The panel size is longer than the design surface.
    #[error(
        "model.panel_size = {panel_size} mm is longer than the design surface ({lu:.0} × {lv:.0} \
         mm along its parameter lines), so no whole panel lies on it; give model.panel_size of at \
         most {most} mm"
    )]
    PanelLongerThanSurface {
        /// The panel size given.
        panel_size: Real,
        /// Longest `u` line, mm.
        lu: Real,
        /// Longest `v` line, mm.
        lv: Real,
        /// A panel size that fits, for the message.
        most: String,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surfaces::{Grown, Hypar, HyparParams, ParametricSurface};

    /// A net laid on a surface grown by 1.5 panels past its boundary covers more area the
    /// larger the panels: the panel size advised is checked on the surface grown for it, so
    /// giving it passes.
    #[test]
    fn the_advised_panel_size_passes_on_the_surface_grown_for_it() {
        let p = HyparParams {
            span_x: 2400.0,
            span_y: 2400.0,
            rise: 1200.0,
            height: 0.0,
        };
        let hypar = Hypar::new(p).unwrap();
        let grown = |panel: Real| {
            let dom = hypar.domain();
            Grown::new(hypar.clone(), trim::GROWTH * panel, [false, false], dom)
        };
        let faces_on =
            |panel: Real| principal::principal_faces(init::surface_area(&grown(panel)))(panel);
        let e = check_generated_panel_size(&hypar, 0.5, &faces_on).unwrap_err();
        let text = e.to_string();
        let advised: Real = text
            .rsplit("at least ")
            .next()
            .and_then(|t| t.trim_end_matches(" mm").parse().ok())
            .unwrap_or_else(|| panic!("{text}"));
        assert!(faces_on(advised) <= MAX_LAYOUT_FACES as Real, "{text}");
        check_generated_panel_size(&hypar, advised, &faces_on).unwrap();
        // A panel longer than the surface is refused, with a size that fits.
        let e = check_generated_panel_size(&hypar, 1e5, &faces_on).unwrap_err();
        assert!(matches!(e, InitError::PanelLongerThanSurface { .. }), "{e}");
    }

    #[test]
    fn panel_size_search_holds_where_faces_do_not_fall_with_the_square() {
        // Faces that fall slowly, then rise again: the first size that fits is found.
        let faces = |p: Real| 4e6 / p + if p > 50.0 { 1e9 } else { 0.0 };
        let p = panel_size_that_fits(&faces, 1.0).unwrap();
        assert!(faces(p) <= MAX_LAYOUT_FACES as Real && p <= 2.1, "{p}");
        assert_eq!(panel_size_that_fits(&|_| 1e9, 1.0), None);
    }
}
