//! The job file: which surface, which model, weights, tolerances, sheets and outputs.
//!
//! TOML read with serde; unknown keys are rejected with file, line and key. Every key has a
//! default, so the smallest useful job names only a surface.

use crate::export::dxf::DxfVersion;
use crate::fabricate::FabricationSettings;
use crate::input::text::{ReadError, excerpt, read_text_file};
use crate::math::Real;
use crate::model::init::MAX_LEVELS;
use crate::solver::SolverSettings;
use crate::surfaces::{
    DomeParams, FitOptions, HyparParams, HyperboloidParams, RevolutionParams, TorusParams,
    WaveParams,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The job run when `panelize run` is given no job file.
pub const DEFAULT_JOB: &str = include_str!("../samples/default.toml");

/// Most iterations of one solve (`solver.max_iterations`, `axes.iterations`) and the longest
/// stall window: converging runs take tens of iterations, and a stalled one is stopped by the
/// stall rule long before this; beyond it a run could only spin.
pub const MAX_ITERATIONS: usize = 10_000;

/// Largest job file read, in bytes (1 MiB): a job is a few dozen keys, and the longest
/// sensible value (a revolution profile) has hundreds of points, not hundreds of thousands.
pub const MAX_JOB_BYTES: u64 = 1 << 20;

/// A problem with a job file.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The job file could not be read: missing, not a regular file, too large or not text.
    #[error("{file}: job file {source}")]
    Read {
        /// Job file.
        file: PathBuf,
        /// What went wrong.
        source: ReadError,
    },
    /// TOML syntax error, unknown key or wrong type.
    #[error("{file}:{line}:{column}: {message}")]
    Parse {
        /// Job file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Parser message (names the key).
        message: String,
    },
    /// A value is out of range or keys contradict each other.
    #[error("{file}: {key}: {message}")]
    Invalid {
        /// Job file.
        file: PathBuf,
        /// Dotted key, e.g. `model.panel_size`.
        key: String,
        /// What is wrong and what to do.
        message: String,
    },
}

/// Which structural model to build.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// Planar-quad mesh.
    #[default]
    Pq,
    /// Conical PQ mesh with exact offsets and torsion-free beams.
    Conical,
    /// Developable strip model: B-spline curves optimised toward developable strips (not yet
    /// unrolled into cut files).
    Dstrip,
    /// Ruled strip model cut as hot-wire foam moulds (`[model.ruled]`, see `docs/ruled.md`).
    Ruled,
    /// The design mesh (or init mesh, or layout grid) as built, any polygons: no shape
    /// optimisation; node axes are optimised for the least beam twist.
    Gridshell,
}

/// Built-in analytic surfaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Builtin {
    /// Ellipsoid cap.
    Dome,
    /// Torus patch.
    Torus,
    /// Hyperbolic paraboloid.
    Hypar,
    /// Hyperboloid of one sheet.
    Hyperboloid,
    /// Surface of revolution with a free profile.
    Revolution,
    /// Freeform height field.
    Wave,
}

impl Builtin {
    /// The name used in job files.
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Dome => "dome",
            Builtin::Torus => "torus",
            Builtin::Hypar => "hypar",
            Builtin::Hyperboloid => "hyperboloid",
            Builtin::Revolution => "revolution",
            Builtin::Wave => "wave",
        }
    }
}

/// How the initial quad layout is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// Along principal curvature lines (a conjugate network: the best start for planarity).
    #[default]
    Principal,
    /// Along the surface's parameter lines.
    Parameter,
    /// Laid on a design mesh itself by a cross field along the principal directions and a
    /// position field of the panel size (`model::field`): any topology, no fitted chart.
    Field,
}

/// Length unit of an input mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    /// Millimetres.
    #[default]
    Mm,
    /// Centimetres.
    Cm,
    /// Metres.
    M,
    /// Inches.
    In,
    /// Feet.
    Ft,
}

impl Unit {
    /// The name in job files (`mm`, `m`).
    pub fn name(self) -> &'static str {
        match self {
            Unit::Mm => "mm",
            Unit::Cm => "cm",
            Unit::M => "m",
            Unit::In => "in",
            Unit::Ft => "ft",
        }
    }

    /// Millimetres per unit.
    pub fn to_mm(self) -> Real {
        match self {
            Unit::Mm => 1.0,
            Unit::Cm => 10.0,
            Unit::M => 1000.0,
            Unit::In => 25.4,
            Unit::Ft => 304.8,
        }
    }
}

/// `[surface]`: the design surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSection {
    /// A design surface mesh (OBJ or OFF), relative to the job file.
    pub mesh: Option<PathBuf>,
    /// Or a built-in analytic surface.
    pub builtin: Option<Builtin>,
    /// Unit of the coordinates in `mesh` and `model.init` (default mm).
    #[serde(default)]
    pub unit: Unit,
    /// Parameters of `builtin = "dome"`.
    pub dome: Option<DomeParams>,
    /// Parameters of `builtin = "torus"`.
    pub torus: Option<TorusParams>,
    /// Parameters of `builtin = "hypar"`.
    pub hypar: Option<HyparParams>,
    /// Parameters of `builtin = "hyperboloid"`.
    pub hyperboloid: Option<HyperboloidParams>,
    /// Parameters of `builtin = "revolution"`.
    pub revolution: Option<RevolutionParams>,
    /// Parameters of `builtin = "wave"`.
    pub wave: Option<WaveParams>,
    /// `[surface.fit]`: how a design mesh becomes a smooth surface for the layout.
    pub fit: Option<FitOptions>,
}

/// `[model]`: what to build and at which resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelSection {
    /// `pq` (planar quads), `conical` (PQ with exact offsets) or `gridshell` (as given).
    pub kind: ModelKind,
    /// The designer's own quad layout (OBJ/OFF), relative to the job file.
    pub init: Option<PathBuf>,
    /// Initial layout on analytic surfaces.
    pub layout: Layout,
    /// Target panel edge length in mm at the finest level (sets rows and columns).
    pub panel_size: Real,
    /// Face rows at the finest level (overrides `panel_size`).
    pub rows: Option<usize>,
    /// Face columns at the finest level (overrides `panel_size`).
    pub cols: Option<usize>,
    /// Coarse-to-fine levels: optimise, subdivide, optimise again (1 = no subdivision).
    pub levels: usize,
    /// Face distance of the offset layer in mm (conical models): positive along the node axes
    /// (the side the faces' normals point to), negative against them.
    pub offset: Real,
    /// Trimmed boundary pieces smaller than this fraction of `panel_size²` are left out: a
    /// sliver costs as much handling as a whole panel and breaks easily.
    pub min_panel_fraction: Real,
    /// Extend a designer's grid (`init`, one rectangular grid of quads) past the design
    /// boundary and trim it to the boundary like a generated layout, instead of keeping it
    /// as drawn (`pq` models on a triangle design mesh whose fit's outline is its rectangle,
    /// or on a built-in surface).
    pub trim_init: bool,
    /// `[model.conical]`: keys of conical models only.
    pub conical: Option<ConicalSection>,
    /// `[model.dstrip]`: keys of D-strip models only.
    pub dstrip: Option<DstripSection>,
    /// `[model.ruled]`: keys of ruled strip models only.
    pub ruled: Option<crate::model::ruled::section::RuledSection>,
}

/// How a D-strip model starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum DstripInit {
    /// Planar sections of the design surface by parallel planes (floor slabs).
    #[default]
    Sections,
    /// The rows of the run's own PQ mesh: the parameter grid of the built-in surface,
    /// optimised to planar quads first.
    Pq,
}

/// `[model.dstrip]`: keys of `kind = "dstrip"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DstripSection {
    /// Where the curves come from.
    pub init: DstripInit,
    /// Normal of the section planes (need not be unit).
    pub direction: [Real; 3],
    /// Section planes at these heights along `direction` (mm, ascending); overrides `spacing`.
    pub heights: Option<Vec<Real>>,
    /// Largest distance between section planes (mm) when no `heights` are given: planes
    /// from the lowest to the highest point of the surface, both included, evenly spaced.
    pub spacing: Real,
    /// Hold the section curves in their planes (the floor slabs of the paper's Figure 9).
    pub planar_sections: bool,
    /// Control points per curve at the coarsest level.
    pub control_points: usize,
    /// Developability samples per span.
    pub samples_per_span: usize,
    /// Weight of closeness to the design surface.
    pub closeness_weight: Real,
    /// Weight of fairness along and across the curves.
    pub fairness_weight: Real,
    /// Max strip developability (degrees) the solver stops at.
    pub developability_target_deg: Real,
    /// Below this max strip developability (degrees) closeness and fairness are switched off
    /// and the steps only project onto developable strips.
    pub polish_below_deg: Real,
    /// In those projection steps, the price of moving a curve sample off the design surface
    /// (along its normal), in multiples of the damping of a control point's move; 0: none.
    pub projection_normal_stiffness: Real,
    /// The same for moving a curve sample along the surface across its curve (narrowing or
    /// widening the strips beside it); 0: none.
    pub projection_across_stiffness: Real,
    /// With `model.init`: whether the mesh's rows (the lines along face 0's first edge) or
    /// its columns become the curves.
    pub along: crate::model::dstrip::grid::Along,
    /// With `model.init`: its largest block of whole quads or every quad.
    pub cover: crate::model::dstrip::grid::Cover,
}

