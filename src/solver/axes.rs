//! Node axes with vertex positions held fixed: beam twist minimised and spread evenly.
//!
//! The unknowns are the axes alone, one auxiliary 3-block per vertex. Positions enter only
//! through the unit edge directions, so no family touches a vertex block and the engine runs
//! with zero vertex unknowns. Residual families (all at most quadratic, as guided projection
//! wants):
//!
//! - [`Twist`]: built on `r_e = ê·(a_i × a_j)` per edge `(i, j)`, which is `sin(twist)` times
//!   the lengths of the two axes projected normal to the edge (bilinear). With a power `p > 2`
//!   the row is `s_e r_e` with `s_e = (|r_e| / r_max)^((p−2)/2)` and `r_max` the largest
//!   `|r_e|` at the last linearisation (re-estimated in `prepare`), so the iteration minimises
//!   `Σ |r_e|^p` — close to the largest twist — instead of piling the error onto a few nodes as
//!   plain least squares would. The factor `s_e` is differentiated as well (exact Gauss-Newton
//!   on `Σ |r_e|^p / r_max^(p−2)`): that is the reweighted least-squares step shortened by
//!   `2/p`. With `s_e` frozen, each step overshoots by `p/2` and the largest twist oscillates
//!   between two sets of edges instead of falling.
//! - [`UnitAxes`]: `|a|² − 1` (hard). Owns the auxiliaries; before every linearisation it
//!   projects each axis into its allowed plane (if any) and normalises it.
//! - [`AxisSmoothness`]: `a_i − a_j` along edges (soft, small).
//! - [`AxisCloseness`]: `a − t` toward target directions (soft, small): without it, parallel
//!   axes (or axes through one common point) would be a torsion-free but useless answer.

use super::engine::{Engine, ResidualFamily, Rows, Safeguarded, StepError, Var, Vars};
use super::{
    DAMPING_DECREASE, DAMPING_INCREASE, MAX_REJECTED_STEPS, MIN_RETRY_DAMPING, SolverError,
};
use crate::math::{Real, Vec3};
use crate::mesh::{PolyMesh, area_weighted_normals};
use crate::quality::beam_twist;
use serde::{Deserialize, Serialize};

/// Axes shorter than this are not renormalised before a linearisation (they keep their value,
/// so a degenerate iterate cannot produce NaN).
pub const MIN_AXIS_LENGTH: Real = 1e-9;

/// A step that moves no axis by more than this (unit vectors) ends the iteration as converged.
pub const AXIS_STEP_TOLERANCE: Real = 1e-13;

/// Where the axis of each vertex lives: an auxiliary block (optionally confined to a plane
/// through the origin) or a fixed value.
#[derive(Debug, Clone)]
pub struct AxisMap {
    /// Per vertex: auxiliary index of its axis, or `None` when the axis is held fixed.
    pub slot: Vec<Option<u32>>,
    /// Per vertex: the value of a fixed axis (ignored for free ones).
    pub fixed: Vec<Vec3>,
    /// Per auxiliary: unit normal of the plane the axis is confined to. The family reads the
    /// axis as the projection `y − (y·c) c` of the auxiliary `y`.
    pub plane: Vec<Option<Vec3>>,
}

impl AxisMap {
    /// Every vertex free, auxiliary `v` for vertex `v`.
    pub fn all_free(n: usize) -> Self {
        AxisMap {
            slot: (0..n as u32).map(Some).collect(),
            fixed: vec![Vec3::zeros(); n],
            plane: vec![None; n],
        }
    }

    fn project(&self, aux: usize, y: Vec3) -> Vec3 {
        match self.plane[aux] {
            Some(c) => y - c * c.dot(&y),
            None => y,
        }
    }

    /// Current axis of vertex `v`.
    pub fn axis(&self, vars: &Vars, v: usize) -> Vec3 {
        match self.slot[v] {
            Some(k) => self.project(k as usize, vars.aux[k as usize]),
            None => self.fixed[v],
        }
    }
}

/// The twist family: one row per edge with at least one free end.
pub struct Twist {
    map: AxisMap,
    /// Per row: end vertices and unit edge direction.
    edges: Vec<(u32, u32, Vec3)>,
    /// Largest `|r_e|` at the last `prepare` (the scale of the reweighting).
    r_max: Real,
    /// Power `p` of the minimised `Σ |r_e|^p`; 2 is plain least squares.
    pub power: Real,
    /// Weight of every row.
    pub weight: Real,
}

