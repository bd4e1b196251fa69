//! Model kinds: what each `model.kind` builds, declared in one place.
//!
//! Every kind lives in its own module (`model::pq`, `model::conical`, `model::gridshell`) and
//! implements [`Kind`]: how its layout is made, which problem the solver solves (constraint
//! families and named convergence targets), which figures it reports, and what is fabricated
//! from it. The pipeline asks [`of`] once for the job's kind and drives it through this trait;
//! it never compares kinds itself. Every kind, the strip models too, declares its name and
//! figures through [`Declared`] ([`declared`]).

use crate::job::{Job, ModelKind};
use crate::math::Real;
use crate::mesh::PolyMesh;
use crate::quality::Stats;
use crate::solver::{MeshProblem, SolverSettings};

/// Which mesh a planarity preview shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PreviewMesh {
    /// The layout before optimisation.
    Initial,
    /// The result.
    Result,
}

/// A model kind built as a polygon mesh (planar panels, beams on its edges).
pub trait Kind: Sync {
    /// The name in job files and the report (`pq`, `conical`, ...).
    fn name(&self) -> &'static str;

    // Layout.

    /// `true`: a design mesh is the layout as given (no fit, no generated layout); a built-in
    /// surface gets one level of the generated layout.
    fn design_mesh_is_layout(&self) -> bool {
        false
    }
    /// `true`: generated layouts on built-in surfaces reach past the design boundary and are
    /// trimmed to it (so coverage is checked by default).
    fn trims_boundary(&self) -> bool {
        false
    }
    /// `true`: what a trimmed net leaves bare inside the boundary is filled with flat
    /// triangles (`model::fill`, `model::bays`); `false`: it stays bare and shows in coverage.
    fn fills_pockets(&self) -> bool {
        true
    }

    // Problem.

    /// `false`: the layout is built as laid out, without shape optimisation (any polygons).
    fn optimises_shape(&self) -> bool {
        true
    }
    /// The solver problem of `mesh`: constraint families beyond planarity, closeness and
    /// fairness, and the named convergence targets.
    fn problem(&self, mesh: &PolyMesh, settings: &SolverSettings) -> MeshProblem<'static>;
    /// Figures of a mesh of this kind beyond the common mesh figures (planarity, angle-sum
    /// defect, fairness, closeness).
    fn model_figures(&self, _mesh: &PolyMesh) -> Vec<(&'static str, Stats)> {
        Vec::new()
    }
    /// Names of the figures [`Kind::model_figures`] gives.
    fn model_figure_names(&self) -> &'static [&'static str] {
        &[]
    }
    /// Tolerance of the job key `key` when the job sets none (beyond the job's own defaults).
    fn default_tolerance(&self, _key: &str) -> Option<Real> {
        None
    }

    // Fabrication.

    /// `true`: beams are laid out even without a `[beams]` table.
    fn always_beams(&self) -> bool {
        false
    }
    /// `true`: node axes are cone axes and an exact offset layer with web plates is made.
    fn has_offset(&self) -> bool {
        false
    }
    /// The planarity previews: file name, which mesh, title.
    fn planarity_previews(&self) -> &'static [(&'static str, PreviewMesh, &'static str)] {
        &[
            (
                "previews/planarity-before.png",
                PreviewMesh::Initial,
                "PLANARITY BEFORE OPTIMISATION",
            ),
            (
                "previews/planarity-after.png",
                PreviewMesh::Result,
                "PLANARITY AFTER OPTIMISATION",
            ),
        ]
    }

    /// How a run of this kind reads the top-level job table `table` (see [`TableUse`]): the
    /// beam tables only where beams are laid out, `[axes]` only where node axes are optimised
    /// (cone axes are not).
    fn table_use(&self, table: &str) -> TableUse {
        match table {
            "axes" if self.has_offset() => TableUse::Unread,
            "nc1" | "axes" if !self.always_beams() => TableUse::With("beams"),
            _ => TableUse::Read,
        }
    }

    /// Whether a run of `job` reports figure `name` (a tolerance the job sets for a figure it
    /// does not report is an error).
    fn reports(&self, name: &str, job: &Job) -> bool {
        let beams = job.beams.is_some() || self.always_beams();
        match name {
            "planarity" | "closeness" | "angle_sum_defect" | "fairness" => true,
            "beam_twist_deg" | "beam_clash_mm" | "node_axis_normal_angle_deg" => beams,
            "offset_error" | "offset_normal_angle_deg" => self.has_offset(),
            other => self.model_figure_names().contains(&other),
        }
    }
}

