//! The D-strip route of a run (`model.kind = "dstrip"`, `model::dstrip`): strip models are
//! curves, not meshes, so they have their own stages after the design surface: initial
//! curves, design by subdivision, unrolling with a certificate (`fabricate::unroll`), figures,
//! tolerances and the strip outputs (`model.obj` with one group `S-<k>` per strip,
//! the strip cut files (`sheets/strip-sheet-<n>.dxf`), `strips.csv`, previews, the report).

use super::Progress;
use super::{
    Design, Laps, OutputFile, SHEET_PREVIEW_WIDTH, SURFACE_OBJ_ACCURACY, coverage,
    fill_fabrication, output_error, report_head, unengraved_warning,
};
use crate::error::Error;
use crate::export::{self, obj::mesh_to_obj, stage::OutputLock};
use crate::fabricate;
use crate::job::Job;
use crate::math::{Real, Vec3};
use crate::model;
use crate::quality::Stats;
use crate::report::{Level, Miss, Report};
use crate::solver::{self, IterationRecord};
use std::fmt::Write;

/// Relative accuracy of the strip boundary polylines handed to fabrication and written to
/// `model.obj` (their lengths against the curves').
pub const STRIP_LENGTH_ACCURACY: Real = 1e-5;

/// The initial strip model of a job and the planes its curves are held in.
fn initial_strips(
    job: &Job,
    design: &Design,
    section: &crate::job::DstripSection,
    progress: &mut dyn Progress,
) -> Result<(model::dstrip::StripModel, Vec<model::dstrip::CurvePlane>), Error> {
    let model_error =
        |e: &dyn std::fmt::Display| Error::Model(format!("{}: {e}", job.source.display()));
    // A given quad mesh: its rows are the curves (the paper's Figure 11).
    if let Some(init) = &job.model.init {
        let path = job.resolve(init);
        let mesh = super::read_layout(job, design, &path)?;
        let file_error =
            |e: &dyn std::fmt::Display| Error::Model(format!("{}: {e}", path.display()));
        model::check_layout_faces(mesh.faces.len()).map_err(|e| file_error(&e))?;
        let start = model::dstrip::grid::from_quad_lines(
            &mesh,
            section.along,
            section.control_points,
            section.cover,
        )
        .map_err(|e| file_error(&e))?;
        model::dstrip::init::check_strip_size(
            (start.model.strips() + 1) as Real,
            section.control_points,
            job.model.levels,
            "model.init",
            "give a layout of fewer rows",
        )
        .map_err(|e| file_error(&e))?;
        progress.stage(&format!(
            "{}: the strips start on {} of its {} quads",
            init.display(),
            start.quads[0],
            start.quads[1]
        ));
        return Ok((start.model, Vec::new()));
    }
    // A design mesh has a fit (`design_surface`): the curves are traced on it, closeness is
    // measured against the mesh.
    let param = design.surface.parametric().ok_or_else(|| {
        model_error(&"the design surface has no parametrisation to trace strip curves on")
    })?;
    let covers = design
        .surface
        .fitted()
        .map(|f| move |u: Real, v: Real| f.covers(u, v));
    match section.init {
        crate::job::DstripInit::Sections => {
            let d = section.direction;
            let dir = Vec3::new(d[0], d[1], d[2]).normalize();
            let (control, levels) = (section.control_points, job.model.levels);
            // Given heights are kept; else sections from the lowest to the highest point,
            // and where a plane through an extreme misses the surface (its lowest or highest
            // point is a single point, not a level boundary), the sections inset as before.
            let (heights, fallback) = match &section.heights {
                Some(h) => {
                    let most = model::dstrip::init::max_start_curves(control, levels);
                    model::dstrip::init::check_strip_size(
                        h.len() as Real,
                        control,
                        levels,
                        "model.dstrip.heights",
                        &format!("give at most {most} heights"),
                    )
                    .map_err(|e| model_error(&e))?;
                    (h.clone(), None)
                }
                None => {
                    let tess = design.surface.surface().tessellate(1e-3);
                    let along = tess.vertices.iter().map(|p| dir.dot(p));
                    let (lo, hi) = along.fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    });
                    let h = model::dstrip::init::section_heights(
                        lo,
                        hi,
                        section.spacing,
                        control,
                        levels,
                    )
                    .map_err(|e| model_error(&e))?;
                    let inset = model::dstrip::init::inset_section_heights(lo, hi, section.spacing);
                    (h, Some(inset))
                }
            };
            let covers = covers.as_ref().map(|c| c as &dyn Fn(Real, Real) -> bool);
            let sections = |heights: &[Real]| {
                model::dstrip::init::from_sections_within(
                    param,
                    covers,
                    dir,
                    heights,
                    section.control_points,
                )
            };
            let (m, planes) = match (sections(&heights), fallback) {
                (Ok(done), _) => done,
                (Err(first), Some(inset)) => sections(&inset).map_err(|_| model_error(&first))?,
                (Err(e), None) => return Err(model_error(&e)),
            };
            Ok((
                m,
                if section.planar_sections {
                    planes
                } else {
                    Vec::new()
                },
            ))
        }
        crate::job::DstripInit::Pq => {
            let m = &job.model;
            let mesh = model::parameter_layout(param, m.rows, m.cols, m.panel_size, 1)
                .map_err(|e| model_error(&e))?;
            let rows = mesh.grid.map_or(mesh.faces.len(), |g| g.rows);
            model::dstrip::init::check_strip_size(
                (rows + 1) as Real,
                section.control_points,
                m.levels,
                "model.panel_size",
                "give a larger model.panel_size or fewer model.rows",
            )
            .map_err(|e| model_error(&e))?;
            let pq = solver::planarize(
                &mesh,
                design.surface.surface(),
                &job.solver,
                &mut solver::Silent,
            )?;
            let strips = model::dstrip::init::from_grid_rows(&pq.mesh, section.control_points)
                .map_err(|e| model_error(&e))?;
            Ok((strips, Vec::new()))
        }
    }
}