impl Twist {
    /// Rows for the edges `(i, j)` of `positions` that have at least one free axis in `map`.
    pub fn new(map: AxisMap, positions: &[Vec3], edges: &[(usize, usize)], power: Real) -> Self {
        let edges: Vec<(u32, u32, Vec3)> = edges
            .iter()
            .filter(|&&(i, j)| map.slot[i].is_some() || map.slot[j].is_some())
            .map(|&(i, j)| {
                let d = positions[j] - positions[i];
                let l = d.norm();
                let e = if l > 0.0 { d / l } else { Vec3::zeros() };
                (i as u32, j as u32, e)
            })
            .collect();
        Twist {
            r_max: 0.0,
            map,
            edges,
            power,
            weight: 1.0,
        }
    }

    /// The unweighted twist residual `ê·(a_i × a_j)` of row `k`.
    fn raw(&self, vars: &Vars, k: usize) -> Real {
        let (i, j, e) = self.edges[k];
        let ai = self.map.axis(vars, i as usize);
        let aj = self.map.axis(vars, j as usize);
        e.dot(&ai.cross(&aj))
    }

    /// The reweighting factor `s = (|r| / r_max)^((p−2)/2)` of a raw residual `r`, and the
    /// derivative of the row `s r` with respect to `r`, which is `(p/2) s`; `(1, 1)` for
    /// `power <= 2` or before the first `prepare`.
    fn factor(&self, r: Real) -> (Real, Real) {
        if self.power <= 2.0 || !(self.r_max > 0.0 && self.r_max.is_finite()) {
            return (1.0, 1.0);
        }
        let s = (r.abs() / self.r_max).powf(0.5 * (self.power - 2.0));
        (s, 0.5 * self.power * s)
    }

    /// Reweighting factor of every row at `vars`.
    pub fn factors(&self, vars: &Vars) -> Vec<Real> {
        (0..self.edges.len())
            .map(|k| self.factor(self.raw(vars, k)).0)
            .collect()
    }
}

impl ResidualFamily for Twist {
    fn name(&self) -> &'static str {
        "twist"
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        let mut blocks = Vec::with_capacity(2);
        for &(i, j, _) in &self.edges {
            blocks.clear();
            for v in [i, j] {
                if let Some(k) = self.map.slot[v as usize] {
                    blocks.push(Var::Aux(k));
                }
            }
            r.push(&blocks);
        }
        r
    }
    fn prepare(&mut self, vars: &mut Vars) {
        if self.power <= 2.0 {
            return;
        }
        self.r_max = (0..self.edges.len()).fold(0.0, |m: Real, k| m.max(self.raw(vars, k).abs()));
    }
    fn weight(&self, _iteration: usize) -> Real {
        self.weight
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        let mut p = 0;
        for (k, &(i, j, e)) in self.edges.iter().enumerate() {
            let ai = self.map.axis(vars, i as usize);
            let aj = self.map.axis(vars, j as usize);
            let r = e.dot(&ai.cross(&aj));
            let (s, dr) = self.factor(r);
            res[k] = s * r;
            // dr/d a_i = a_j × ê, dr/d a_j = ê × a_i; through a plane projection P: P g.
            for (v, g) in [(i, aj.cross(&e)), (j, e.cross(&ai))] {
                if let Some(a) = self.map.slot[v as usize] {
                    let g = self.map.project(a as usize, g) * dr;
                    jac[3 * p..3 * p + 3].copy_from_slice(g.as_slice());
                    p += 1;
                }
            }
        }
    }
}

/// Unit length of every auxiliary axis (hard), and the owner of the auxiliaries.
pub struct UnitAxes {
    initial: Vec<Vec3>,
    plane: Vec<Option<Vec3>>,
    base: usize,
}

impl UnitAxes {
    /// Auxiliaries starting at `initial`, each confined to its plane (if any).
    pub fn new(initial: Vec<Vec3>, plane: Vec<Option<Vec3>>) -> Self {
        UnitAxes {
            initial,
            plane,
            base: 0,
        }
    }

    fn project(&self, k: usize, y: Vec3) -> Vec3 {
        match self.plane[k] {
            Some(c) => y - c * c.dot(&y),
            None => y,
        }
    }
}

