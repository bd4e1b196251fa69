//! The one nonlinear least-squares engine (guided projection), shared by every model.
//!
//! [`engine`] holds the damped Gauss-Newton machinery; each residual family lives in its own
//! file ([`planarity`], [`closeness`], [`fairness`]) and plugs in through
//! [`engine::ResidualFamily`]. [`planarize`] assembles the families of a PQ mesh.

pub mod closeness;
pub mod engine;
pub mod fairness;
pub mod linsolve;
pub mod planarity;
#[doc(hidden)]
pub mod testing;

use crate::math::{Real, Vec3};
use crate::mesh::PolyMesh;
use crate::surfaces::Surface;
use closeness::{BoundarySlide, Closeness, Frame};
use engine::{Engine, ResidualFamily};
use fairness::Fairness;
use planarity::Planarity;
use serde::{Deserialize, Serialize};

/// A sliding boundary vertex whose boundary polyline turns by more than this (radians) is a
/// corner and is held fixed: the boundary curve has no single direction there.
pub const SLIDING_CORNER_ANGLE: Real = std::f64::consts::PI / 6.0;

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
    /// Weight of the rows that keep sliding boundary vertices on the boundary curve.
    pub boundary_weight: Real,
    /// Stop as stalled when the best max planarity has not dropped by the factor
    /// `1 - stall_improvement` over this many iterations.
    pub stall_window: usize,
    /// Relative improvement required per `stall_window` iterations.
    pub stall_improvement: Real,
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
            boundary_weight: 10.0,
            stall_window: 8,
            stall_improvement: 0.05,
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

fn max_planarity(mesh: &PolyMesh, pos: &[Vec3]) -> Real {
    let mut worst: Real = 0.0;
    let mut pts = Vec::with_capacity(8);
    for f in &mesh.faces {
        pts.clear();
        pts.extend(f.iter().map(|&i| pos[i]));
        let p = crate::quality::polygon_planarity(&pts);
        // NaN counts as worst so it can never pass the target.
        worst = if p.is_nan() { Real::INFINITY } else { worst.max(p) };
    }
    worst
}

/// Sliding boundary vertices with their two boundary neighbours; corners and vertices on
/// irregular boundaries are returned as `None` (to be held fixed).
fn sliding_boundary(mesh: &PolyMesh) -> Vec<Option<(usize, usize, usize)>> {
    let mut nb: Vec<Vec<usize>> = vec![Vec::new(); mesh.vertices.len()];
    let mut edges: Vec<(usize, usize)> = mesh.edge_faces().into_iter().filter(|(_, f)| f.len() == 1).map(|(e, _)| e).collect();
    edges.sort_unstable();
    for (a, b) in edges {
        nb[a].push(b);
        nb[b].push(a);
    }
    nb.iter()
        .enumerate()
        .map(|(v, n)| {
            if n.len() != 2 {
                return None;
            }
            let p = &mesh.vertices;
            let (d1, d2) = (p[v] - p[n[0]], p[n[1]] - p[v]);
            let c = d1.dot(&d2) / (d1.norm() * d2.norm());
            (c.is_finite() && c.clamp(-1.0, 1.0).acos() <= SLIDING_CORNER_ANGLE).then_some((v, n[0], n[1]))
        })
        .collect()
}

/// Optimises a quad-dominant polygon mesh toward planar faces, close to `surface` and fair.
///
/// Works in units of the mean edge length (so weights and damping are scale-free), re-estimates
/// face normals and closest surface points before every linearisation, and stops at the
/// planarity target, the iteration limit, or when progress stalls.
pub fn planarize(
    mesh: &PolyMesh,
    surface: &dyn Surface,
    settings: &SolverSettings,
    observer: &mut dyn Observer,
) -> Result<SolveOutcome, SolverError> {
    mesh.validate()?;
    let scale = mesh.mean_edge_length();
    let bbox = mesh.bbox();
    let frame = Frame { origin: (bbox.min + bbox.max) * 0.5, scale };
    let pos: Vec<Vec3> = mesh.vertices.iter().map(|p| frame.to_local(p)).collect();
    let nv = pos.len();
    let boundary = mesh.boundary_vertices();
    let mut fixed = vec![false; nv];
    let mut slide = Vec::new();
    match settings.boundary {
        BoundaryMode::Free => {}
        BoundaryMode::Fixed => fixed.clone_from(&boundary),
        BoundaryMode::Sliding => {
            let has_curve = mesh.vertices.first().is_some_and(|p| surface.closest_boundary_point(p).is_some());
            for (v, s) in sliding_boundary(mesh).into_iter().enumerate() {
                if !boundary[v] {
                    continue;
                }
                match s {
                    Some(t) if has_curve => slide.push(t),
                    _ => fixed[v] = true,
                }
            }
        }
    }
    let mut families: Vec<Box<dyn ResidualFamily + '_>> = vec![
        Box::new(Planarity::new(&mesh.faces)),
        Box::new(Closeness::new(surface, frame, (0..nv).filter(|&v| !fixed[v]).collect(), settings.closeness_weight)),
        Box::new(Fairness::new(mesh.polyline_triples(), settings.fairness_weight, settings.fairness_decay)),
    ];
    if !slide.is_empty() {
        families.push(Box::new(BoundarySlide::new(surface, frame, slide, settings.boundary_weight)));
    }
    let fail = |iteration: usize, e: engine::StepError| SolverError::Factorization { iteration, reason: e.0 };
    let mut eng = Engine::new(families, pos, &fixed).map_err(|e| fail(0, e))?;
    let to_mesh = |eng: &Engine| PolyMesh { vertices: eng.vars.pos.iter().map(|p| frame.to_world(p)).collect(), faces: mesh.faces.clone(), grid: mesh.grid };

    let mut history = Vec::new();
    let mut current = max_planarity(mesh, &eng.vars.pos);
    let mut best_trace = vec![current];
    let mut termination = Termination::MaxIterations;
    if current <= settings.planarity_target {
        termination = Termination::Converged;
    } else {
        let mut t = std::time::Instant::now();
        eng.linearize(0);
        for k in 0..settings.max_iterations {
            let damping = if settings.damping.is_finite() && settings.damping > 0.0 { settings.damping } else { 0.0 };
            eng.step(damping).map_err(|e| fail(k + 1, e))?;
            if eng.vars.pos.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
                return Err(fail(k + 1, engine::StepError("non-finite vertex position".into())));
            }
            current = max_planarity(mesh, &eng.vars.pos);
            let energy = eng.linearize(k + 1);
            let record = IterationRecord { iteration: k + 1, max_planarity: current, energy, seconds: t.elapsed().as_secs_f64() };
            t = std::time::Instant::now();
            observer.on_iteration(&record);
            history.push(record);
            let best = best_trace.last().copied().unwrap_or(Real::INFINITY).min(current);
            best_trace.push(best);
            if current <= settings.planarity_target {
                termination = Termination::Converged;
                break;
            }
            let w = settings.stall_window.max(1);
            if best_trace.len() > w && best > (1.0 - settings.stall_improvement) * best_trace[best_trace.len() - 1 - w] {
                termination = Termination::Stalled;
                break;
            }
        }
    }
    Ok(SolveOutcome { mesh: to_mesh(&eng), history, termination })
}