impl Default for DstripSection {
    fn default() -> Self {
        // The solver's own defaults, so the two cannot drift apart.
        let solve = crate::model::dstrip::StripSettings::default();
        DstripSection {
            init: DstripInit::Sections,
            direction: [0.0, 0.0, 1.0],
            heights: None,
            spacing: 3000.0,
            planar_sections: true,
            control_points: 16,
            samples_per_span: solve.samples_per_span,
            closeness_weight: solve.closeness_weight,
            fairness_weight: solve.fairness_weight,
            developability_target_deg: solve.developability_target_deg,
            polish_below_deg: solve.polish_below_deg,
            projection_normal_stiffness: solve.projection_normal_stiffness,
            projection_across_stiffness: solve.projection_across_stiffness,
            along: Default::default(),
            cover: Default::default(),
        }
    }
}

/// `[model.conical]`: keys of `kind = "conical"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct ConicalSection {
    /// Face distance of the offset layer in mm (the same as `model.offset`, which it replaces;
    /// give one of the two).
    pub offset: Option<Real>,
}

impl ModelSection {
    /// Face distance of the offset layer (mm): `model.conical.offset`, else `model.offset`.
    pub fn offset_mm(&self) -> Real {
        self.conical
            .as_ref()
            .and_then(|c| c.offset)
            .unwrap_or(self.offset)
    }
}

impl Default for ModelSection {
    fn default() -> Self {
        ModelSection {
            kind: ModelKind::Pq,
            init: None,
            layout: Layout::Principal,
            panel_size: 1500.0,
            rows: None,
            cols: None,
            levels: 2,
            offset: 100.0,
            min_panel_fraction: 0.02,
            trim_init: false,
            conical: None,
            dstrip: None,
            ruled: None,
        }
    }
}

/// `[tolerances]`: what the result must meet to be marked for fabrication.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tolerances {
    /// Max planarity (DESIGN definition).
    pub planarity: Option<Real>,
    /// Mean closeness (fraction of the surface's bbox diagonal).
    pub closeness_mean: Option<Real>,
    /// Max closeness (fraction of the surface's bbox diagonal).
    pub closeness_max: Option<Real>,
    /// Max angle-sum defect in radians: above it a flat panel is folded or non-convex (a glass
    /// shop cannot cut it as a panel of the mesh).
    pub angle_sum_defect: Option<Real>,
    /// Max conical defect in radians (conical models).
    pub conical_defect: Option<Real>,
    /// Max offset error relative to the offset distance (conical models).
    pub offset_error: Option<Real>,
    /// Max angle between corresponding base and offset face normals, in degrees.
    pub offset_normal_angle_deg: Option<Real>,
    /// Max beam twist in degrees over beams between interior nodes (conical default 0.001,
    /// gridshell default 2; `pq` with beams: no check unless given).
    pub beam_twist_deg: Option<Real>,
    /// Max angle in degrees between a node axis and the surface normal at its node (the
    /// area-weighted vertex normal); gridshell default 15, other models: no check unless given.
    pub node_axis_normal_angle_deg: Option<Real>,
    /// Max overlap in mm of a beam end, as cut, with another beam at its node (models with
    /// beams; default: no overlap, to within 1 µm).
    pub beam_clash_mm: Option<Real>,
    /// Least coverage (model area over design-surface area). Default 0.995 for layouts
    /// generated on a `pq` model (trimmed to the boundary); a designer's own layout and
    /// conical or gridshell models are checked only when the job sets it.
    pub coverage: Option<Real>,
    /// Max strip developability in degrees (strip models).
    pub strip_developability_deg: Option<Real>,
    /// Max unroll distortion `|L_flat - L_3d| / L_3d` of the developed strips (strip models).
    pub unroll_distortion: Option<Real>,
    /// Max mismatch in mm of a strip's two independent developments (strip models).
    pub development_mismatch_mm: Option<Real>,
    /// Max ruled-strip kink in degrees (ruled models).
    pub ruled_kink_deg: Option<Real>,
    /// Max distance in mm of a hot-wire ruling from the design surface (ruled models).
    pub ruling_deviation_mm: Option<Real>,
}

impl Tolerances {
    /// The value of the `[tolerances]` key `key` (`None`: not set and no default), for the keys
    /// of the figures declared in [`crate::quality::FIGURES`].
    pub fn get(&self, key: &str) -> Option<Real> {
        match key {
            "planarity" => self.planarity,
            "closeness_mean" => self.closeness_mean,
            "closeness_max" => self.closeness_max,
            "angle_sum_defect" => self.angle_sum_defect,
            "conical_defect" => self.conical_defect,
            "offset_error" => self.offset_error,
            "offset_normal_angle_deg" => self.offset_normal_angle_deg,
            "beam_twist_deg" => self.beam_twist_deg,
            "beam_clash_mm" => self.beam_clash_mm,
            "node_axis_normal_angle_deg" => self.node_axis_normal_angle_deg,
            "strip_developability_deg" => self.strip_developability_deg,
            "unroll_distortion" => self.unroll_distortion,
            "development_mismatch_mm" => self.development_mismatch_mm,
            "ruled_kink_deg" => self.ruled_kink_deg,
            "ruling_deviation_mm" => self.ruling_deviation_mm,
            _ => None,
        }
    }
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            planarity: Some(1e-5),
            closeness_mean: Some(1e-3),
            closeness_max: Some(5e-3),
            angle_sum_defect: Some(1e-2),
            conical_defect: Some(1e-6),
            offset_error: Some(1e-6),
            offset_normal_angle_deg: Some(1e-6 * 180.0 / std::f64::consts::PI),
            beam_twist_deg: None,
            node_axis_normal_angle_deg: None,
            beam_clash_mm: Some(crate::fabricate::clash::CLASH_TOLERANCE_MM),
            coverage: None,
            strip_developability_deg: Some(0.01),
            unroll_distortion: Some(1e-4),
            development_mismatch_mm: Some(0.1),
            ruled_kink_deg: Some(0.1),
            ruling_deviation_mm: Some(1.0),
        }
    }
}

/// `[output]`: where and how results are written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSection {
    /// Output folder relative to the job file (the command line's `--out` wins).
    pub dir: Option<PathBuf>,
    /// DXF version.
    pub dxf_version: DxfVersion,
    /// Sheets drawn as PNG previews (the first ones; the DXF always has every sheet).
    pub sheet_previews: usize,
    /// Write each sheet as its own DXF at the origin (`sheets/sheet-<n>.dxf`,
    /// `sheets/strip-sheet-<n>.dxf`, `sheets/web-sheet-<n>.dxf`): what a shop loads onto one
    /// machine bed.
    pub dxf_per_sheet: bool,
    /// Also write every sheet side by side in one DXF (`panels.dxf`, `strips.dxf`,
    /// `beam-webs.dxf`), for looking over the whole job.
    pub dxf_combined: bool,
    /// Drawing revision stated in every sheet title (free short text, one line).
    pub revision: String,
    /// Write the installation plan (`installation.dxf`, `previews/installation.png`).
    pub installation: bool,
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            dir: None,
            dxf_version: DxfVersion::default(),
            sheet_previews: 40,
            dxf_per_sheet: true,
            dxf_combined: false,
            revision: DEFAULT_REVISION.to_string(),
            installation: true,
        }
    }
}

/// Revision of the cut files when the job gives none.
pub const DEFAULT_REVISION: &str = "A";

/// Most characters of `output.revision`: it shares one title line with the job name.
pub const MAX_REVISION_CHARS: usize = 16;

/// A whole job file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// Job name used in the report (default: the file stem).
    #[serde(default)]
    pub name: Option<String>,
    /// Design surface.
    pub surface: SurfaceSection,
    /// Model.
    #[serde(default)]
    pub model: ModelSection,
    /// Solver weights and iteration limits.
    #[serde(default)]
    pub solver: SolverSettings,
    /// Tolerances.
    #[serde(default)]
    pub tolerances: Tolerances,
    /// Panel joint gap, stock sheets, spacing.
    #[serde(default)]
    pub fabrication: FabricationSettings,
    /// Beam section and end cuts. Conical and gridshell models always lay out beams; a `pq`
    /// job does when this section is present.
    #[serde(default)]
    pub beams: Option<crate::fabricate::BeamSettings>,
    /// Node-axis optimisation (models whose axes are not cone axes).
    #[serde(default)]
    pub axes: crate::solver::axes::AxisSettings,
    /// DSTV NC1 header identification; when present, one NC1 file per beam goes to `nc1/`.
    #[serde(default)]
    pub nc1: Option<crate::export::nc1::Nc1Options>,
    /// Outputs.
    #[serde(default)]
    pub output: OutputSection,
    /// Folder that relative paths are resolved against (the job file's folder).
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// Where the job came from, for messages.
    #[serde(skip)]
    pub source: PathBuf,
    /// The keys the job file sets itself (not defaults), dotted (`tolerances.planarity`,
    /// `model.offset`): every key of the top-level tables.
    #[serde(skip)]
    pub given_keys: Vec<String>,
    /// The top-level tables the job file has (`solver`, `beams`), even empty ones.
    #[serde(skip)]
    pub given_tables: Vec<String>,
}