impl ResidualFamily for UnitAxes {
    fn name(&self) -> &'static str {
        "unit_axes"
    }
    fn aux_count(&self) -> usize {
        self.initial.len()
    }
    fn init_aux(&mut self, aux_base: usize, vars: &mut Vars) {
        self.base = aux_base;
        vars.aux[aux_base..aux_base + self.initial.len()].copy_from_slice(&self.initial);
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for k in 0..self.initial.len() {
            r.push(&[Var::Aux((self.base + k) as u32)]);
        }
        r
    }
    fn prepare(&mut self, vars: &mut Vars) {
        for k in 0..self.initial.len() {
            let a = self.project(k, vars.aux[self.base + k]);
            let l = a.norm();
            if l.is_finite() && l > MIN_AXIS_LENGTH {
                vars.aux[self.base + k] = a / l;
            }
        }
    }
    fn weight(&self, _iteration: usize) -> Real {
        1.0
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        for k in 0..self.initial.len() {
            let a = self.project(k, vars.aux[self.base + k]);
            res[k] = a.norm_squared() - 1.0;
            // d/dy |P y|² = 2 Pᵀ P y = 2 P y.
            jac[3 * k..3 * k + 3].copy_from_slice((2.0 * a).as_slice());
        }
    }
}

/// Smoothness `a_i − a_j` (three rows per pair of auxiliaries).
pub struct AxisSmoothness {
    pairs: Vec<(u32, u32)>,
    /// Weight of every row.
    pub weight: Real,
}

impl AxisSmoothness {
    /// Rows for the auxiliary pairs `(i, j)`.
    pub fn new(pairs: Vec<(u32, u32)>, weight: Real) -> Self {
        AxisSmoothness { pairs, weight }
    }
}

impl ResidualFamily for AxisSmoothness {
    fn name(&self) -> &'static str {
        "axis_smoothness"
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for &(i, j) in &self.pairs {
            for _ in 0..3 {
                r.push(&[Var::Aux(i), Var::Aux(j)]);
            }
        }
        r
    }
    fn weight(&self, _iteration: usize) -> Real {
        self.weight
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        jac.iter_mut().for_each(|v| *v = 0.0);
        for (p, &(i, j)) in self.pairs.iter().enumerate() {
            let d = vars.aux[i as usize] - vars.aux[j as usize];
            for c in 0..3 {
                let row = 3 * p + c;
                res[row] = d[c];
                jac[6 * row + c] = 1.0;
                jac[6 * row + 3 + c] = -1.0;
            }
        }
    }
}

/// Closeness `a − t` of auxiliaries to target directions (three rows per auxiliary).
pub struct AxisCloseness {
    targets: Vec<(u32, Vec3)>,
    /// Weight of every row.
    pub weight: Real,
}

impl AxisCloseness {
    /// Rows pulling auxiliary `k` toward `t` for every `(k, t)`.
    pub fn new(targets: Vec<(u32, Vec3)>, weight: Real) -> Self {
        AxisCloseness { targets, weight }
    }
}

impl ResidualFamily for AxisCloseness {
    fn name(&self) -> &'static str {
        "axis_closeness"
    }
    fn rows(&self) -> Rows {
        let mut r = Rows::new();
        for &(k, _) in &self.targets {
            for _ in 0..3 {
                r.push(&[Var::Aux(k)]);
            }
        }
        r
    }
    fn weight(&self, _iteration: usize) -> Real {
        self.weight
    }
    fn evaluate(&self, vars: &Vars, res: &mut [Real], jac: &mut [Real]) {
        jac.iter_mut().for_each(|v| *v = 0.0);
        for (p, &(k, t)) in self.targets.iter().enumerate() {
            let d = vars.aux[k as usize] - t;
            for c in 0..3 {
                let row = 3 * p + c;
                res[row] = d[c];
                jac[3 * row + c] = 1.0;
            }
        }
    }
}

/// Weights and stopping rules of [`optimise_node_axes`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AxisSettings {
    /// Iteration limit (linearisations).
    pub iterations: usize,
    /// Power `p` of the minimised `Σ |twist|^p`: 2 is plain least squares; higher values
    /// approach minimising the largest twist and spread the twist evenly over the beams.
    pub power: Real,
    /// Weight of the rows `a_i − a_j` along every edge, which keep neighbouring axes alike.
    pub smoothness_weight: Real,
    /// Weight of the rows `a − n` toward the area-weighted vertex normals `n`: the larger it
    /// is, the closer the axes stay to the surface normals and the more twist remains (with
    /// zero weight, parallel axes would be a twist-free but useless answer).
    pub normal_weight: Real,
    /// Damping toward the current iterate: `|δ|²` enters the energy with weight `damping²`
    /// (raised automatically after a step that fails to lower the energy).
    pub damping: Real,
    /// Stop once the largest beam twist (radians, design reference definition) is at or below
    /// this.
    pub twist_target: Real,
    /// Stop when the best largest twist has not dropped by the factor `1 − stall_improvement`
    /// over this many iterations.
    pub stall_window: usize,
    /// Relative improvement required per `stall_window` iterations.
    pub stall_improvement: Real,
}

