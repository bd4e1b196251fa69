//! The one nonlinear least-squares engine (guided projection), shared by every model.
//!
//! Interface stub: the engine is filled in by the solver work.

use crate::math::Real;
use crate::mesh::PolyMesh;
use crate::surfaces::Surface;
use serde::{Deserialize, Serialize};

/// How boundary vertices may move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum BoundaryMode {
    /// Boundary vertices move like interior ones (still pulled toward the surface).
    #[default]
    Free,
    /// Boundary vertices stay where they are.
    Fixed,
    /// Boundary vertices slide along the design surface's boundary curve.
    Sliding,
}

/// Weights, damping and stopping rules of a planarization run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSettings {
    /// Iteration limit.
    pub max_iterations: usize,
    /// Stop once the max planarity is at or below this.
    pub planarity_target: Real,
    /// Weight of the closeness term (tangent-plane distance to the closest surface point).
    pub closeness_weight: Real,
    /// Initial weight of the fairness term.
    pub fairness_weight: Real,
    /// Factor applied to the fairness weight after each iteration.
    pub fairness_decay: Real,
    /// Damping toward the current iterate, in units of the mean edge length.
    pub damping: Real,
    /// Boundary handling.
    pub boundary: BoundaryMode,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            max_iterations: 60,
            planarity_target: 2e-6,
            closeness_weight: 0.1,
            fairness_weight: 1e-3,
            fairness_decay: 0.8,
            damping: 0.05,
            boundary: BoundaryMode::Free,
        }
    }
}

/// One line of the convergence history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// 1-based iteration number within its level.
    pub iteration: usize,
    /// Largest planarity residual after the iteration (DESIGN.md definition).
    pub max_planarity: Real,
    /// Total weighted energy after the iteration.
    pub energy: Real,
    /// Wall time of the iteration in seconds.
    pub seconds: Real,
}

/// Why the iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The planarity target was reached.
    Converged,
    /// The iteration limit was reached first.
    MaxIterations,
    /// Progress stopped before the target was reached.
    Stalled,
}

/// Result of a solve.
#[derive(Debug, Clone)]
pub struct SolveOutcome {
    /// The optimised mesh (same topology as the input).
    pub mesh: PolyMesh,
    /// Per-iteration history.
    pub history: Vec<IterationRecord>,
    /// Why it stopped.
    pub termination: Termination,
}

/// Receives progress; the library never prints.
pub trait Observer {
    /// Called after every iteration.
    fn on_iteration(&mut self, record: &IterationRecord);
}

/// An observer that ignores everything.
pub struct Silent;
impl Observer for Silent {
    fn on_iteration(&mut self, _: &IterationRecord) {}
}

/// Errors of the solver stage.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    /// The linear system could not be factored (e.g. not positive definite).
    #[error("the linearised system could not be factored at iteration {iteration}: {reason}")]
    Factorization { iteration: usize, reason: String },
    /// The mesh is unusable for this solver.
    #[error("{0}")]
    BadMesh(#[from] crate::mesh::MeshError),
}

/// Optimises a quad-dominant polygon mesh toward planar faces, close to `surface` and fair.
pub fn planarize(
    mesh: &PolyMesh,
    _surface: &dyn Surface,
    _settings: &SolverSettings,
    _observer: &mut dyn Observer,
) -> Result<SolveOutcome, SolverError> {
    Ok(SolveOutcome { mesh: mesh.clone(), history: Vec::new(), termination: Termination::MaxIterations })
}