impl Job {
    /// Reads and validates a job file.
    pub fn load(path: &Path) -> Result<Job, JobError> {
        let text = read_text_file(path, MAX_JOB_BYTES, "a job file", "is this the right file?")
            .map_err(|source| JobError::Read {
                file: path.to_path_buf(),
                source,
            })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut job = Job::parse(&text, path, &base)?;
        if job.name.is_none() {
            job.name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        }
        Ok(job)
    }

    /// The embedded default job (relative paths resolve against the current folder).
    pub fn default_job() -> Job {
        let mut job = Job::parse(DEFAULT_JOB, Path::new("<default job>"), Path::new("."))
            .expect("the embedded default job is valid");
        job.name.get_or_insert_with(|| "default".into());
        job
    }

    /// Parses and validates job text; `file` names it in messages, `base_dir` resolves paths.
    /// A leading byte order mark is skipped, and lines may end with `\n`, `\r\n` or a lone
    /// `\r` (which TOML itself does not allow).
    pub fn parse(text: &str, file: &Path, base_dir: &Path) -> Result<Job, JobError> {
        let text = crate::input::text::strip_bom(text);
        // A lone CR becomes LF: same length, so byte offsets (and lines) stay right.
        let unix;
        let text = if text.contains('\r') {
            unix = lone_cr_to_lf(text);
            unix.as_str()
        } else {
            text
        };
        let mut job: Job = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((1, 1));
            JobError::Parse {
                file: file.to_path_buf(),
                line,
                column,
                message: short_quotes(e.message().trim()),
            }
        })?;
        job.base_dir = base_dir.to_path_buf();
        job.source = file.to_path_buf();
        // Parsed once more as plain TOML: which keys the file sets itself.
        if let Ok(toml::Value::Table(t)) = toml::from_str::<toml::Value>(text) {
            for (table, v) in &t {
                if let toml::Value::Table(keys) = v {
                    job.given_tables.push(table.clone());
                    job.given_keys
                        .extend(keys.keys().map(|k| format!("{table}.{k}")));
                    // And the keys of its own tables (`model.dstrip.init`).
                    for (sub, w) in keys {
                        if let toml::Value::Table(inner) = w {
                            job.given_keys
                                .extend(inner.keys().map(|k| format!("{table}.{sub}.{k}")));
                        }
                    }
                }
            }
        }
        job.validate()?;
        Ok(job)
    }

    /// Every file the job reads: the job file itself and the meshes it names. A run's output
    /// folder may hold none of them, since it is replaced as a whole.
    pub fn input_paths(&self) -> Vec<PathBuf> {
        let named = [&self.surface.mesh, &self.model.init];
        std::iter::once(self.source.clone())
            .chain(named.into_iter().flatten().map(|p| self.resolve(p)))
            .collect()
    }

    /// Resolves a path from the job against the job file's folder.
    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

    /// Whether the job file sets the dotted key `key` itself.
    pub fn given(&self, key: &str) -> bool {
        self.given_keys.iter().any(|k| k == key)
    }

    /// The model kind of `model.kind` (validated: available).
    pub fn kind(&self) -> &'static dyn crate::model::Kind {
        crate::model::kind::of(self.model.kind).expect("validated: an available model kind")
    }

    fn invalid(&self, key: &str, message: impl Into<String>) -> JobError {
        JobError::Invalid {
            file: self.source.clone(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// Range and consistency checks that serde cannot express.
    fn validate(&self) -> Result<(), JobError> {
        let s = &self.surface;
        match (&s.mesh, s.builtin) {
            (None, None) => return Err(self.invalid("surface", "give either `mesh = \"file.obj\"` or `builtin = \"wave\"` (dome, torus, hypar, hyperboloid, revolution, wave)")),
            (Some(_), Some(_)) => return Err(self.invalid("surface", "`mesh` and `builtin` exclude each other; keep one")),
            _ => {}
        }
        let given = [
            ("dome", s.dome.is_some(), Builtin::Dome),
            ("torus", s.torus.is_some(), Builtin::Torus),
            ("hypar", s.hypar.is_some(), Builtin::Hypar),
            ("hyperboloid", s.hyperboloid.is_some(), Builtin::Hyperboloid),
            ("revolution", s.revolution.is_some(), Builtin::Revolution),
            ("wave", s.wave.is_some(), Builtin::Wave),
        ];
        for (name, present, kind) in given {
            if present && s.builtin != Some(kind) {
                return Err(self.invalid(&format!("surface.{name}"), format!("parameters for `{name}` are given but the surface is not `builtin = \"{name}\"`")));
            }
        }
        if let Some(fit) = &s.fit {
            if s.mesh.is_none() {
                return Err(self.invalid("surface.fit", "only a design mesh is fitted; remove `[surface.fit]` or give `mesh = \"file.obj\"`"));
            }
            if !(fit.tolerance.is_finite() && fit.tolerance > 0.0) {
                return Err(self.invalid(
                    "surface.fit.tolerance",
                    "must be a positive fraction of the bbox diagonal (default 1e-4)",
                ));
            }
            if !(fit.fairness.is_finite() && fit.fairness >= 0.0) {
                return Err(self.invalid(
                    "surface.fit.fairness",
                    "must be zero or a positive weight (default 1e-3)",
                ));
            }
            if fit.max_control_points < 49 {
                return Err(self.invalid(
                    "surface.fit.max_control_points",
                    "must be at least 49 (a 4 × 4-span grid)",
                ));
            }
        }
        let m = &self.model;
        if let Some(c) = &m.conical {
            if m.kind != ModelKind::Conical {
                return Err(self.unread_table("model.conical", "conical"));
            }
            if c.offset.is_some() && self.given("model.offset") {
                return Err(self.invalid(
                    "model.conical.offset",
                    "`model.offset` is given too; keep one of the two",
                ));
            }
        }
        let offset_key = if m.conical.as_ref().is_some_and(|c| c.offset.is_some()) {
            "model.conical.offset"
        } else {
            "model.offset"
        };
        if !(m.offset_mm().is_finite() && m.offset_mm() != 0.0) {
            return Err(self.invalid(
                offset_key,
                "must be a non-zero face distance in mm (negative: against the face normals)",
            ));
        }
        if !(m.panel_size.is_finite() && m.panel_size > 0.0) {
            return Err(self.invalid("model.panel_size", "must be a positive length in mm"));
        }
        if !(1..=MAX_LEVELS).contains(&m.levels) {
            return Err(self.invalid(
                "model.levels",
                format!(
                    "is {}, but must be between 1 and {MAX_LEVELS} (each level quadruples the faces)",
                    m.levels
                ),
            ));
        }
        if !(m.min_panel_fraction.is_finite() && (0.0..1.0).contains(&m.min_panel_fraction)) {
            return Err(self.invalid(
                "model.min_panel_fraction",
                "must be at least 0 and below 1 (a fraction of panel_size²)",
            ));
        }
        self.validate_layout_keys()?;
        self.validate_solver()?;
        let t = &self.tolerances;
        for (key, v) in [
            ("tolerances.planarity", t.planarity),
            ("tolerances.closeness_mean", t.closeness_mean),
            ("tolerances.closeness_max", t.closeness_max),
            ("tolerances.angle_sum_defect", t.angle_sum_defect),
            ("tolerances.conical_defect", t.conical_defect),
            ("tolerances.offset_error", t.offset_error),
            (
                "tolerances.offset_normal_angle_deg",
                t.offset_normal_angle_deg,
            ),
            ("tolerances.beam_twist_deg", t.beam_twist_deg),
            (
                "tolerances.node_axis_normal_angle_deg",
                t.node_axis_normal_angle_deg,
            ),
            ("tolerances.beam_clash_mm", t.beam_clash_mm),
            (
                "tolerances.strip_developability_deg",
                t.strip_developability_deg,
            ),
            ("tolerances.unroll_distortion", t.unroll_distortion),
            (
                "tolerances.development_mismatch_mm",
                t.development_mismatch_mm,
            ),
            ("tolerances.ruled_kink_deg", t.ruled_kink_deg),
            ("tolerances.ruling_deviation_mm", t.ruling_deviation_mm),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(self.invalid(
                    key,
                    "an impossible tolerance: must be a positive number (a large value relaxes the check)",
                ));
            }
        }
        self.validate_dstrip()?;
        self.validate_ruled()?;
        // A tolerance the job sets for a figure its model does not report could never be
        // checked: refused rather than silently ignored.
        let declared = crate::model::kind::declared(m.kind);
        let (name, reports) = (declared.name(), |f: &str| declared.reports(f, self));
        for key in self
            .given_keys
            .iter()
            .filter_map(|k| k.strip_prefix("tolerances."))
        {
            if let Some(f) = crate::quality::tolerance_figure(key)
                && !reports(f.name)
            {
                return Err(self.invalid(
                    &format!("tolerances.{key}"),
                    format!(
                        "a `{}` model does not report the figure `{}`{}; remove the key",
                        name,
                        f.name,
                        if f.name.starts_with("beam_") {
                            " (a `pq` job lays out beams only with a [beams] table)"
                        } else {
                            ""
                        }
                    ),
                ));
            }
        }
        if let Some(c) = t.coverage
            && !(c.is_finite() && (0.0..=1.0).contains(&c))
        {
            return Err(self.invalid(
                "tolerances.coverage",
                "must be a fraction between 0 and 1 (0 turns the check off)",
            ));
        }
        use crate::fabricate::{BeamError, FabricationError};
        self.fabrication.validate().map_err(|e| match e {
            FabricationError::InvalidSetting { key, value, reason } => self.invalid(
                &format!("fabrication.{key}"),
                format!("is {}, but {reason}", crate::model::number_text(value)),
            ),
            other => self.invalid("fabrication", other.to_string()),
        })?;
        self.validate_cut_files()?;
        if let Some(b) = &self.beams {
            b.validate().map_err(|e| match e {
                BeamError::InvalidSetting { key, value, reason } => self.invalid(
                    &format!("beams.{key}"),
                    format!("is {}, but {reason}", crate::model::number_text(value)),
                ),
                other => self.invalid("beams", other.to_string()),
            })?;
        }
        if let Some(n) = &self.nc1 {
            n.validate()
                .map_err(|e| self.invalid("nc1", e.to_string()))?;
        }
        self.validate_tables()?;
        self.validate_axes()?;
        if let Some(name) = s.builtin {
            let params = crate::surfaces::BuiltinParams {
                dome: s.dome.clone().unwrap_or_default(),
                torus: s.torus.clone().unwrap_or_default(),
                hypar: s.hypar.clone().unwrap_or_default(),
                hyperboloid: s.hyperboloid.clone().unwrap_or_default(),
                revolution: s.revolution.clone().unwrap_or_default(),
                wave: s.wave.clone().unwrap_or_default(),
            };
            crate::surfaces::Builtin::from_name(name.name(), &params)
                .map_err(|e| self.invalid(&format!("surface.{}", name.name()), e.to_string()))?;
        }
        self.validate_shop_ranges()
    }

    /// The cut files' keys: a revision of one short line, at least one form of DXF, and a
    /// kerf and lead-in only for a process that burns one, both within the room between parts.
    fn validate_cut_files(&self) -> Result<(), JobError> {
        let o = &self.output;
        let rev = &o.revision;
        if rev.trim().is_empty()
            || rev.chars().count() > MAX_REVISION_CHARS
            || rev.chars().any(|c| c.is_control())
            || rev.trim() != rev
        {
            return Err(self.invalid(
                "output.revision",
                format!(
                    "is {:?}, but must be one line of 1 to {MAX_REVISION_CHARS} characters \
                     without leading or trailing spaces, e.g. \"B\" or \"2026-12-25\" \
                     (the default is \"{DEFAULT_REVISION}\")",
                    crate::export::marking::header_text(rev, 40)
                ),
            ));
        }
        if !o.dxf_per_sheet && !o.dxf_combined {
            return Err(self.invalid(
                "output.dxf_per_sheet",
                "is false and output.dxf_combined is false too, which writes no cut file; \
                 keep dxf_per_sheet = true (the default) or set dxf_combined = true",
            ));
        }
        let f = &self.fabrication;
        let process = f.process.name();
        if f.process == crate::fabricate::CutProcess::Nominal {
            for (key, given) in [
                ("fabrication.kerf", f.kerf),
                ("fabrication.lead_in", f.lead_in),
            ] {
                if let Some(v) = given {
                    return Err(self.invalid(
                        key,
                        format!(
                            "is {}, but fabrication.process = \"nominal\" (glass, water jet) cuts \
                             the nominal outline with no kerf or lead-in; remove it or set \
                             fabrication.process = \"laser\" or \"plasma\"",
                            crate::model::number_text(v)
                        ),
                    ));
                }
            }
            return Ok(());
        }
        let (kerf, lead) = (f.kerf(), f.lead_in());
        if kerf >= f.spacing {
            return Err(self.invalid(
                "fabrication.kerf",
                format!(
                    "is {} mm ({process}), but the parts are only fabrication.spacing = {} mm \
                     apart, so the kerfs of neighbouring parts would meet; give a kerf below {} \
                     mm or a spacing above {} mm",
                    crate::model::number_text(kerf),
                    crate::model::number_text(f.spacing),
                    crate::model::number_text(f.spacing),
                    crate::model::number_text(kerf)
                ),
            ));
        }
        // The pierce point lies lead_in beyond the tool path: clear of the neighbour's tool
        // path and inside the sheet.
        let room = (f.spacing - kerf).min(f.margin - 0.5 * kerf);
        if lead > room {
            return Err(self.invalid(
                "fabrication.lead_in",
                format!(
                    "is {} mm ({process}), but its pierce point must stay clear of the next part's \
                     kerf and inside the sheet: with fabrication.spacing = {}, margin = {} and \
                     kerf = {} mm the longest lead-in is {} mm; give that or less, or more \
                     spacing and margin",
                    crate::model::number_text(lead),
                    crate::model::number_text(f.spacing),
                    crate::model::number_text(f.margin),
                    crate::model::number_text(kerf),
                    crate::model::number_text(room.max(0.0))
                ),
            ));
        }
        Ok(())
    }

    /// Every top-level table the job has is read by its model kind (`model::kind::TableUse`):
    /// a table the kind never reads, or reads only beside another table the job lacks, is
    /// refused, naming the table and the kinds that read it.
    fn validate_tables(&self) -> Result<(), JobError> {
        use crate::model::kind::{TableUse, declared, kinds_reading};
        let kind = declared(self.model.kind);
        let has = |t: &str| self.given_tables.iter().any(|g| g == t);
        for table in &self.given_tables {
            let why = match kind.table_use(table) {
                TableUse::Read => continue,
                TableUse::With(other) if has(other) => continue,
                TableUse::With(other) => format!(
                    "a `{}` model reads this table only with a [{other}] table{}; add [{other}] or remove this table",
                    kind.name(),
                    if table == "nc1" {
                        " (NC1 files are written per beam)"
                    } else {
                        ""
                    }
                ),
                TableUse::Unread => return Err(self.unread_table(table, &kinds_reading(table))),
            };
            return Err(self.invalid(&format!("[{table}]"), why));
        }
        // `[solver]` is the PQ solve's; the strip solvers take its iteration limit alone.
        let pq_solve = match self.model.kind {
            ModelKind::Ruled => false,
            ModelKind::Dstrip => {
                self.model.init.is_none()
                    && self
                        .model
                        .dstrip
                        .as_ref()
                        .is_some_and(|d| d.init == DstripInit::Pq)
            }
            _ => true,
        };
        if !pq_solve
            && let Some(key) = self
                .given_keys
                .iter()
                .find(|k| k.starts_with("solver.") && *k != "solver.max_iterations")
        {
            return Err(self.invalid(
                key,
                format!(
                    "a `{}` model{} reads only solver.max_iterations of [solver] (the other keys \
                     steer the planar-quad solve of pq, conical, gridshell, and dstrip with \
                     model.dstrip.init = \"pq\"); remove it",
                    kind.name(),
                    if self.model.kind == ModelKind::Dstrip {
                        " with curves from sections or model.init"
                    } else {
                        ""
                    }
                ),
            ));
        }
        Ok(())
    }

    /// The one message for a table the job's kind does not read: the table, the kind, and
    /// the kinds that read it.
    fn unread_table(&self, table: &str, readers: &str) -> JobError {
        self.invalid(
            &format!("[{table}]"),
            format!(
                "a `{}` model does not read this table (it is read by {readers}); remove it",
                crate::model::kind::declared(self.model.kind).name()
            ),
        )
    }

    /// `[model.ruled]`: only for ruled models, every value in range.
    fn validate_ruled(&self) -> Result<(), JobError> {
        let m = &self.model;
        if m.ruled.is_some() && m.kind != ModelKind::Ruled {
            return Err(self.unread_table("model.ruled", "ruled"));
        }
        if m.kind != ModelKind::Ruled {
            return Ok(());
        }
        if m.init.is_some() {
            return Err(self.invalid(
                "model.init",
                "ruled models start from the asymptotic curves of the design surface; remove `model.init`",
            ));
        }
        m.ruled
            .clone()
            .unwrap_or_default()
            .check()
            .map_err(|(key, message)| self.invalid(&key, message))
    }

    /// `[model.dstrip]`: only for D-strip models, every value in range.
    fn validate_dstrip(&self) -> Result<(), JobError> {
        let m = &self.model;
        if m.dstrip.is_some() && m.kind != ModelKind::Dstrip {
            return Err(self.unread_table("model.dstrip", "dstrip"));
        }
        if m.kind != ModelKind::Dstrip {
            return Ok(());
        }
        // A given quad mesh's rows are the curves: sections and the run's own PQ mesh are
        // the other starts.
        if m.init.is_some() && self.given("model.dstrip.init") {
            return Err(self.invalid(
                "model.dstrip.init",
                "`model.init` gives the curves (the rows of its quads); remove one of the two",
            ));
        }
        if m.init.is_none() && self.given("model.dstrip.cover") {
            return Err(self.invalid(
                "model.dstrip.cover",
                "chooses how much of a `model.init` quad mesh the strips start on, and none is given; remove it",
            ));
        }
        if m.init.is_none() && self.given("model.dstrip.along") {
            return Err(self.invalid(
                "model.dstrip.along",
                "chooses the rows or columns of a `model.init` quad mesh, and none is given; remove it",
            ));
        }
        let d = m.dstrip.clone().unwrap_or_default();
        let norm =
            (d.direction[0].powi(2) + d.direction[1].powi(2) + d.direction[2].powi(2)).sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(self.invalid("model.dstrip.direction", "must be a non-zero vector"));
        }
        if let Some(h) = &d.heights
            && (h.len() < 2
                || h.len() > 10_000
                || h.iter().any(|v| !v.is_finite())
                || h.windows(2).any(|w| w[1] <= w[0]))
        {
            return Err(self.invalid(
                "model.dstrip.heights",
                "must be 2 to 10,000 finite heights in mm, strictly ascending",
            ));
        }
        if !(d.spacing.is_finite() && d.spacing > 0.0) {
            return Err(self.invalid("model.dstrip.spacing", "must be a positive length in mm"));
        }
        if !(4..=4096).contains(&d.control_points) {
            return Err(self.invalid("model.dstrip.control_points", "must be between 4 and 4096"));
        }
        if !(1..=64).contains(&d.samples_per_span) {
            return Err(self.invalid("model.dstrip.samples_per_span", "must be between 1 and 64"));
        }
        for (key, v) in [
            ("model.dstrip.closeness_weight", d.closeness_weight),
            ("model.dstrip.fairness_weight", d.fairness_weight),
            (
                "model.dstrip.projection_normal_stiffness",
                d.projection_normal_stiffness,
            ),
            (
                "model.dstrip.projection_across_stiffness",
                d.projection_across_stiffness,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(self.invalid(key, "must be zero or a positive weight"));
            }
        }
        if !(d.developability_target_deg.is_finite() && d.developability_target_deg > 0.0) {
            return Err(self.invalid(
                "model.dstrip.developability_target_deg",
                "must be a positive angle in degrees",
            ));
        }
        if !(d.polish_below_deg.is_finite() && d.polish_below_deg > 0.0) {
            return Err(self.invalid(
                "model.dstrip.polish_below_deg",
                "must be a positive angle in degrees",
            ));
        }
        Ok(())
    }

    /// `model.rows`, `model.cols` and `model.layout` only where they shape the layout: the
    /// parameter grid of a built-in surface or of a design mesh's fit, without `model.init`.
    fn validate_layout_keys(&self) -> Result<(), JobError> {
        let m = &self.model;
        let key = match (m.rows, m.cols) {
            (Some(_), _) => "model.rows",
            (None, Some(_)) => "model.cols",
            (None, None) => "",
        };
        if m.rows == Some(0) || m.cols == Some(0) {
            return Err(self.invalid(key, "rows and cols must be at least 1"));
        }
        // Tried on `pq` grids only: a conical designer's grid would need its pockets and its
        // cones checked after the extension.
        if m.trim_init && m.kind != ModelKind::Pq {
            return Err(self.invalid(
                "model.trim_init",
                "only `pq` designer's grids are extended and trimmed to the design boundary: remove the key",
            ));
        }
        if m.trim_init && self.solver.boundary == crate::solver::BoundaryMode::Sliding {
            return Err(self.invalid(
                "model.trim_init",
                "a sliding boundary ends the net on the boundary curve, so there is nothing to \
                 trim: remove `model.trim_init` or `solver.boundary = \"sliding\"`",
            ));
        }
        // A triangle design mesh is laid out on its fitted surface like a built-in one.
        let given = m.init.is_some().then_some("`model.init` is the layout");
        if let Some(why) = given {
            if !key.is_empty() {
                return Err(self.invalid(
                    key,
                    format!("{why}; rows and cols set only the parameter grid of a generated layout: remove them"),
                ));
            }
            // Either value: a `layout` beside the designer's layout would be silently unused.
            if m.layout == Layout::Parameter || self.given("model.layout") {
                return Err(self.invalid(
                    "model.layout",
                    format!(
                        "{why}; `layout` chooses only how a generated layout is made: remove it"
                    ),
                ));
            }
        } else if m.trim_init {
            return Err(self.invalid(
                "model.trim_init",
                "extends and trims a designer's layout, but `model.init` gives none (generated \
                 layouts are trimmed anyway): give `model.init` or remove the key",
            ));
        } else if !key.is_empty() && m.layout == Layout::Principal {
            return Err(self.invalid(
                key,
                "rows and cols set the grid of `layout = \"parameter\"`; the principal layout (the \
                 default) is spaced by `model.panel_size`: add `layout = \"parameter\"` or remove them",
            ));
        }
        Ok(())
    }

    /// `[solver]`: every weight, factor and count in its range.
    fn validate_solver(&self) -> Result<(), JobError> {
        let so = &self.solver;
        let non_negative = "must be zero or a positive number";
        let checks: [(&str, Real, bool, &str); 16] = [
            (
                "solver.planarity_target",
                so.planarity_target,
                so.planarity_target > 0.0,
                "must be a positive number",
            ),
            (
                "solver.conical_target",
                so.conical_target,
                so.conical_target > 0.0,
                "must be a positive number",
            ),
            (
                "solver.polish_below",
                so.polish_below,
                so.polish_below >= 0.0,
                "must be zero (no polish) or a positive planarity",
            ),
            (
                "solver.closeness_weight",
                so.closeness_weight,
                so.closeness_weight >= 0.0,
                non_negative,
            ),
            (
                "solver.closeness_decay",
                so.closeness_decay,
                so.closeness_decay > 0.0 && so.closeness_decay <= 1.0,
                "must be in (0, 1] (1: no decay)",
            ),
            (
                "solver.closeness_floor",
                so.closeness_floor,
                so.closeness_floor >= 0.0 && so.closeness_floor <= so.closeness_weight,
                "must be between 0 and `closeness_weight` (the weight decays down to it)",
            ),
            (
                "solver.closeness_band",
                so.closeness_band,
                so.closeness_band >= 0.0 && so.closeness_band < 1.0,
                "must be in [0, 1) (a fraction of the surface's bbox diagonal)",
            ),
            (
                "solver.closeness_boundary_band",
                so.closeness_boundary_band,
                so.closeness_boundary_band >= 0.0 && so.closeness_boundary_band < 1.0,
                "must be in [0, 1) (a fraction of the surface's bbox diagonal)",
            ),
            (
                "solver.fairness_weight",
                so.fairness_weight,
                so.fairness_weight >= 0.0,
                non_negative,
            ),
            (
                "solver.fairness_decay",
                so.fairness_decay,
                so.fairness_decay > 0.0 && so.fairness_decay <= 1.0,
                "must be in (0, 1] (1: no decay)",
            ),
            (
                "solver.fairness_floor",
                so.fairness_floor,
                so.fairness_floor >= 0.0 && so.fairness_floor <= so.fairness_weight,
                "must be between 0 and `fairness_weight` (the weight decays down to it)",
            ),
            (
                "solver.damping",
                so.damping,
                so.damping > 0.0,
                "must be a positive number: without damping vertices may slide freely along the surface and the linearised system is singular",
            ),
            (
                "solver.max_step",
                so.max_step,
                so.max_step > 0.0,
                "must be a positive number of mean edge lengths (a large value lifts the limit)",
            ),
            (
                "solver.convexity_weight",
                so.convexity_weight,
                so.convexity_weight >= 0.0,
                "must be zero (off) or a positive number",
            ),
            (
                "solver.boundary_weight",
                so.boundary_weight,
                so.boundary_weight > 0.0,
                "must be a positive number",
            ),
            (
                "solver.stall_improvement",
                so.stall_improvement,
                (0.0..1.0).contains(&so.stall_improvement),
                "must be in [0, 1): the relative drop of max planarity needed per `stall_window`",
            ),
        ];
        self.check_ranges(&checks)?;
        self.validate_counts(
            "solver",
            so.max_iterations,
            "max_iterations",
            so.stall_window,
        )
    }

    /// `[axes]`: every weight, target and count in its range.
    fn validate_axes(&self) -> Result<(), JobError> {
        let a = &self.axes;
        let checks: [(&str, Real, bool, &str); 6] = [
            (
                "axes.power",
                a.power,
                a.power >= 2.0,
                "must be at least 2 (2 = least squares)",
            ),
            (
                "axes.smoothness_weight",
                a.smoothness_weight,
                a.smoothness_weight >= 0.0,
                "must be zero or a positive number",
            ),
            (
                "axes.normal_weight",
                a.normal_weight,
                a.normal_weight > 0.0,
                "must be a positive number: without the pull toward the normals, parallel axes would be a twist-free but useless answer",
            ),
            (
                "axes.damping",
                a.damping,
                a.damping > 0.0,
                "must be a positive number: it keeps the linearised system definite",
            ),
            (
                "axes.twist_target",
                a.twist_target,
                a.twist_target > 0.0,
                "must be a positive angle in radians",
            ),
            (
                "axes.stall_improvement",
                a.stall_improvement,
                (0.0..1.0).contains(&a.stall_improvement),
                "must be in [0, 1): the relative drop of the largest twist needed per `stall_window`",
            ),
        ];
        self.check_ranges(&checks)?;
        self.validate_counts("axes", a.iterations, "iterations", a.stall_window)
    }

    /// Each `(key, value, in range, what the range is)`: the value finite and in range, else an
    /// error naming the key, the value and the range.
    fn check_ranges(&self, checks: &[(&str, Real, bool, &str)]) -> Result<(), JobError> {
        for &(key, v, ok, what) in checks {
            if !(v.is_finite() && ok) {
                return Err(self.invalid(key, format!("is {v}, but {what}")));
            }
        }
        Ok(())
    }

    /// An iteration limit of a `[table]` up to [`MAX_ITERATIONS`] and its stall window,
    /// at least 1 and at most the limit's range.
    fn validate_counts(
        &self,
        table: &str,
        iterations: usize,
        iterations_key: &str,
        stall_window: usize,
    ) -> Result<(), JobError> {
        if iterations > MAX_ITERATIONS {
            return Err(self.invalid(
                &format!("{table}.{iterations_key}"),
                format!(
                    "is {iterations}, but at most {MAX_ITERATIONS} iterations are run (converging runs need tens; the stall rule stops the others)"
                ),
            ));
        }
        if !(1..=MAX_ITERATIONS).contains(&stall_window) {
            return Err(self.invalid(
                &format!("{table}.stall_window"),
                format!("is {stall_window}, but must be between 1 and {MAX_ITERATIONS} iterations"),
            ));
        }
        Ok(())
    }
}