impl Default for AxisSettings {
    fn default() -> Self {
        AxisSettings {
            iterations: 30,
            power: 8.0,
            smoothness_weight: 1e-3,
            normal_weight: 0.5,
            damping: 1e-2,
            twist_target: 1e-9,
            stall_window: 5,
            stall_improvement: 0.01,
        }
    }
}

/// Result of [`optimise_node_axes`].
#[derive(Debug, Clone)]
pub struct AxisOutcome {
    /// Unit axes, one per vertex: the iterate with the smallest largest twist.
    pub axes: Vec<Vec3>,
    /// Largest beam twist (radians) over all edges: `history[0]` for the initial axes,
    /// `history[k]` after iteration `k`.
    pub history: Vec<Real>,
    /// Iterations run.
    pub iterations: usize,
    /// Largest angle (radians) between a returned axis and its area-weighted vertex normal.
    pub max_normal_angle: Real,
}

/// Largest beam twist over `edges` with axes `axis(v)`.
fn max_twist(pos: &[Vec3], edges: &[(usize, usize)], axis: impl Fn(usize) -> Vec3) -> Real {
    edges.iter().fold(0.0, |m: Real, &(i, j)| {
        let t = beam_twist(&pos[i], &pos[j], &axis(i), &axis(j));
        if t.is_nan() { Real::INFINITY } else { m.max(t) }
    })
}

/// What a driven run returns.
struct Run {
    history: Vec<Real>,
    best: Vec<Vec3>,
    iterations: usize,
}

/// Stopping rules of [`drive`].
struct Stop {
    iterations: usize,
    target: Real,
    stall_window: usize,
    stall_improvement: Real,
}

/// Damped Gauss-Newton iteration with the Levenberg-Marquardt safeguard of
/// [`planarize`](super::planarize); `measure` scores the (projected, normalised) auxiliaries
/// after every linearisation and the best-scoring iterate is kept.
fn drive(
    eng: &mut Engine,
    stop: &Stop,
    damping: Real,
    measure: &dyn Fn(&[Vec3]) -> Real,
    advice: &'static str,
) -> Result<Run, SolverError> {
    let fail = |iteration: usize, e: StepError| SolverError::Factorization {
        iteration,
        reason: e.0,
        advice,
    };
    let base = if damping.is_finite() && damping > 0.0 {
        damping
    } else {
        0.0
    };
    let mut damping = base;
    let mut energy = eng.linearize(0);
    let first = measure(&eng.vars.aux);
    let mut history = vec![first];
    let mut best_score = first;
    let mut best = eng.vars.aux.clone();
    let mut best_trace = vec![first];
    let mut k = 0;
    let mut rejected = 0;
    while k < stop.iterations && best_score > stop.target {
        let forced = rejected >= MAX_REJECTED_STEPS;
        let saved = match eng
            .safeguarded_step(damping, energy, k, forced)
            .map_err(|e| fail(k + 1, e))?
        {
            Safeguarded::Accepted(saved) => saved,
            Safeguarded::Rejected => {
                damping = (damping * DAMPING_INCREASE).max(MIN_RETRY_DAMPING);
                rejected += 1;
                continue;
            }
            Safeguarded::NonFinite => {
                return Err(fail(
                    k + 1,
                    StepError("non-finite axis after a step".into()),
                ));
            }
        };
        let moved = eng
            .vars
            .aux
            .iter()
            .zip(&saved.aux)
            .fold(0.0, |m: Real, (a, b)| m.max((a - b).norm()));
        rejected = 0;
        damping = (damping / DAMPING_DECREASE).max(base);
        energy = eng.linearize(k + 1);
        k += 1;
        let score = measure(&eng.vars.aux);
        history.push(score);
        if score < best_score {
            best_score = score;
            best.clone_from(&eng.vars.aux);
        }
        best_trace.push(best_score);
        let w = stop.stall_window.max(1);
        let stalled = best_trace.len() > w
            && best_score > (1.0 - stop.stall_improvement) * best_trace[best_trace.len() - 1 - w];
        if moved <= AXIS_STEP_TOLERANCE || stalled {
            break;
        }
    }
    Ok(Run {
        history,
        best,
        iterations: k,
    })
}