/// The strips unrolled, certified, split and nested (`fabricate::unroll`): each strip's two
/// boundary polylines, sampled at the same parameters (ruling `s` joins point `s` of one to
/// point `s` of the other), named `S-<k>`. A strip that cannot be developed was valid when
/// laid out, so it collapsed in the optimisation: it is left out of the cutting patterns. A
/// piece larger than the sheet needs more stock or closer curves: it is drawn alone on a sheet
/// of its own size, as an oversize panel is. Either is named in the returned warnings and
/// misses (a run whose outputs are not for fabrication), so the run writes its report even
/// when no strip is left. Pieces keep their strip's index.
fn fabricate_strips(
    job: &Job,
    boundaries: Vec<(Vec<Vec3>, Vec<Vec3>)>,
    marks: Vec<[Vec<Real>; 2]>,
) -> Result<(fabricate::unroll::StripFabrication, Vec<String>, Vec<Miss>), Error> {
    let inputs: Vec<fabricate::unroll::StripInput> = boundaries
        .into_iter()
        .zip(marks)
        .enumerate()
        .map(
            |(k, ((a, b), [marks_a, marks_b]))| fabricate::unroll::StripInput {
                id: format!("S-{k}"),
                a,
                b,
                marks: Some([marks_a, marks_b]),
            },
        )
        .collect();
    let settings = fabricate::unroll::StripSettings {
        sheet: job.fabrication.clone(),
        ..Default::default()
    };
    use fabricate::unroll::UnrollError;
    let (fabricated, left_out) =
        match fabricate::unroll::fabricate_strips_leaving_out(&inputs, &settings) {
            Ok(done) => done,
            // Every strip was left out: each one's reason, and nothing to nest.
            Err(UnrollError::BadStrip { .. } | UnrollError::QuadTooLarge { .. }) => {
                let left_out = inputs
                    .iter()
                    .filter_map(|i| {
                        fabricate::unroll::fabricate_strips_leaving_out(
                            std::slice::from_ref(i),
                            &settings,
                        )
                        .err()
                    })
                    .collect();
                let layout = fabricate::PanelLayout {
                    panels: Vec::new(),
                    placements: Vec::new(),
                    sheets: Vec::new(),
                    settings: settings.sheet.clone(),
                };
                let empty = fabricate::unroll::StripFabrication {
                    strips: Vec::new(),
                    pieces: Vec::new(),
                    layout,
                    settings: settings.clone(),
                    oversize: Vec::new(),
                    sheet_needed: None,
                };
                (empty, left_out)
            }
            Err(other) => {
                return Err(Error::Model(format!(
                    "{}: strip unrolling: {other}",
                    job.source.display()
                )));
            }
        };
    let total = inputs.len();
    let mut warnings = Vec::new();
    let mut misses = Vec::new();
    // Strips that collapsed while being made developable: the optimisation's result.
    let collapsed: Vec<&UnrollError> = left_out
        .iter()
        .filter(|e| !matches!(e, UnrollError::QuadTooLarge { .. }))
        .collect();
    for e in &collapsed {
        warnings.push(format!(
            "{e}; it is left out of the strip cut files and strips.csv: the strip collapsed in the \
             optimisation while being made developable: lay the curves another way (another \
             `model.dstrip.spacing`, `heights` or `direction`) or give fewer \
             `model.dstrip.control_points`"
        ));
    }
    if !collapsed.is_empty() {
        misses.push(Miss {
            figure: "strips_collapsed".into(),
            statistic: "count".into(),
            value: collapsed.len() as Real,
            tolerance: 0.0,
            detail: Some(format!(
                "{} of {total} strips ({}) collapsed while being made developable and are left \
                 out of the cutting patterns: lay the curves another way (model.dstrip.spacing, \
                 heights, direction) or give fewer model.dstrip.control_points",
                collapsed.len(),
                strip_names(collapsed.iter().copied())
            )),
        });
    }
    // Pieces larger than the sheet: the stock's doing (or curves too far apart), not the
    // optimisation's. Each is drawn alone on a sheet of its own size, as oversize panels are;
    // the sheet asked for holds every part between two rulings, so a rerun on it nests every
    // piece on stock.
    if let (Some(largest), Some((need_w, need_h))) =
        (fabricated.oversize.first(), fabricated.sheet_needed)
    {
        let sheet = &settings.sheet;
        let id = |o: &fabricate::nesting::Oversize| fabricated.layout.panels[o.panel].id.as_str();
        let mut strips: Vec<usize> = fabricated
            .oversize
            .iter()
            .map(|o| fabricated.pieces[o.panel].strip)
            .collect();
        strips.sort_unstable();
        strips.dedup();
        let ids: Vec<&str> = fabricated.oversize.iter().map(id).collect();
        let more = if ids.len() > 5 { ", …" } else { "" };
        let detail = format!(
            "{} of {} pieces ({}{more}) of {} of {total} strips fit no sheet of \
             fabrication.sheet_width × sheet_height = {} × {} with margin {}; the largest, {}, \
             needs {:.1} × {:.1}: give fabrication.sheet_width ≥ {need_w:.0} and \
             fabrication.sheet_height ≥ {need_h:.0}, or lay the curves closer together (a \
             smaller model.dstrip.spacing, more heights)",
            ids.len(),
            fabricated.pieces.len(),
            ids[..ids.len().min(5)].join(", "),
            strips.len(),
            sheet.sheet_width,
            sheet.sheet_height,
            sheet.margin,
            id(largest),
            largest.width,
            largest.height,
        );
        warnings.push(format!(
            "{detail}; each is drawn alone in the strip cut files on a sheet of its own size, which is \
             not the stock"
        ));
        misses.push(Miss {
            figure: "strips_too_large_for_sheet".into(),
            statistic: "count".into(),
            value: ids.len() as Real,
            tolerance: 0.0,
            detail: Some(detail),
        });
    }
    // A strip that fits not even the sheet asked for (rounding at the sheet's edge): left out
    // and named, never passed over in silence.
    let unplaced: Vec<&UnrollError> = left_out
        .iter()
        .filter(|e| matches!(e, UnrollError::QuadTooLarge { .. }))
        .collect();
    for e in &unplaced {
        warnings.push(format!(
            "{e}; it is left out of the strip cut files and strips.csv: give a larger \
             fabrication.sheet_width and sheet_height"
        ));
    }
    if !unplaced.is_empty() && fabricated.oversize.is_empty() {
        misses.push(Miss {
            figure: "strips_too_large_for_sheet".into(),
            statistic: "count".into(),
            value: unplaced.len() as Real,
            tolerance: 0.0,
            detail: Some(format!(
                "{} of {total} strips ({}) have a part between two rulings that fits no sheet: \
                 give a larger fabrication.sheet_width and sheet_height",
                unplaced.len(),
                strip_names(unplaced.iter().copied())
            )),
        });
    }
    Ok((fabricated, warnings, misses))
}