/// The range of a numeric job key that a shop could use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyRange {
    /// Dotted key; for an array (`model.dstrip.heights`) every element.
    pub key: &'static str,
    /// Least value.
    pub least: Real,
    /// Largest value.
    pub most: Real,
    /// Unit or meaning, for the message (` mm`, ` (a fraction of the bbox diagonal)`).
    pub unit: &'static str,
}

/// Longest length of a built-in surface's parameters and of section heights (10 km: a
/// design surface over 2 km already gets a warning); beyond it coordinates stop being
/// anything a shop could build.
pub const MAX_SURFACE_MM: Real = 1e7;

const fn range(key: &'static str, least: Real, most: Real, unit: &'static str) -> KeyRange {
    KeyRange {
        key,
        least,
        most,
        unit,
    }
}

/// Every numeric key of the job file and the range a shop could use (`docs/job-file.md`,
/// "Ranges and limits"). Inside it, exclusive bounds and relations between keys (a floor
/// below its weight, twice the margin below the sheet) are checked where each table is
/// validated; this list bounds what those checks leave open (a label 1e300 mm high, a
/// tolerance of 1e-300).
pub const RANGES: &[KeyRange] = &[
    // [surface.fit]
    range(
        "surface.fit.tolerance",
        1e-7,
        0.1,
        " (a fraction of the bbox diagonal)",
    ),
    range("surface.fit.fairness", 0.0, 1e3, ""),
    range(
        "surface.fit.max_control_points",
        49.0,
        1e6,
        " control points",
    ),
    // Built-in surfaces: lengths in mm, angles in degrees.
    range("surface.dome.semi_axis_x", 100.0, MAX_SURFACE_MM, " mm"),
    range("surface.dome.semi_axis_y", 100.0, MAX_SURFACE_MM, " mm"),
    range("surface.dome.semi_axis_z", 100.0, MAX_SURFACE_MM, " mm"),
    range("surface.dome.polar_min_deg", 0.0, 180.0, "°"),
    range("surface.dome.polar_max_deg", 0.0, 180.0, "°"),
    range("surface.dome.azimuth_min_deg", -360.0, 360.0, "°"),
    range("surface.dome.azimuth_max_deg", -360.0, 360.0, "°"),
    range("surface.torus.major_radius", 100.0, MAX_SURFACE_MM, " mm"),
    range("surface.torus.minor_radius", 100.0, MAX_SURFACE_MM, " mm"),
    range("surface.torus.major_min_deg", -360.0, 360.0, "°"),
    range("surface.torus.major_max_deg", -360.0, 360.0, "°"),
    range("surface.torus.minor_min_deg", -360.0, 360.0, "°"),
    range("surface.torus.minor_max_deg", -360.0, 360.0, "°"),
    range("surface.hypar.span_x", 100.0, MAX_SURFACE_MM, " mm"),
    range("surface.hypar.span_y", 100.0, MAX_SURFACE_MM, " mm"),
    range("surface.hypar.rise", -MAX_SURFACE_MM, MAX_SURFACE_MM, " mm"),
    range(
        "surface.hypar.height",
        -MAX_SURFACE_MM,
        MAX_SURFACE_MM,
        " mm",
    ),
    range(
        "surface.hyperboloid.waist_radius",
        100.0,
        MAX_SURFACE_MM,
        " mm",
    ),
    range("surface.hyperboloid.c", 1.0, MAX_SURFACE_MM, " mm"),
    range(
        "surface.hyperboloid.height",
        -MAX_SURFACE_MM,
        MAX_SURFACE_MM,
        " mm",
    ),
    range(
        "surface.hyperboloid.z_min",
        -MAX_SURFACE_MM,
        MAX_SURFACE_MM,
        " mm",
    ),
    range("surface.hyperboloid.z_span", 100.0, MAX_SURFACE_MM, " mm"),
    range("surface.hyperboloid.azimuth_min_deg", -360.0, 360.0, "°"),
    range("surface.hyperboloid.azimuth_max_deg", -360.0, 360.0, "°"),
    range(
        "surface.revolution.profile",
        -MAX_SURFACE_MM,
        MAX_SURFACE_MM,
        " mm",
    ),
    range("surface.revolution.azimuth_min_deg", -360.0, 360.0, "°"),
    range("surface.revolution.azimuth_max_deg", -360.0, 360.0, "°"),
    range("surface.wave.span_x", 100.0, MAX_SURFACE_MM, " mm"),
    range("surface.wave.span_y", 100.0, MAX_SURFACE_MM, " mm"),
    range(
        "surface.wave.amplitude",
        -MAX_SURFACE_MM,
        MAX_SURFACE_MM,
        " mm",
    ),
    range(
        "surface.wave.wavelength_x",
        100.0,
        10.0 * MAX_SURFACE_MM,
        " mm",
    ),
    range(
        "surface.wave.wavelength_y",
        100.0,
        10.0 * MAX_SURFACE_MM,
        " mm",
    ),
    range("surface.wave.phase_x_deg", -360.0, 360.0, "°"),
    range(
        "surface.wave.height",
        -MAX_SURFACE_MM,
        MAX_SURFACE_MM,
        " mm",
    ),
    range("surface.wave.slope_x", -10.0, 10.0, " (rise over run)"),
    range("surface.wave.slope_y", -10.0, 10.0, " (rise over run)"),
    // [model]
    range("model.panel_size", 10.0, 100_000.0, " mm"),
    range("model.rows", 1.0, MAX_LAYOUT_COUNT, " rows"),
    range("model.cols", 1.0, MAX_LAYOUT_COUNT, " columns"),
    range("model.levels", 1.0, MAX_LEVELS as Real, " levels"),
    range("model.offset", -100_000.0, 100_000.0, " mm"),
    range("model.conical.offset", -100_000.0, 100_000.0, " mm"),
    range(
        "model.min_panel_fraction",
        0.0,
        1.0,
        " (a fraction of panel_size²)",
    ),
    // [model.dstrip]
    range("model.dstrip.direction", -1e6, 1e6, ""),
    range(
        "model.dstrip.heights",
        -MAX_SURFACE_MM,
        MAX_SURFACE_MM,
        " mm",
    ),
    range("model.dstrip.spacing", 10.0, MAX_SURFACE_MM, " mm"),
    range(
        "model.dstrip.control_points",
        4.0,
        4096.0,
        " control points",
    ),
    range("model.dstrip.samples_per_span", 1.0, 64.0, " samples"),
    range("model.dstrip.closeness_weight", 0.0, 1e6, ""),
    range("model.dstrip.fairness_weight", 0.0, 1e6, ""),
    range("model.dstrip.developability_target_deg", 1e-9, 10.0, "°"),
    range("model.dstrip.polish_below_deg", 1e-9, 90.0, "°"),
    range("model.dstrip.projection_normal_stiffness", 0.0, 1e6, ""),
    range("model.dstrip.projection_across_stiffness", 0.0, 1e6, ""),
    // [model.ruled] (the machine profile's own keys are checked with the profile)
    range("model.ruled.strips", 1.0, 2000.0, " strips"),
    range("model.ruled.traced_curves", 3.0, 1000.0, " curves"),
    range("model.ruled.control_points", 4.0, 1000.0, " control points"),
    range("model.ruled.samples_per_span", 1.0, 64.0, " samples"),
    range("model.ruled.closeness_weight", 0.0, 1e6, ""),
    range("model.ruled.fairness_weight", 0.0, 1e6, ""),
    range("model.ruled.kink_target_deg", 1e-9, 10.0, "°"),
    range("model.ruled.rulings", 2.0, 10_000.0, " rulings"),
    range("model.ruled.feed_mm_min", 1e-3, 10_000.0, " mm/min"),
    range("model.ruled.margin_mm", 0.0, 1000.0, " mm"),
    range("model.ruled.lead_in_mm", 20.0, 1000.0, " mm"),
    range("model.ruled.lead_out_mm", 20.0, 1000.0, " mm"),
    // [solver]
    range(
        "solver.max_iterations",
        0.0,
        MAX_ITERATIONS as Real,
        " iterations",
    ),
    range("solver.planarity_target", 1e-12, 0.1, ""),
    range("solver.conical_target", 1e-15, 0.1, " rad"),
    range("solver.polish_below", 0.0, 1.0, ""),
    range("solver.closeness_weight", 0.0, 1e6, ""),
    range("solver.closeness_decay", 1e-6, 1.0, ""),
    range("solver.closeness_floor", 0.0, 1e6, ""),
    range(
        "solver.closeness_band",
        0.0,
        1.0,
        " (a fraction of the bbox diagonal)",
    ),
    range(
        "solver.closeness_boundary_band",
        0.0,
        1.0,
        " (a fraction of the bbox diagonal)",
    ),
    range("solver.fairness_weight", 0.0, 1e6, ""),
    range("solver.fairness_decay", 1e-6, 1.0, ""),
    range("solver.fairness_floor", 0.0, 1e6, ""),
    range("solver.damping", 1e-9, 1e6, ""),
    range("solver.max_step", 1e-6, 1e6, " mean edge lengths"),
    range("solver.convexity_weight", 0.0, 1e6, ""),
    range("solver.boundary_weight", 1e-9, 1e6, ""),
    range(
        "solver.stall_window",
        1.0,
        MAX_ITERATIONS as Real,
        " iterations",
    ),
    range("solver.stall_improvement", 0.0, 1.0, ""),
    // [tolerances]
    range("tolerances.planarity", 1e-12, 1.0, ""),
    range(
        "tolerances.closeness_mean",
        1e-12,
        1.0,
        " (a fraction of the bbox diagonal)",
    ),
    range(
        "tolerances.closeness_max",
        1e-12,
        1.0,
        " (a fraction of the bbox diagonal)",
    ),
    range("tolerances.angle_sum_defect", 1e-12, 6.3, " rad"),
    range("tolerances.conical_defect", 1e-15, 6.3, " rad"),
    range(
        "tolerances.offset_error",
        1e-15,
        1.0,
        " (relative to |model.offset|)",
    ),
    range("tolerances.offset_normal_angle_deg", 1e-12, 180.0, "°"),
    range("tolerances.beam_twist_deg", 1e-12, 180.0, "°"),
    range("tolerances.node_axis_normal_angle_deg", 1e-9, 180.0, "°"),
    range("tolerances.beam_clash_mm", 1e-6, 1000.0, " mm"),
    range("tolerances.coverage", 0.0, 1.0, ""),
    range("tolerances.strip_developability_deg", 1e-12, 180.0, "°"),
    range("tolerances.unroll_distortion", 1e-12, 1.0, ""),
    range("tolerances.development_mismatch_mm", 1e-6, 1000.0, " mm"),
    range("tolerances.ruled_kink_deg", 1e-9, 180.0, "°"),
    range(
        "tolerances.ruling_deviation_mm",
        crate::fabricate::hotwire::RULING_DEVIATION_RANGE_MM[0],
        crate::fabricate::hotwire::RULING_DEVIATION_RANGE_MM[1],
        " mm",
    ),
    // [fabrication]
    range("fabrication.joint_gap", 0.0, 100.0, " mm"),
    range("fabrication.engrave_clearance", 0.0, 1000.0, " mm"),
    range("fabrication.sheet_width", 100.0, 100_000.0, " mm"),
    range("fabrication.sheet_height", 100.0, 100_000.0, " mm"),
    range("fabrication.spacing", 0.0, 1000.0, " mm"),
    range("fabrication.margin", 0.0, 1000.0, " mm"),
    range("fabrication.sheet_gap", 0.0, 100_000.0, " mm"),
    range("fabrication.label_height", 1.0, 1000.0, " mm"),
    range("fabrication.kerf", 0.01, 20.0, " mm"),
    range("fabrication.lead_in", 0.0, 200.0, " mm"),
    range("fabrication.thickness", 0.1, 1000.0, " mm"),
    range("fabrication.nesting_seconds", 0.0, 3600.0, " s"),
    // [beams]
    range("beams.h", 1.0, 5000.0, " mm"),
    range("beams.w", 1.0, 5000.0, " mm"),
    range("beams.clearance", 0.0, 10_000.0, " mm"),
    range("beams.wall_thickness", 0.1, 500.0, " mm"),
    range("beams.corner_radius", 0.0, 2500.0, " mm"),
    range("beams.web_thickness", 0.1, 500.0, " mm"),
    range("beams.web_sheet_width", 100.0, 100_000.0, " mm"),
    range("beams.web_sheet_height", 100.0, 100_000.0, " mm"),
    range("beams.min_cut_length", 0.0, 10_000.0, " mm"),
    range(
        "beams.max_setback_share",
        0.01,
        1.0,
        " of the beam's length",
    ),
    // [axes]
    range(
        "axes.iterations",
        0.0,
        MAX_ITERATIONS as Real,
        " iterations",
    ),
    range("axes.power", 2.0, 64.0, ""),
    range("axes.smoothness_weight", 0.0, 1e6, ""),
    range("axes.normal_weight", 1e-9, 1e6, ""),
    range("axes.damping", 1e-9, 1e6, ""),
    range("axes.twist_target", 1e-15, 1.0, " rad"),
    range(
        "axes.stall_window",
        1.0,
        MAX_ITERATIONS as Real,
        " iterations",
    ),
    range("axes.stall_improvement", 0.0, 1.0, ""),
    // [output]
    range("output.sheet_previews", 0.0, 10_000.0, " previews"),
];

