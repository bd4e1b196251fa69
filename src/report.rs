//! The run report: plain data that `report.json` serialises and `report.html` renders.

use crate::math::Real;
use crate::quality::Stats;
use crate::solver::IterationRecord;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A figure that missed its tolerance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Miss {
    /// Figure name (e.g. `planarity`).
    pub figure: String,
    /// Which statistic was checked (`max` or `mean`).
    pub statistic: String,
    /// Measured value.
    pub value: Real,
    /// Required value.
    pub tolerance: Real,
}

/// One optimisation level (coarse-to-fine).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Level {
    /// 0-based level (0 = coarsest).
    pub level: usize,
    /// Faces at this level.
    pub faces: usize,
    /// Per-iteration history.
    pub history: Vec<IterationRecord>,
    /// Why the solver stopped (`converged`, `max_iterations`, `stalled`).
    pub termination: String,
}

/// One stock sheet of the nesting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SheetSummary {
    /// 1-based sheet number as labelled on the cut sheet.
    pub sheet: usize,
    /// Sheet width in the job's unit.
    pub width: Real,
    /// Sheet height in the job's unit.
    pub height: Real,
    /// Number of parts on the sheet.
    pub parts: usize,
    /// Part area over sheet area.
    pub utilisation: Real,
}

/// One row of the panel table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PanelSummary {
    /// Panel ID (`P-<row>-<col>` or `P-<index>`).
    pub id: String,
    /// Face index in `model.obj`.
    pub face: usize,
    /// Cut area.
    pub area: Real,
    /// Planarity of the 3D face.
    pub planarity: Real,
    /// Largest distance of a 3D face corner from the flat panel's plane.
    pub flatten_deviation: Real,
    /// Sheet number.
    pub sheet: usize,
}

/// What the beam layout stage built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct StructureSummary {
    /// How the node axes were chosen.
    pub axes: String,
    /// Number of nodes (mesh vertices).
    pub nodes: usize,
    /// Number of beams (mesh edges).
    pub beams: usize,
    /// Beam section `h x w` in mm.
    pub section: String,
    /// Face distance of the offset layer in mm, when one was made.
    pub offset_mm: Option<Real>,
    /// Stock sheets used by the beam web plates.
    pub web_sheets: usize,
    /// Web plate area over sheet area.
    pub web_utilisation: Real,
    /// Things the engineer should know (unconstrained vertices and the like).
    pub notes: Vec<String>,
}

/// What trimming the boundary panels did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TrimSummary {
    /// The curtain the panels were cut by (`vertical` or `surface normals`).
    pub curtain: String,
    /// Panels cut by the boundary (their `n_vertices` may differ from 4).
    pub cut: usize,
    /// Panels of the extended net left out because they lay outside the boundary.
    pub outside: usize,
    /// Cut pieces left out because their area was below `model.min_panel_fraction`.
    pub slivers: usize,
    /// Total area of those pieces, mm².
    pub sliver_area_mm2: Real,
    /// Flat triangles added over pockets the net left bare inside the boundary (around
    /// umbilics, where a principal net cannot be regular).
    pub fill_triangles: usize,
    /// Their total area, mm².
    pub fill_area_mm2: Real,
}

/// Everything a run reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Report {
    /// Tool name and version.
    pub tool: String,
    /// Job name (file stem, or `default`).
    pub job: String,
    /// Model kind (`pq`, ...).
    pub model: String,
    /// Length unit of all outputs (`mm`).
    pub units: String,
    /// Description of the design surface.
    pub surface: String,
    /// Vertices of the final model.
    pub vertices: usize,
    /// Faces of the final model.
    pub faces: usize,
    /// Quality figures of the final model, by name.
    pub figures: BTreeMap<String, Stats>,
    /// Quality figures of the initial mesh (before optimisation), by name.
    pub initial_figures: BTreeMap<String, Stats>,
    /// Tolerances set by the job: key `<figure>` means the max, `<figure>_mean` the mean.
    pub tolerances: BTreeMap<String, Real>,
    /// Figures that missed a tolerance.
    pub misses: Vec<Miss>,
    /// True when no tolerance was missed.
    pub ok: bool,
    /// Same as `ok`: outputs of a failed run are marked not for fabrication.
    pub for_fabrication: bool,
    /// Optimisation levels, coarse to fine.
    pub levels: Vec<Level>,
    /// Stock sheets.
    pub sheets: Vec<SheetSummary>,
    /// Total part area over total sheet area.
    pub utilisation: Real,
    /// Model area over design-surface area: how much of the surface the layout covers
    /// (about 1 for a layout over the whole surface; a principal-line net may leave the
    /// corners of a domain bare).
    pub coverage: Real,
    /// How boundary panels were trimmed to the design boundary (`None`: not trimmed).
    pub trim: Option<TrimSummary>,
    /// Panel table.
    pub panels: Vec<PanelSummary>,
    /// Node axes, offset layer and beams, for models that lay out beams.
    pub structure: Option<StructureSummary>,
    /// Output files written, relative to the output folder.
    pub files: Vec<String>,
    /// Preview images relative to the output folder.
    pub previews: Vec<String>,
    /// What the run could not do, for people (empty for most runs).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// Wall-clock seconds per stage; the only non-deterministic part of the outputs.
    pub timings: BTreeMap<String, Real>,
}