/// Unit copy of `a`, or `fallback` when `a` is zero or not finite.
fn unit_or(a: &Vec3, fallback: Vec3) -> Vec3 {
    let l = a.norm();
    if l.is_finite() && l > MIN_AXIS_LENGTH {
        a / l
    } else {
        fallback
    }
}

/// Optimises the node axes of any polygon mesh (triangles, non-planar quads, …) with the
/// vertex positions fixed: minimises `Σ |twist_e|^p` over all edges (see the module
/// documentation) while keeping the axes unit, smooth and near the area-weighted vertex
/// normals. `initial` gives one starting axis per vertex (zero or non-finite entries start at
/// the area-weighted normal). Returns the iterate with the smallest largest twist.
pub fn optimise_node_axes(
    mesh: &PolyMesh,
    initial: &[Vec3],
    settings: &AxisSettings,
) -> Result<AxisOutcome, SolverError> {
    mesh.validate()?;
    let nv = mesh.vertices.len();
    if initial.len() != nv {
        return Err(SolverError::BadInput(format!(
            "{} initial axes for {nv} vertices; give one axis per vertex",
            initial.len()
        )));
    }
    let normals = area_weighted_normals(mesh);
    let start: Vec<Vec3> = initial
        .iter()
        .zip(&normals)
        .map(|(a, n)| unit_or(a, *n))
        .collect();
    let edges = mesh.edges();
    let mut families: Vec<Box<dyn ResidualFamily>> = vec![
        Box::new(UnitAxes::new(start, vec![None; nv])),
        Box::new(Twist::new(
            AxisMap::all_free(nv),
            &mesh.vertices,
            &edges,
            settings.power,
        )),
    ];
    if settings.smoothness_weight > 0.0 {
        families.push(Box::new(AxisSmoothness::new(
            edges.iter().map(|&(i, j)| (i as u32, j as u32)).collect(),
            settings.smoothness_weight,
        )));
    }
    if settings.normal_weight > 0.0 {
        families.push(Box::new(AxisCloseness::new(
            normals
                .iter()
                .enumerate()
                .map(|(v, n)| (v as u32, *n))
                .collect(),
            settings.normal_weight,
        )));
    }
    let mut eng =
        Engine::new(families, Vec::new(), &[]).map_err(|e| SolverError::Factorization {
            iteration: 0,
            reason: e.0,
            advice: AXES_ADVICE,
        })?;
    let pos = &mesh.vertices;
    let measure = |aux: &[Vec3]| max_twist(pos, &edges, |v| aux[v]);
    let stop = Stop {
        iterations: settings.iterations,
        target: settings.twist_target,
        stall_window: settings.stall_window,
        stall_improvement: settings.stall_improvement,
    };
    let run = drive(
        &mut eng,
        &stop,
        settings.damping * settings.damping,
        &measure,
        AXES_ADVICE,
    )?;
    let axes: Vec<Vec3> = run
        .best
        .iter()
        .zip(&normals)
        .map(|(a, n)| unit_or(a, *n))
        .collect();
    let max_normal_angle = axes.iter().zip(&normals).fold(0.0, |m: Real, (a, n)| {
        m.max(a.cross(n).norm().atan2(a.dot(n)))
    });
    Ok(AxisOutcome {
        axes,
        history: run.history,
        iterations: run.iterations,
        max_normal_angle,
    })
}

/// How a vertex's axis may move in [`minimise_twist`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AxisFreedom {
    /// Held at its initial value.
    Fixed,
    /// Free within the plane through the origin with this unit normal.
    Plane(Vec3),
    /// Free in every direction.
    Free,
}

/// What to change when the node-axis system cannot be factored.
const AXES_ADVICE: &str =
    "raise `axes.damping` or `axes.normal_weight` (both keep the system definite)";
/// What to do when the boundary-axis system cannot be factored (no job key sets it).
const TWIST_ADVICE: &str =
    "the layout's boundary leaves the axes undetermined; check it for degenerate faces or edges";