/// Most rows or columns of a parameter grid (the layout size limit's faces in one row).
const MAX_LAYOUT_COUNT: Real = crate::model::MAX_LAYOUT_FACES as Real;

/// Every number of a TOML value under the dotted `prefix`, array elements under their
/// array's key.
fn numbers(prefix: &str, value: &toml::Value, out: &mut Vec<(String, Real)>) {
    match value {
        toml::Value::Integer(i) => out.push((prefix.to_string(), *i as Real)),
        toml::Value::Float(f) => out.push((prefix.to_string(), *f)),
        toml::Value::Array(items) => items.iter().for_each(|v| numbers(prefix, v, out)),
        toml::Value::Table(t) => {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                numbers(&key, v, out);
            }
        }
        _ => {}
    }
}

impl Job {
    /// Every number of the job in effect (given or default) with its dotted key.
    fn numeric_values(&self) -> Vec<(String, Real)> {
        let mut out = Vec::new();
        if let Ok(v) = toml::Value::try_from(self) {
            numbers("", &v, &mut out);
        }
        out
    }

    /// Every numeric key inside its [`RANGES`] entry; the message names the key, the value,
    /// the range and the default where there is one.
    fn validate_shop_ranges(&self) -> Result<(), JobError> {
        for (key, v) in self.numeric_values() {
            let Some(r) = RANGES.iter().find(|r| r.key == key) else {
                continue;
            };
            if v.is_finite() && (r.least..=r.most).contains(&v) {
                continue;
            }
            let default = default_value(&key)
                .map(|d| format!("; the default is {}", crate::model::number_text(d)))
                .unwrap_or_default();
            return Err(self.invalid(
                &key,
                format!(
                    "is {}, but a value a shop could use lies between {} and {}{}{default}",
                    crate::model::number_text(v),
                    crate::model::number_text(r.least),
                    crate::model::number_text(r.most),
                    r.unit
                ),
            ));
        }
        Ok(())
    }
}

