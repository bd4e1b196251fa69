//! `kind = "gridshell"`: the design mesh (or `model.init`, or one level of a generated
//! layout) built as given, any polygons, without shape optimisation; node axes are optimised
//! for the least beam twist.

use super::kind::{Kind, PreviewMesh};
use crate::math::Real;
use crate::mesh::PolyMesh;
use crate::solver::{MeshProblem, SolverSettings};

/// Beam twist tolerance of gridshells when the job sets none: a standard node connector (a
/// hub with fin plates in the planes of its beams' end cuts, see `docs/beams.md`) meets each
/// beam's web with half the twist; at 2° a 120 mm web stands 2.1 mm off its fin at the far
/// edge, about the step between plies EN 1090-2 accepts in a non-preloaded bolted joint
/// without packing plates (2 mm).
pub const GRIDSHELL_TWIST_DEG: Real = 2.0;

/// Largest angle between a gridshell's node axes and the surface normals when the job sets
/// none: the hub, its cap and the cladding seat on it are detailed square to the surface.
pub const GRIDSHELL_AXIS_NORMAL_DEG: Real = 15.0;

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
    fn default_tolerance(&self, key: &str) -> Option<Real> {
        match key {
            "beam_twist_deg" => Some(GRIDSHELL_TWIST_DEG),
            "node_axis_normal_angle_deg" => Some(GRIDSHELL_AXIS_NORMAL_DEG),
            _ => None,
        }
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