/// Iteration limit of [`minimise_twist`].
pub const TWIST_ITERATIONS: usize = 40;
/// Damping of [`minimise_twist`] (weight of `|δ|²`); the closeness term keeps the system
/// positive definite, so it only needs to absorb round-off.
pub const TWIST_DAMPING: Real = 1e-12;

/// Least-squares beam twist `Σ (ê·(a_i × a_j))²` over the edges with at least one non-fixed
/// axis, each axis moving within its [`AxisFreedom`] and pulled toward its initial value with
/// `closeness_weight` (a tie-breaker where the twist leaves freedom). Returns unit axes, every
/// confined axis exactly in its plane, oriented to the side of its initial value.
pub fn minimise_twist(
    mesh: &PolyMesh,
    initial: &[Vec3],
    freedom: &[AxisFreedom],
    closeness_weight: Real,
) -> Result<Vec<Vec3>, SolverError> {
    let nv = mesh.vertices.len();
    if initial.len() != nv || freedom.len() != nv {
        return Err(SolverError::BadInput(format!(
            "{} axes and {} freedoms for {nv} vertices",
            initial.len(),
            freedom.len()
        )));
    }
    let mut map = AxisMap {
        slot: vec![None; nv],
        fixed: initial.to_vec(),
        plane: Vec::new(),
    };
    let mut start = Vec::new();
    let mut owner = Vec::new();
    for v in 0..nv {
        let plane = match freedom[v] {
            AxisFreedom::Fixed => continue,
            AxisFreedom::Plane(c) => Some(unit_or(&c, Vec3::zeros())),
            AxisFreedom::Free => None,
        };
        map.slot[v] = Some(start.len() as u32);
        map.plane.push(plane);
        let a = match plane {
            Some(c) => initial[v] - c * c.dot(&initial[v]),
            None => initial[v],
        };
        start.push(unit_or(&a, initial[v]));
        owner.push(v);
    }
    let mut out = initial.to_vec();
    if start.is_empty() {
        return Ok(out);
    }
    let edges = mesh.edges();
    let twist = Twist::new(map.clone(), &mesh.vertices, &edges, 2.0);
    let closeness = AxisCloseness::new(
        start
            .iter()
            .enumerate()
            .map(|(k, a)| (k as u32, *a))
            .collect(),
        closeness_weight,
    );
    let families: Vec<Box<dyn ResidualFamily>> = vec![
        Box::new(UnitAxes::new(start.clone(), map.plane.clone())),
        Box::new(twist),
        Box::new(closeness),
    ];
    let mut eng =
        Engine::new(families, Vec::new(), &[]).map_err(|e| SolverError::Factorization {
            iteration: 0,
            reason: e.0,
            advice: TWIST_ADVICE,
        })?;
    let touched: Vec<(usize, usize)> = edges
        .iter()
        .copied()
        .filter(|&(i, j)| map.slot[i].is_some() || map.slot[j].is_some())
        .collect();
    let pos = &mesh.vertices;
    let measure = |aux: &[Vec3]| {
        max_twist(pos, &touched, |v| match map.slot[v] {
            Some(k) => aux[k as usize],
            None => map.fixed[v],
        })
    };
    let stop = Stop {
        iterations: TWIST_ITERATIONS,
        target: 0.0,
        stall_window: TWIST_ITERATIONS,
        stall_improvement: 0.0,
    };
    let run = drive(&mut eng, &stop, TWIST_DAMPING, &measure, TWIST_ADVICE)?;
    for (k, &v) in owner.iter().enumerate() {
        let y = run.best[k];
        let a = match map.plane[k] {
            Some(c) => y - c * c.dot(&y),
            None => y,
        };
        let a = unit_or(&a, start[k]);
        out[v] = if a.dot(&initial[v]) < 0.0 { -a } else { a };
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::engine::jacobian_fd_error;
    use crate::solver::testing::Rng;

    fn random_axes(n: usize, seed: u64) -> Vec<Vec3> {
        let mut rng = Rng::new(seed);
        (0..n)
            .map(|_| (Vec3::z() + 0.4 * rng.vec()) * (1.0 + 0.2 * rng.next_f64()))
            .collect()
    }

    /// A jittered, triangulated height field on an `n × n` grid of unit spacing.
    fn tri_mesh(n: usize, seed: u64) -> PolyMesh {
        let mut rng = Rng::new(seed);
        let mut m = PolyMesh::from_grid(n, n, |r, c| {
            let (x, y) = (c as Real, r as Real);
            Vec3::new(x, y, 2.0 * (0.3 * x).sin() * (0.25 * y).cos())
        });
        for p in m.vertices.iter_mut() {
            let j = rng.vec();
            *p += Vec3::new(0.15 * j.x, 0.15 * j.y, 0.05 * j.z);
        }
        m.faces = m
            .faces
            .iter()
            .flat_map(|q| [vec![q[0], q[1], q[2]], vec![q[0], q[2], q[3]]])
            .collect();
        m.grid = None;
        m
    }

    fn vars_with(aux: Vec<Vec3>) -> Vars {
        Vars {
            pos: Vec::new(),
            aux,
        }
    }

    #[test]
    fn twist_jacobian_matches_finite_differences() {
        let m = tri_mesh(3, 1);
        let nv = m.vertices.len();
        let edges = m.edges();
        // Plain, reweighted, and with fixed and plane-confined ends.
        let mut map = AxisMap::all_free(nv);
        let mut fam = Twist::new(map.clone(), &m.vertices, &edges, 2.0);
        let mut vars = vars_with(random_axes(nv, 2));
        assert!(jacobian_fd_error(&fam, &vars, 1e-6) < 1e-8);
        fam.power = 8.0;
        fam.prepare(&mut vars);
        assert!(fam.factors(&vars).iter().any(|&f| f < 0.5));
        let err = jacobian_fd_error(&fam, &vars, 1e-6);
        assert!(err < 1e-8, "{err}");
        fam.power = 5.0;
        let err = jacobian_fd_error(&fam, &vars, 1e-6);
        assert!(err < 1e-8, "{err}");

        let mut rng = Rng::new(3);
        let mut next = 0u32;
        map.plane.clear();
        for v in 0..nv {
            match v % 3 {
                0 => {
                    map.slot[v] = None;
                    map.fixed[v] = Vec3::z() + 0.3 * rng.vec();
                }
                1 => {
                    map.slot[v] = Some(next);
                    map.plane.push(Some(rng.vec().normalize()));
                    next += 1;
                }
                _ => {
                    map.slot[v] = Some(next);
                    map.plane.push(None);
                    next += 1;
                }
            }
        }
        let fam = Twist::new(map, &m.vertices, &edges, 2.0);
        let vars = vars_with(random_axes(next as usize, 4));
        let err = jacobian_fd_error(&fam, &vars, 1e-6);
        assert!(err < 1e-8, "{err}");
    }

    #[test]
    fn unit_smoothness_closeness_jacobians_match_finite_differences() {
        let n = 6;
        let mut rng = Rng::new(5);
        let planes: Vec<Option<Vec3>> = (0..n)
            .map(|k| (k % 2 == 0).then(|| rng.vec().normalize()))
            .collect();
        let mut unit = UnitAxes::new(random_axes(n, 6), planes);
        let mut vars = vars_with(vec![Vec3::zeros(); n]);
        unit.init_aux(0, &mut vars);
        assert!(jacobian_fd_error(&unit, &vars, 1e-6) < 1e-8);
        let smooth = AxisSmoothness::new(vec![(0, 1), (1, 2), (4, 0), (5, 3)], 0.3);
        assert!(jacobian_fd_error(&smooth, &vars, 1e-6) < 1e-8);
        let close = AxisCloseness::new((0..n as u32).map(|k| (k, rng.vec())).collect(), 0.2);
        assert!(jacobian_fd_error(&close, &vars, 1e-6) < 1e-8);
        // Guided projection: after `prepare` every axis is unit and in its plane.
        unit.prepare(&mut vars);
        for (k, a) in vars.aux.iter().enumerate() {
            assert!((a.norm() - 1.0).abs() < 1e-14);
            if let Some(c) = unit.plane[k] {
                assert!(a.dot(&c).abs() < 1e-14);
            }
        }
    }

    /// With no vertex unknowns at all, one engine step equals a dense solve of the damped
    /// normal equations over the auxiliaries.
    #[test]
    fn vertex_free_engine_step_matches_dense_solve() {
        let m = tri_mesh(2, 7);
        let nv = m.vertices.len();
        let edges = m.edges();
        let start = random_axes(nv, 8);
        let normals = area_weighted_normals(&m);
        let fams: Vec<Box<dyn ResidualFamily>> = vec![
            Box::new(UnitAxes::new(start.clone(), vec![None; nv])),
            Box::new(Twist::new(AxisMap::all_free(nv), &m.vertices, &edges, 2.0)),
            Box::new(AxisSmoothness::new(
                edges.iter().map(|&(i, j)| (i as u32, j as u32)).collect(),
                0.1,
            )),
            Box::new(AxisCloseness::new(
                normals
                    .iter()
                    .enumerate()
                    .map(|(v, n)| (v as u32, *n))
                    .collect(),
                0.05,
            )),
        ];
        let mut eng = Engine::new(fams, Vec::new(), &[]).unwrap();
        assert_eq!(eng.reduced_size(), 3 * nv);
        eng.evaluate(0);
        let before = eng.vars.clone();
        let n = 3 * nv;
        let damping = 1e-3;
        let col = |b: Var| match b {
            Var::Aux(k) => 3 * k as usize,
            Var::Vertex(_) => panic!("vertex block in an axis family"),
        };
        let (a, g) = crate::solver::engine::dense_system(&eng, &before, 0, n, damping, col);
        let dx = a.lu().solve(&g).unwrap();
        eng.step(damping).unwrap();
        let mut worst: Real = 0.0;
        for i in 0..n {
            let got = eng.vars.aux[i / 3][i % 3] - before.aux[i / 3][i % 3];
            worst = worst.max((got - dx[i]).abs());
        }
        assert!(worst < 1e-12, "{worst}");
    }

    fn twist_stats(m: &PolyMesh, axes: &[Vec3]) -> (Real, Real) {
        let e = m.edges();
        let t: Vec<Real> = e
            .iter()
            .map(|&(i, j)| beam_twist(&m.vertices[i], &m.vertices[j], &axes[i], &axes[j]))
            .collect();
        let s = crate::quality::Stats::of(&t);
        (s.max, s.mean)
    }

    #[test]
    fn optimised_axes_halve_the_largest_twist_of_a_triangle_mesh() {
        let m = tri_mesh(20, 11);
        let normals = area_weighted_normals(&m);
        let out = optimise_node_axes(&m, &normals, &AxisSettings::default()).unwrap();
        let before = twist_stats(&m, &normals);
        let after = twist_stats(&m, &out.axes);
        println!(
            "{} triangles: max twist {:.3}° -> {:.3}° (mean {:.3}° -> {:.3}°), {} iterations, \
             largest axis-normal angle {:.3}°",
            m.faces.len(),
            before.0.to_degrees(),
            after.0.to_degrees(),
            before.1.to_degrees(),
            after.1.to_degrees(),
            out.iterations,
            out.max_normal_angle.to_degrees()
        );
        assert!(after.0 <= 0.5 * before.0, "{before:?} {after:?}");
        assert_eq!(out.history.len(), out.iterations + 1);
        assert!((out.history[0] - before.0).abs() < 1e-12);
        assert!(out.axes.iter().all(|a| (a.norm() - 1.0).abs() < 1e-12));
    }

    #[test]
    fn settings_read_from_toml_with_defaults_and_reject_unknown_keys() {
        let s: AxisSettings = toml::from_str("power = 6\nnormal_weight = 0.1").unwrap();
        assert_eq!(s.power, 6.0);
        assert_eq!(s.normal_weight, 0.1);
        assert_eq!(s.iterations, AxisSettings::default().iterations);
        assert!(toml::from_str::<AxisSettings>("powr = 6").is_err());
    }

    #[test]
    fn wrong_number_of_initial_axes_is_an_error() {
        let m = tri_mesh(2, 1);
        let r = optimise_node_axes(&m, &[Vec3::z()], &AxisSettings::default());
        assert!(matches!(r, Err(SolverError::BadInput(_))), "{r:?}");
    }

    #[test]
    #[ignore = "timing at 20,000 triangles; run with --ignored --nocapture"]
    fn timing_20k_triangles() {
        let m = tri_mesh(100, 12);
        let normals = area_weighted_normals(&m);
        let t = std::time::Instant::now();
        let out = optimise_node_axes(&m, &normals, &AxisSettings::default()).unwrap();
        let secs = t.elapsed().as_secs_f64();
        println!(
            "{} triangles, {} vertices: {secs:.2} s, {} iterations, max twist {:.3}° -> {:.3}°",
            m.faces.len(),
            m.vertices.len(),
            out.iterations,
            out.history[0].to_degrees(),
            twist_stats(&m, &out.axes).0.to_degrees()
        );
    }
}