/// A job with every table, read without validation: the defaults of every key.
fn all_tables_job() -> Option<Job> {
    const EVERY_TABLE: &str = "[surface]\n[surface.fit]\n[surface.dome]\n[surface.torus]\n\
        [surface.hypar]\n[surface.hyperboloid]\n[surface.revolution]\n[surface.wave]\n\
        [model]\n[model.conical]\n[model.dstrip]\n[model.ruled]\n[solver]\n[tolerances]\n\
        [fabrication]\n[beams]\n[axes]\n[nc1]\n[output]\n";
    toml::from_str(EVERY_TABLE).ok()
}

/// The default of a numeric key (the first element of an array's), if it has one.
fn default_value(key: &str) -> Option<Real> {
    let values: Vec<Real> = all_tables_job()?
        .numeric_values()
        .into_iter()
        .filter(|(k, _)| k == key)
        .map(|(_, v)| v)
        .collect();
    // An array's elements have no one default.
    match values[..] {
        [v] => Some(v),
        _ => None,
    }
}

/// `text` with every `\r` not followed by `\n` replaced by `\n`.
fn lone_cr_to_lf(text: &str) -> String {
    let b = text.as_bytes();
    text.char_indices()
        .map(|(i, c)| {
            if c == '\r' && b.get(i + 1) != Some(&b'\n') {
                '\n'
            } else {
                c
            }
        })
        .collect()
}

