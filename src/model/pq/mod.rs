//! `kind = "pq"`: planar-quad meshes, optimised toward planar faces; generated layouts on
//! built-in surfaces are trimmed to the design boundary; beams only with a `[beams]` table.

use super::kind::Kind;
use crate::mesh::PolyMesh;
use crate::solver::{MeshProblem, SolverSettings};

/// The planar-quad model.
pub struct Pq;

impl Kind for Pq {
    fn name(&self) -> &'static str {
        "pq"
    }
    fn trims_boundary(&self) -> bool {
        true
    }
    fn problem(&self, _mesh: &PolyMesh, settings: &SolverSettings) -> MeshProblem<'static> {
        MeshProblem::planar(settings)
    }
}
