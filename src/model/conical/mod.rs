//! `kind = "conical"`: planar quads whose vertex stars touch a cone, so an exact offset layer
//! at `model.conical.offset` (or `model.offset`) exists and beams between interior nodes are
//! free of torsion; node axes are the cone axes; web plates between the layers.
//!
//! Generated layouts are trimmed to the design boundary like `pq` layouts. A trimmed panel
//! keeps its plane, and a new vertex lies on a net edge shared by two trimmed panels (or, at
//! a corner of the boundary, inside one panel): any node axis in the bisector plane of its
//! two panels keeps the offset exact there, and `fabricate::axes::cone_axes` chooses it for
//! the least twist of the boundary beams. Pockets the net leaves bare are not filled: a fill
//! triangle meets the net's quads at vertices of more than three planes that touch no common
//! cone, so neither the exact offset nor the torsion-free beams would hold there. Bare area
//! shows in the coverage figure, checked at its default like `pq`.

use super::kind::Kind;
use crate::math::Real;
use crate::mesh::PolyMesh;
use crate::quality::{self, Stats};
use crate::solver::{MeshProblem, SolverSettings};

/// The conical model.
pub struct Conical;

/// Beam twist tolerance of conical models when the job sets none (design bar: 0.001°).
pub const CONICAL_TWIST_DEG: Real = 1e-3;

/// Conical defect statistics over the interior vertices of valence 4 (`None` without any).
pub fn conical_stats(mesh: &PolyMesh) -> Option<Stats> {
    let d: Vec<Real> = quality::conical_defects(mesh).iter().map(|d| d.1).collect();
    (!d.is_empty()).then(|| Stats::of(&d))
}

impl Kind for Conical {
    fn name(&self) -> &'static str {
        "conical"
    }
    fn trims_boundary(&self) -> bool {
        true
    }
    fn fills_pockets(&self) -> bool {
        false
    }
    fn problem(&self, mesh: &PolyMesh, settings: &SolverSettings) -> MeshProblem<'static> {
        crate::solver::conical::conical_problem(mesh, settings)
    }
    fn model_figures(&self, mesh: &PolyMesh) -> Vec<(&'static str, Stats)> {
        vec![("conical_defect", conical_stats(mesh).unwrap_or_default())]
    }
    fn model_figure_names(&self) -> &'static [&'static str] {
        &["conical_defect"]
    }
    fn default_tolerance(&self, key: &str) -> Option<Real> {
        (key == "beam_twist_deg").then_some(CONICAL_TWIST_DEG)
    }
    fn always_beams(&self) -> bool {
        true
    }
    fn has_offset(&self) -> bool {
        true
    }
}