/// A parser message with every quoted piece of the file (between backticks or double quotes)
/// cut to a short printable excerpt, and any other control characters escaped.
fn short_quotes(message: &str) -> String {
    let plain = |s: &str| s.replace(|c: char| c.is_control() && c != '\n', "?");
    let mut out = String::new();
    let mut rest = message;
    while let Some(open) = rest.find(['`', '"']) {
        let q = rest.as_bytes()[open] as char;
        let after = &rest[open + 1..];
        let Some(close) = after.find(q) else {
            break;
        };
        out.push_str(&plain(&rest[..open]));
        out.push(q);
        out.push_str(&excerpt(&after[..close]));
        out.push(q);
        rest = &after[close + 1..];
    }
    out.push_str(&plain(rest));
    out
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count())
        .unwrap_or(0)
        + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Job, JobError> {
        Job::parse(s, Path::new("job.toml"), Path::new("."))
    }

    #[test]
    fn a_tolerance_for_a_figure_the_model_does_not_report_is_refused() {
        let e = parse("[surface]\nbuiltin = \"wave\"\n[tolerances]\nconical_defect = 1e-6\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("tolerances.conical_defect") && e.contains("`pq`"),
            "{e}"
        );
        let e = parse("[surface]\nbuiltin = \"wave\"\n[tolerances]\nbeam_twist_deg = 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("[beams]"), "{e}");
        // The same keys are fine where the figure exists; defaults never trip the check.
        parse("[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"conical\"\n[tolerances]\nconical_defect = 1e-6\n")
            .unwrap();
        parse("[surface]\nbuiltin = \"wave\"\n[beams]\n[tolerances]\nbeam_twist_deg = 1\n")
            .unwrap();
    }

    #[test]
    fn trim_init_is_refused_where_there_is_nothing_to_extend_or_trim() {
        let e = |extra: &str| {
            parse(&format!(
                "[surface]\nbuiltin = \"wave\"\n[model]\ntrim_init = true\n{extra}"
            ))
            .unwrap_err()
            .to_string()
        };
        let no_init = e("");
        assert!(
            no_init.contains("model.trim_init") && no_init.contains("model.init"),
            "{no_init}"
        );
        let conical = e("kind = \"conical\"\n");
        assert!(
            conical.contains("model.trim_init") && conical.contains("`pq`"),
            "{conical}"
        );
        let sliding = e("[solver]\nboundary = \"sliding\"\n");
        assert!(
            sliding.contains("model.trim_init") && sliding.contains("sliding"),
            "{sliding}"
        );
        assert!(
            !parse("[surface]\nbuiltin = \"wave\"\n")
                .unwrap()
                .model
                .trim_init
        );
    }

    #[test]
    fn conical_table_gives_the_offset() {
        let j = parse("[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"conical\"\n[model.conical]\noffset = 150\n")
            .unwrap();
        assert_eq!(j.model.offset_mm(), 150.0);
        let j = parse("[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"conical\"\noffset = 120\n")
            .unwrap();
        assert_eq!(j.model.offset_mm(), 120.0);
        let e = parse("[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"conical\"\noffset = 120\n[model.conical]\noffset = 150\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.conical.offset"), "{e}");
        let e = parse("[surface]\nbuiltin = \"wave\"\n[model.conical]\noffset = 150\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(
                "[model.conical]: a `pq` model does not read this table (it is read by conical)"
            ),
            "{e}"
        );
    }

    #[test]
    fn minimal_job() {
        let j = parse(
            "[surface]\nmesh = \"roof.obj\"\n[model]\nkind = \"pq\"\ninit = \"layout.obj\"\n",
        )
        .unwrap();
        assert_eq!(j.fabrication.joint_gap(), 12.0);
        assert_eq!(j.model.levels, 2);
    }

    #[test]
    fn unknown_key_names_line_and_key() {
        let e = parse("[surface]\nbuiltin = \"wave\"\n\n[model]\npanel_sise = 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("job.toml:5:"), "{e}");
        assert!(e.contains("panel_sise"), "{e}");
        let e = parse("[surface]\nbuiltin = \"wave\"\n[surface.wave]\nfoo = 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("job.toml:4:") && e.contains("foo"), "{e}");
    }

    #[test]
    fn contradictions_rejected() {
        assert!(parse("[model]\nkind = \"pq\"\n").is_err());
        assert!(parse("[surface]\nbuiltin = \"wave\"\nmesh = \"a.obj\"\n").is_err());
        let e = parse("[surface]\nbuiltin = \"wave\"\n[tolerances]\nplanarity = -1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("tolerances.planarity"), "{e}");
        let e = parse("[surface]\nbuiltin = \"wave\"\n[surface.torus]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("surface.torus"), "{e}");
    }

    #[test]
    fn bom_and_lone_cr_keep_lines_and_quotes_stay_short() {
        let e = parse("\u{feff}[surface]\rbuiltin = \"wave\"\r\r[model]\rpanel_sise = 3\r")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("job.toml:5:") && e.contains("panel_sise"),
            "{e}"
        );
        // CRLF stays CRLF (a lone CR only becomes LF).
        assert!(parse("[surface]\r\nbuiltin = \"wave\"\r\n").is_ok());
        let key = "k".repeat(5000);
        let e = parse(&format!("[surface]\nbuiltin = \"wave\"\n{key} = 1\n"))
            .unwrap_err()
            .to_string();
        assert!(e.len() < 400 && e.contains('…'), "{e}");
        assert_eq!(short_quotes("a `b\u{7}c` d"), "a `b\\u{7}c` d");
    }

    #[test]
    fn ranges_and_combinations_name_the_key() {
        for (body, key) in [
            ("[solver]\ndamping = 0\n", "solver.damping"),
            (
                "[solver]\ncloseness_floor = 0.5\n",
                "solver.closeness_floor",
            ),
            ("[solver]\nstall_window = 0\n", "solver.stall_window"),
            ("[beams]\n[axes]\ntwist_target = nan\n", "axes.twist_target"),
            ("[model]\nrows = 4\n", "model.rows"),
            ("[model]\nlayout = \"parameter\"\ncols = 0\n", "model.cols"),
            ("[model]\nlevels = 0\n", "model.levels"),
        ] {
            let e = parse(&format!("[surface]\nbuiltin = \"wave\"\n{body}"))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(&format!("job.toml: {key}:")), "{e}");
        }
        assert!(
            parse("[surface]\nbuiltin = \"wave\"\n[model]\nlayout = \"parameter\"\nrows = 4\n")
                .is_ok()
        );
    }

    #[test]
    fn every_numeric_key_has_a_range_that_holds_its_default_and_is_documented() {
        let job = all_tables_job().expect("every table parses");
        let values = job.numeric_values();
        assert!(values.len() > 100, "{}", values.len());
        let doc = include_str!("../docs/job-file.md");
        for (key, v) in &values {
            let r = RANGES
                .iter()
                .find(|r| r.key == key)
                .unwrap_or_else(|| panic!("{key} has no range in job::RANGES"));
            assert!(
                (r.least..=r.most).contains(v),
                "{key} default {v} outside {r:?}"
            );
        }
        for r in RANGES {
            assert!(r.least <= r.most, "{r:?}");
            let (table, key) = r.key.rsplit_once('.').unwrap();
            let line = doc
                .lines()
                .find(|l| l.starts_with(&format!("- `[{table}]`: ")))
                .unwrap_or_else(|| panic!("docs/job-file.md lists no ranges of [{table}]"));
            assert!(
                line.contains(&format!("`{key}` ")),
                "docs/job-file.md lacks the range of {}",
                r.key
            );
        }
        // Keys that are not set are not checked (no `model.rows` without rows).
        assert!(values.iter().all(|(k, _)| k != "model.rows"));
    }

    #[test]
    fn out_of_shop_range_values_name_key_range_and_default() {
        let e = parse("[surface]\nbuiltin = \"wave\"\n[fabrication]\nlabel_height = 1e300\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "job.toml: fabrication.label_height: is 1e300, but a value a shop could use lies between 1 and 1000 mm; the default is 50"
        );
        let e = parse("[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\nheights = [0, 1e300]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("model.dstrip.heights: is 1e300") && !e.contains("default"),
            "{e}"
        );
    }

    #[test]
    fn tables_the_kind_does_not_read_are_refused() {
        let e = |kind: &str, table: &str| {
            parse(&format!(
                "[surface]\nbuiltin = \"hypar\"\n[model]\nkind = \"{kind}\"\n{table}"
            ))
            .err()
            .map(|e| e.to_string())
        };
        let beams = e("ruled", "[beams]\n").unwrap();
        assert!(
            beams.starts_with("job.toml: [beams]: a `ruled` model does not read this table")
                && beams.contains("read by pq, conical, gridshell"),
            "{beams}"
        );
        assert!(
            e("ruled", "[fabrication]\n")
                .unwrap()
                .contains("pq, conical, gridshell, dstrip")
        );
        assert!(e("dstrip", "[axes]\n").is_some());
        assert!(e("conical", "[axes]\n").is_some());
        assert!(
            e("pq", "[axes]\n")
                .unwrap()
                .contains("only with a [beams] table")
        );
        // Where the kind reads them, even partly.
        assert_eq!(e("pq", "[beams]\n[axes]\n[nc1]\n"), None);
        assert_eq!(e("gridshell", "[axes]\n[nc1]\n"), None);
        assert_eq!(e("conical", "[beams]\n[nc1]\n"), None);
        assert_eq!(e("dstrip", "[fabrication]\n[solver]\n[output]\n"), None);
        assert_eq!(e("ruled", "[solver]\nmax_iterations = 5\n[output]\n"), None);
    }

    #[test]
    fn default_job_is_valid() {
        let j = Job::default_job();
        assert_eq!(j.name.as_deref(), Some("default"));
    }
}