/// The first few strips of `errors` by ID, for a miss.
fn strip_names<'a>(errors: impl Iterator<Item = &'a fabricate::unroll::UnrollError>) -> String {
    use fabricate::unroll::UnrollError;
    let ids: Vec<&str> = errors
        .filter_map(|e| match e {
            UnrollError::QuadTooLarge { strip, .. } | UnrollError::BadStrip { strip, .. } => {
                Some(strip.as_str())
            }
            _ => None,
        })
        .collect();
    let more = if ids.len() > 5 { ", …" } else { "" };
    format!("{}{more}", ids[..ids.len().min(5)].join(", "))
}

/// Samples per span at which the report measures the strips: eight times the solver's
/// default, so a fold between the solver's samples shows in the figures.
const REPORT_SAMPLES_PER_SPAN: usize = 24;

/// A D-strip run: initial curves, design by subdivision over `model.levels`, figures,
/// tolerances, and the outputs (`model.obj` with one group `S-<k>` per strip, `surface.obj`,
/// the report and a developability preview).
pub(super) fn run_strips(
    job: &Job,
    design: &Design,
    out_lock: OutputLock,
    mut laps: Laps,
    progress: &mut dyn Progress,
) -> Result<Report, Error> {
    let section = job.model.dstrip.clone().unwrap_or_default();
    progress.stage("laying out the strip curves");
    let (start, planes) = initial_strips(job, design, &section, progress)?;
    laps.lap("surface_and_init_s");
    let surface = design.surface.surface();
    let settings = model::dstrip::StripSettings {
        max_iterations: job.solver.max_iterations,
        developability_target_deg: section.developability_target_deg,
        samples_per_span: section.samples_per_span,
        closeness_weight: section.closeness_weight,
        fairness_weight: section.fairness_weight,
        polish_below_deg: section.polish_below_deg,
        projection_normal_stiffness: section.projection_normal_stiffness,
        projection_across_stiffness: section.projection_across_stiffness,
        ..Default::default()
    };
    progress.stage(&format!(
        "optimising {} strips over {} levels",
        start.strips(),
        job.model.levels
    ));
    let outcomes =
        model::dstrip::design_by_subdivision(&start, surface, &planes, &settings, job.model.levels)
            .map_err(|e| Error::Model(format!("{}: {e}", job.source.display())))?;
    laps.lap("solve_s");
    let strips = outcomes.last().expect("at least one level").model.clone();
    let levels: Vec<Level> = outcomes
        .iter()
        .enumerate()
        .map(|(k, o)| Level {
            level: k + 1,
            faces: o.model.strips(),
            history: o
                .history
                .iter()
                .map(|h| IterationRecord {
                    iteration: h.iteration,
                    figures: [(
                        "strip_developability_deg".to_string(),
                        h.max_developability_deg,
                    )]
                    .into(),
                    energy: h.energy,
                    seconds: 0.0,
                })
                .collect(),
            termination: if o.converged {
                "converged"
            } else {
                "max_iterations"
            }
            .to_string(),
        })
        .collect();

    // The sampled strips: every curve at the same parameters `g / count` over its active
    // range, shared by its strips, each strip over its own range.
    let count = strips.fabrication_samples(STRIP_LENGTH_ACCURACY);
    let boundaries: Vec<_> = (0..strips.strips())
        .map(|k| strips.strip_boundaries(k, count))
        .collect();
    let (mesh, faces) = model::dstrip::sampled::strip_mesh(&strips, count);
    let marks = model::dstrip::sampled::match_marks(
        &strips,
        count,
        fabricate::unroll::StripSettings::default().match_spacing,
    );
    let (fabricated, left_out, left_out_misses) = fabricate_strips(job, boundaries, marks)?;

    let surface_mesh = surface.tessellate(SURFACE_OBJ_ACCURACY);
    let mut report = Report {
        vertices: mesh.vertices.len(),
        faces: mesh.faces.len(),
        levels,
        coverage: coverage(&mesh, &surface_mesh),
        ..report_head(job, design)
    };
    let report_per_span = section.samples_per_span.max(REPORT_SAMPLES_PER_SPAN);
    for (name, stats) in strips.figures(surface, report_per_span) {
        report.figures.insert(name.into(), stats);
    }
    for (name, stats) in start.figures(surface, report_per_span) {
        report.initial_figures.insert(name.into(), stats);
    }
    let per_strip = |f: fn(&fabricate::unroll::UnrolledStrip) -> Real| {
        Stats::of(&fabricated.strips.iter().map(f).collect::<Vec<_>>())
    };
    report.figures.insert(
        "unroll_distortion".into(),
        per_strip(|s| s.unroll_distortion_max),
    );
    report.figures.insert(
        "development_mismatch_mm".into(),
        per_strip(|s| s.development_mismatch),
    );
    // A figure the model cannot form (the kink of a single strip) is not a miss.
    let mut checked = super::check_figures(job, &mut report, |_| None, |_| false);
    // A design mesh's fit is checked as for mesh kinds.
    if let Some(fit) = design.surface.fitted() {
        super::add_fit_figure(&mut report, fit.summary());
    }
    // Coverage as for panels: strips the tool lays out (sections, the run's own PQ rows, or
    // the largest block of a given mesh's quads) must cover the design surface; strips on
    // every quad of a designer's own mesh (`cover = "all"`) are the designer's layout,
    // checked only when the job sets `tolerances.coverage`.
    let own_layout = job.model.init.is_some() && section.cover == model::dstrip::grid::Cover::All;
    super::check_coverage(job, !own_layout, &mut report);
    super::finish_checks(&mut report, &mut checked);
    let advice = if own_layout {
        "extend the layout over them (or set tolerances.coverage to check it)"
    } else if job.model.init.is_some() {
        "start the strips on every quad (model.dstrip.cover = \"all\"), or set a lower \
         tolerances.coverage if the design leaves them open"
    } else {
        "lay the sections over the whole surface (model.dstrip.heights from its lowest to its \
         highest point, another model.dstrip.direction), or set a lower tolerances.coverage if \
         the design leaves them open"
    };
    super::name_bare_regions(job, own_layout, &mesh, &surface_mesh, advice, &mut report);
    report.diagnosis = strip_diagnosis(
        &strips,
        surface,
        &strips.sample_parameters(report_per_span),
        &fabricated,
        &report.misses,
    );
    if !left_out_misses.is_empty() {
        report.misses.extend(left_out_misses);
        report.warnings.extend(left_out);
        report.ok = false;
        report.for_fabrication = false;
    }
    fill_fabrication(&mut report, &fabricated.layout);
    let bare = export::strips::unlabelled_pieces(&fabricated);
    if !bare.is_empty() {
        let ids: Vec<&str> = bare.iter().map(String::as_str).collect();
        report.warnings.push(unengraved_warning(
            &ids,
            &fabricated.layout.settings,
            "no ENGRAVE or LABEL in the strip cut files",
        ));
    }

    laps.lap("figures_s");
    progress.stage("writing outputs");
    let marking = export::marking::Marking::of(report.for_fabrication);
    let header = export::marking::file_header(&report.job, marking);
    let names: Vec<String> = (0..strips.strips()).map(|k| format!("S-{k}")).collect();
    let groups: Vec<export::obj::ObjGroup> = names
        .iter()
        .zip(&faces)
        .map(|(name, faces)| export::obj::ObjGroup { name, faces })
        .collect();
    let mut files: Vec<OutputFile> = vec![
        (
            "surface.obj".into(),
            mesh_to_obj(&surface_mesh, &header, None).into_bytes(),
        ),
        (
            "model.obj".into(),
            mesh_to_obj(&mesh, &header, Some(&groups)).into_bytes(),
        ),
    ];
    // Each quad shows the largest developability of its two rulings.
    let us: Vec<Real> = (0..=count).map(|s| s as Real / count as Real).collect();
    let dev = strips.developability_deg(&us);
    let values: Vec<Real> = dev
        .iter()
        .flat_map(|d| d.windows(2).map(|w| w[0].max(w[1])))
        .collect();
    let name = "previews/developability.png";
    let outline: Vec<[Vec3; 2]> = surface_mesh
        .boundary_edges()
        .into_iter()
        .map(|(a, b)| [surface_mesh.vertices[a], surface_mesh.vertices[b]])
        .collect();
    let options = export::png::MeshPreviewOptions {
        title: "STRIP DEVELOPABILITY (DEG)".into(),
        outline,
        ..Default::default()
    };
    let scale = export::png::ColorScale::Log {
        min: 1e-6,
        max: 1.0,
    };
    let png = export::png::mesh_preview(&mesh, &values, scale, &options)
        .map_err(|e| output_error(name, e))?;
    report.previews = vec![name.to_string()];
    files.push((name.to_string(), png));
    let dxf_options = export::dxf::DxfOptions {
        version: job.output.dxf_version,
        for_fabrication: report.for_fabrication,
        ..Default::default()
    };
    let title = export::dxf::SheetTitle::of(
        &report.job,
        "STRIPS",
        &fabricated.layout.settings,
        &job.output.revision,
    );
    for (name, sheet) in
        super::cut_file_names(job, "strip-", "strips.dxf", &fabricated.layout.sheets)
    {
        let dxf = export::strips::strips_dxf_sheet(&fabricated, &dxf_options, &title, sheet)
            .map_err(|e| output_error(&name, e))?;
        files.push((name, dxf.into_bytes()));
    }
    files.push((
        "strips.csv".into(),
        export::strips::strips_csv(&fabricated, report.for_fabrication),
    ));
    let sheets = export::strips::strip_sheet_previews(&fabricated, SHEET_PREVIEW_WIDTH)
        .map_err(|e| output_error("previews/strip-sheet", e))?;
    for (name, png) in sheets.into_iter().take(job.output.sheet_previews) {
        let name = format!("previews/{name}");
        report.previews.push(name.clone());
        files.push((name, png));
    }

    super::write_staged(out_lock, &files, report, laps)
}