/// What every `model.kind` declares, polygon mesh or strip model: its name, the figures it
/// reports (the job reader refuses a tolerance for any other) and whether a design mesh is
/// fitted for it. Mesh kinds declare it through [`Kind`]; the strip models in their own modules
/// (`model::dstrip::Dstrip`, `model::ruled::Ruled`).
pub trait Declared: Sync {
    /// The name in job files and the report.
    fn name(&self) -> &'static str;
    /// Whether a run of `job` reports figure `name`.
    fn reports(&self, name: &str, job: &Job) -> bool;
    /// `true`: a design mesh given without `model.init` is fitted by a smooth surface and the
    /// layout is generated on the fit; `false`: the mesh itself is the layout.
    fn fits_design_mesh(&self, _mesh: &PolyMesh) -> bool {
        true
    }
    /// How a run of this kind reads the top-level job table `table` (`solver`,
    /// `fabrication`, `beams`, `axes`, `nc1`, ...): a table a kind never reads is refused
    /// when the job is read, rather than silently ignored.
    fn table_use(&self, table: &str) -> TableUse;
}

/// How a model kind reads a top-level table of the job file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableUse {
    /// Read (even partly: a route that reads one key of it uses the table).
    Read,
    /// Read only when the job also has the named table (`[axes]` of a `pq` job with `[beams]`).
    With(&'static str),
    /// Never read by this kind.
    Unread,
}

/// Every `model.kind`, in the order the messages list them.
pub const ALL_KINDS: [ModelKind; 5] = [
    ModelKind::Pq,
    ModelKind::Conical,
    ModelKind::Gridshell,
    ModelKind::Dstrip,
    ModelKind::Ruled,
];

/// The kinds that read `table`, for a message: `pq (with [beams]), conical, gridshell`.
pub fn kinds_reading(table: &str) -> String {
    ALL_KINDS
        .iter()
        .filter_map(|&k| {
            let d = declared(k);
            match d.table_use(table) {
                TableUse::Read => Some(d.name().to_string()),
                TableUse::With(other) => Some(format!("{} (with [{other}])", d.name())),
                TableUse::Unread => None,
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

impl<T: Kind> Declared for T {
    fn name(&self) -> &'static str {
        Kind::name(self)
    }
    fn reports(&self, name: &str, job: &Job) -> bool {
        Kind::reports(self, name, job)
    }
    fn fits_design_mesh(&self, mesh: &PolyMesh) -> bool {
        !self.design_mesh_is_layout() && !mesh.is_quad()
    }
    fn table_use(&self, table: &str) -> TableUse {
        Kind::table_use(self, table)
    }
}

/// The declaration of a job's `model.kind`, every kind's. The one place that maps kinds to
/// their modules, with [`of`] for the mesh kinds.
pub fn declared(kind: ModelKind) -> &'static dyn Declared {
    match kind {
        ModelKind::Pq => &super::pq::Pq,
        ModelKind::Conical => &super::conical::Conical,
        ModelKind::Gridshell => &super::gridshell::Gridshell,
        ModelKind::Dstrip => &super::dstrip::Dstrip,
        ModelKind::Ruled => &super::ruled::Ruled,
    }
}

/// The mesh kind of a job's `model.kind` (`None`: a strip model, which is no polygon mesh).
pub fn of(kind: ModelKind) -> Option<&'static dyn Kind> {
    match kind {
        ModelKind::Pq => Some(&super::pq::Pq),
        ModelKind::Conical => Some(&super::conical::Conical),
        ModelKind::Gridshell => Some(&super::gridshell::Gridshell),
        ModelKind::Dstrip | ModelKind::Ruled => None,
    }
}
