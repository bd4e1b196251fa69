//! `kind = "gridshell"`: the design mesh (or `model.init`, or one level of a generated
//! layout) built as given, any polygons, without shape optimisation; node axes are optimised
//! for the least beam twist.

use super::kind::{Kind, PreviewMesh};
use crate::mesh::PolyMesh;
use crate::solver::{MeshProblem, SolverSettings};

/// The gridshell model.
pub struct Gridshell;

impl Kind for Gridshell {
    fn name(&self) -> &'static str {
        "gridshell"
    }
    fn design_mesh_is_layout(&self) -> bool {
        true
    }
    fn optimises_shape(&self) -> bool {
        false
    }
    fn problem(&self, _mesh: &PolyMesh, settings: &SolverSettings) -> MeshProblem<'static> {
        // Never solved (no shape optimisation); the planar problem for completeness.
        MeshProblem::planar(settings)
    }
    fn always_beams(&self) -> bool {
        true
    }
    fn planarity_previews(&self) -> &'static [(&'static str, PreviewMesh, &'static str)] {
        // Built as given: one planarity preview, no before and after.
        &[(
            "previews/planarity.png",
            PreviewMesh::Result,
            "PLANARITY OF THE MESH AS BUILT",
        )]
    }
}