/// Most strips named one by one in a diagnosis; the rest are counted.
pub const DIAGNOSIS_STRIPS: usize = 12;

/// One strip's share of a missed figure: its own value of the figure's statistic, and where
/// its worst sample is.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StripMiss {
    /// `S-<k>`.
    pub id: String,
    /// The figure, as in `quality::FIGURES`.
    pub figure: String,
    /// `max` or `mean`.
    pub statistic: String,
    /// The strip's own value of `statistic`.
    pub value: Real,
    /// The tolerance it exceeds.
    pub tolerance: Real,
    /// Curve parameter of the worst sample (`u` in `[0, 1]`), for figures sampled along the
    /// strip; `None` for figures of the whole development.
    pub u: Option<Real>,
    /// The worst sample in model coordinates (mm): the middle of the ruling, or the curve
    /// point furthest from the design surface.
    pub at: Vec3,
}

/// A figure's value at one sample of a strip, the sample's curve parameter (if any) and place.
type Sampled = (Real, Option<Real>, Vec3);

/// Per strip, for every missed figure: the strips whose own value misses the tolerance, worst
/// first (value over tolerance). Strip figures are measured on the strip model at `us`
/// (developability at the rulings, closeness at both boundary curves) and on the
/// developments (distortion, mismatch).
pub(crate) fn strip_misses(
    strips: &model::dstrip::StripModel,
    surface: &dyn crate::surfaces::Surface,
    us: &[Real],
    fabricated: &fabricate::unroll::StripFabrication,
    misses: &[Miss],
) -> Vec<StripMiss> {
    let n = strips.strips();
    let diag = surface.bbox().diagonal();
    // Per strip: sample values and their places (u, point).
    let mut per_figure: Vec<(&str, Vec<Vec<Sampled>>)> = Vec::new();
    let missed = |f: &str| misses.iter().any(|m| m.figure == f);
    if missed("strip_developability_deg") {
        let dev = strips.developability_deg(us);
        let values = (0..n)
            .map(|k| {
                let s = strips.strips[k];
                let uk = strips.restrict(s.range, us);
                let (a, b) = (strips.polyline(s.a, &uk), strips.polyline(s.b, &uk));
                (0..uk.len())
                    .map(|t| (dev[k][t], Some(uk[t]), (a[t] + b[t]) * 0.5))
                    .collect()
            })
            .collect();
        per_figure.push(("strip_developability_deg", values));
    }
    if missed("closeness") {
        // Each strip's two curves over its own range.
        let side = |i: usize, uk: &[Real]| -> Vec<Sampled> {
            strips
                .polyline(i, uk)
                .into_iter()
                .zip(uk)
                .map(|(p, &u)| {
                    (
                        (surface.closest_point(&p).point - p).norm() / diag,
                        Some(u),
                        p,
                    )
                })
                .collect()
        };
        let values = strips
            .strips
            .iter()
            .map(|s| {
                let uk = strips.restrict(s.range, us);
                let mut v = side(s.a, &uk);
                v.extend(side(s.b, &uk));
                v
            })
            .collect();
        per_figure.push(("closeness", values));
    }
    for (figure, f) in [
        (
            "unroll_distortion",
            (|s: &fabricate::unroll::UnrolledStrip| s.unroll_distortion_max)
                as fn(&fabricate::unroll::UnrolledStrip) -> Real,
        ),
        ("development_mismatch_mm", |s| s.development_mismatch),
    ] {
        if missed(figure) {
            let values = (0..n)
                .map(|k| {
                    let s = strips.strips[k];
                    let [u0, u1] = s.range;
                    let u = 0.5 * (u0 + u1);
                    let (a, b) = (strips.eval(s.a, u).0, strips.eval(s.b, u).0);
                    // A strip left out of the cutting patterns is named in the warnings.
                    let id = format!("S-{k}");
                    fabricated
                        .strips
                        .iter()
                        .find(|s| s.id == id)
                        .map(|s| (f(s), None, (a + b) * 0.5))
                        .into_iter()
                        .collect()
                })
                .collect();
            per_figure.push((figure, values));
        }
    }
    let mut out = Vec::new();
    for m in misses {
        let Some((_, values)) = per_figure.iter().find(|(f, _)| *f == m.figure) else {
            continue;
        };
        for (k, samples) in values.iter().enumerate() {
            if samples.is_empty() {
                continue;
            }
            let worst = samples
                .iter()
                .copied()
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .unwrap_or((Real::NAN, None, Vec3::zeros()));
            let value = if m.statistic == "mean" {
                samples.iter().map(|s| s.0).sum::<Real>() / samples.len().max(1) as Real
            } else {
                worst.0
            };
            if value.is_nan() || value > m.tolerance {
                out.push(StripMiss {
                    id: format!("S-{k}"),
                    figure: m.figure.clone(),
                    statistic: m.statistic.clone(),
                    value,
                    tolerance: m.tolerance,
                    u: worst.1,
                    at: worst.2,
                });
            }
        }
    }
    let factor = |s: &StripMiss| {
        if s.value.is_nan() {
            Real::INFINITY
        } else {
            s.value / s.tolerance
        }
    };
    out.sort_by(|a, b| factor(b).total_cmp(&factor(a)));
    out
}

