//! The job file: which surface, which model, weights, tolerances, sheets and outputs.
//!
//! TOML read with serde; unknown keys are rejected with file, line and key. Every key has a
//! default, so the smallest useful job names only a surface.

use crate::export::dxf::DxfVersion;
use crate::fabricate::FabricationSettings;
use crate::math::Real;
use crate::solver::SolverSettings;
use crate::surfaces::{DomeParams, HyparParams, RevolutionParams, TorusParams, WaveParams};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The job run when `panelize run` is given no job file.
pub const DEFAULT_JOB: &str = include_str!("../samples/default.toml");

/// A problem with a job file.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The job file could not be read.
    #[error("{file}: cannot read job file: {source}")]
    Io {
        /// Job file.
        file: PathBuf,
        /// Underlying error.
        source: std::io::Error,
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
    /// Developable strip model (not available yet).
    Dstrip,
    /// Ruled strip model for hot-wire cutting (not available yet).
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
            Builtin::Revolution => "revolution",
            Builtin::Wave => "wave",
        }
    }
}

/// How the initial quad layout of an analytic surface is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// Along principal curvature lines (a conjugate network: the best start for planarity).
    #[default]
    Principal,
    /// Along the surface's parameter lines.
    Parameter,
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
    /// Parameters of `builtin = "revolution"`.
    pub revolution: Option<RevolutionParams>,
    /// Parameters of `builtin = "wave"`.
    pub wave: Option<WaveParams>,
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
    /// Max beam twist in degrees over beams between interior nodes (conical default 0.001;
    /// other models: no check unless given).
    pub beam_twist_deg: Option<Real>,
    /// Least coverage (model area over design-surface area). Default 0.995 for layouts
    /// generated on a `pq` model (trimmed to the boundary); a designer's own layout and
    /// conical or gridshell models are checked only when the job sets it.
    pub coverage: Option<Real>,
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
            coverage: None,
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
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            dir: None,
            dxf_version: DxfVersion::default(),
            sheet_previews: 40,
        }
    }
}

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
}

impl Job {
    /// Reads and validates a job file.
    pub fn load(path: &Path) -> Result<Job, JobError> {
        let text = std::fs::read_to_string(path).map_err(|source| JobError::Io {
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
    pub fn parse(text: &str, file: &Path, base_dir: &Path) -> Result<Job, JobError> {
        let mut job: Job = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((1, 1));
            JobError::Parse {
                file: file.to_path_buf(),
                line,
                column,
                message: e.message().trim().to_string(),
            }
        })?;
        job.base_dir = base_dir.to_path_buf();
        job.source = file.to_path_buf();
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
            (None, None) => return Err(self.invalid("surface", "give either `mesh = \"file.obj\"` or `builtin = \"wave\"` (dome, torus, hypar, revolution, wave)")),
            (Some(_), Some(_)) => return Err(self.invalid("surface", "`mesh` and `builtin` exclude each other; keep one")),
            _ => {}
        }
        let given = [
            ("dome", s.dome.is_some(), Builtin::Dome),
            ("torus", s.torus.is_some(), Builtin::Torus),
            ("hypar", s.hypar.is_some(), Builtin::Hypar),
            ("revolution", s.revolution.is_some(), Builtin::Revolution),
            ("wave", s.wave.is_some(), Builtin::Wave),
        ];
        for (name, present, kind) in given {
            if present && s.builtin != Some(kind) {
                return Err(self.invalid(&format!("surface.{name}"), format!("parameters for `{name}` are given but the surface is not `builtin = \"{name}\"`")));
            }
        }
        let m = &self.model;
        if !matches!(
            m.kind,
            ModelKind::Pq | ModelKind::Conical | ModelKind::Gridshell
        ) {
            return Err(self.invalid(
                "model.kind",
                format!(
                    "model `{:?}` is not available in this version; use `pq`, `conical` or `gridshell`",
                    m.kind
                )
                .to_lowercase(),
            ));
        }
        if !(m.offset.is_finite() && m.offset != 0.0) {
            return Err(self.invalid(
                "model.offset",
                "must be a non-zero face distance in mm (negative: against the face normals)",
            ));
        }
        if !(m.panel_size.is_finite() && m.panel_size > 0.0) {
            return Err(self.invalid("model.panel_size", "must be a positive length in mm"));
        }
        if m.rows == Some(0) || m.cols == Some(0) {
            return Err(self.invalid("model.rows", "rows and cols must be at least 1"));
        }
        if !(1..=6).contains(&m.levels) {
            return Err(self.invalid("model.levels", "must be between 1 and 6"));
        }
        if !(m.min_panel_fraction.is_finite() && (0.0..1.0).contains(&m.min_panel_fraction)) {
            return Err(self.invalid(
                "model.min_panel_fraction",
                "must be at least 0 and below 1 (a fraction of panel_size²)",
            ));
        }
        let so = &self.solver;
        for (key, v) in [
            ("solver.closeness_weight", so.closeness_weight),
            ("solver.fairness_weight", so.fairness_weight),
            ("solver.damping", so.damping),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(self.invalid(key, "must be a non-negative number"));
            }
        }
        if !(so.fairness_decay.is_finite() && so.fairness_decay > 0.0 && so.fairness_decay <= 1.0) {
            return Err(self.invalid("solver.fairness_decay", "must be in (0, 1]"));
        }
        for (key, v) in [
            ("solver.planarity_target", so.planarity_target),
            ("solver.conical_target", so.conical_target),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(self.invalid(key, "must be a positive number"));
            }
        }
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
        if let Some(c) = t.coverage
            && !(c.is_finite() && (0.0..=1.0).contains(&c))
        {
            return Err(self.invalid(
                "tolerances.coverage",
                "must be a fraction between 0 and 1 (0 turns the check off)",
            ));
        }
        self.fabrication
            .validate()
            .map_err(|e| self.invalid("fabrication", e.to_string()))?;
        if let Some(b) = &self.beams {
            b.validate()
                .map_err(|e| self.invalid("beams", e.to_string()))?;
        }
        if let Some(n) = &self.nc1 {
            n.validate()
                .map_err(|e| self.invalid("nc1", e.to_string()))?;
            if m.kind == ModelKind::Pq && self.beams.is_none() {
                return Err(self.invalid(
                    "nc1",
                    "NC1 files are written per beam, and a `pq` job lays out beams only with a [beams] table; add one",
                ));
            }
        }
        let a = &self.axes;
        for (key, v) in [
            ("axes.power", a.power),
            ("axes.smoothness_weight", a.smoothness_weight),
            ("axes.normal_weight", a.normal_weight),
            ("axes.damping", a.damping),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(self.invalid(key, "must be a non-negative number"));
            }
        }
        if a.power < 2.0 {
            return Err(self.invalid("axes.power", "must be at least 2 (2 = least squares)"));
        }
        Ok(())
    }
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
    fn minimal_job() {
        let j = parse(
            "[surface]\nmesh = \"roof.obj\"\n[model]\nkind = \"pq\"\ninit = \"layout.obj\"\n",
        )
        .unwrap();
        assert_eq!(j.fabrication.joint_gap, 0.0);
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
    fn default_job_is_valid() {
        let j = Job::default_job();
        assert_eq!(j.name.as_deref(), Some("default"));
    }
}