/// The report's diagnosis of a strip run that missed: which strips, which figure, by how
/// much and where, worst first, and what to do. `None` when nothing missed.
fn strip_diagnosis(
    strips: &model::dstrip::StripModel,
    surface: &dyn crate::surfaces::Surface,
    us: &[Real],
    fabricated: &fabricate::unroll::StripFabrication,
    misses: &[Miss],
) -> Option<String> {
    if misses.is_empty() {
        return None;
    }
    let found = strip_misses(strips, surface, us, fabricated, misses);
    if found.is_empty() {
        return None;
    }
    let mut ids: Vec<&str> = found.iter().map(|s| s.id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    let mut d = format!(
        "The strips cannot follow the design surface within tolerance in {} of {} strips; worst first: ",
        ids.len(),
        strips.strips()
    );
    let parts: Vec<String> = found
        .iter()
        .take(DIAGNOSIS_STRIPS)
        .map(|s| {
            let at = s.at.map(|c| c.round() + 0.0);
            let place = match s.u {
                Some(u) => format!("at u = {u:.3}"),
                None => "middle".to_string(),
            };
            format!(
                "strip {} {} {} = {} > {} ({:.1}x) {place} ({:.0}, {:.0}, {:.0}) mm",
                s.id,
                s.figure,
                s.statistic,
                super::figure_value(&s.figure, s.value),
                super::figure_value(&s.figure, s.tolerance),
                s.value / s.tolerance,
                at.x,
                at.y,
                at.z
            )
        })
        .collect();
    d.push_str(&parts.join("; "));
    if found.len() > DIAGNOSIS_STRIPS {
        let _ = write!(d, "; and {} more", found.len() - DIAGNOSIS_STRIPS);
    }
    d.push_str(
        ". Where the surface is strongly doubly curved, developable strips between curves this \
         far apart must leave it or twist: give more curves (a smaller `model.dstrip.spacing`, \
         more `heights` or `rows`), more `model.levels`, or more control points.",
    );
    Some(d)
}

/// The first line of the command-line summary of a strip run (`None` for other models): strips
/// of the model, the pieces they were cut into, and the sheets.
pub(crate) fn headline(report: &Report) -> Option<String> {
    if report.model != "dstrip" {
        return None;
    }
    let strips = report.levels.last().map_or(0, |l| l.faces);
    Some(format!(
        "job {}: {strips} strips covering {:.1} % of the design surface, cut into {} pieces on {} sheets (utilisation {:.1} %)",
        crate::export::marking::job_line(&report.job),
        100.0 * report.coverage,
        report.panels.len(),
        report.sheets.len(),
        100.0 * report.utilisation
    ))
}
