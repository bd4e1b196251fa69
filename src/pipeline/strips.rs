//! The D-strip route of a run (`model.kind = "dstrip"`, `model::dstrip`): strip models are
//! curves, not meshes, so they have their own stages after the design surface: initial
//! curves, design by subdivision, unrolling with a certificate (`fabricate::unroll`), figures,
//! tolerances and the strip outputs (`model.obj` with one group `S-<k>` per strip,
//! `strips.dxf`, `strips.csv`, previews, the report).

use super::Progress;
use super::{
    Design, Laps, OutputFile, SHEET_PREVIEW_WIDTH, SURFACE_OBJ_ACCURACY, coverage,
    fill_fabrication, output_error,
};
use crate::error::Error;
use crate::export::{self, obj::mesh_to_obj, stage::OutputLock};
use crate::fabricate;
use crate::job::Job;
use crate::math::{Real, Vec3};
use crate::mesh::PolyMesh;
use crate::model;
use crate::quality::{self, Stats};
use crate::report::{Level, Miss, Report};
use crate::solver::{self, IterationRecord};

/// Relative accuracy of the strip boundary polylines handed to fabrication and written to
/// `model.obj` (their lengths against the curves').
pub const STRIP_LENGTH_ACCURACY: Real = 1e-5;

/// The initial strip model of a job and the planes its curves are held in.
fn initial_strips(
    job: &Job,
    design: &Design,
    section: &crate::job::DstripSection,
) -> Result<(model::dstrip::StripModel, Vec<model::dstrip::CurvePlane>), Error> {
    let model_error =
        |e: &dyn std::fmt::Display| Error::Model(format!("{}: {e}", job.source.display()));
    let param = design
        .surface
        .parametric()
        .ok_or_else(|| model_error(&"D-strip models need a built-in design surface"))?;
    match section.init {
        crate::job::DstripInit::Sections => {
            let d = section.direction;
            let dir = Vec3::new(d[0], d[1], d[2]).normalize();
            let heights = match &section.heights {
                Some(h) => h.clone(),
                None => {
                    let tess = design.surface.surface().tessellate(1e-3);
                    let along = tess.vertices.iter().map(|p| dir.dot(p));
                    let (lo, hi) = along.fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    });
                    let count = ((hi - lo) / section.spacing).floor() as usize;
                    if count < 2 {
                        return Err(model_error(&format!(
                            "model.dstrip.spacing: {} mm leaves fewer than 2 sections over the surface's {:.0} mm; give a smaller spacing",
                            section.spacing,
                            hi - lo
                        )));
                    }
                    let inset = 0.5 * (hi - lo - (count - 1) as Real * section.spacing);
                    (0..count)
                        .map(|k| lo + inset + k as Real * section.spacing)
                        .collect()
                }
            };
            let (m, planes) =
                model::dstrip::init::from_sections(param, dir, &heights, section.control_points)
                    .map_err(|e| model_error(&e))?;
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
/// point `s` of the other), named `S-<k>`.
fn fabricate_strips(
    job: &Job,
    boundaries: Vec<(Vec<Vec3>, Vec<Vec3>)>,
) -> Result<fabricate::unroll::StripFabrication, Error> {
    let inputs: Vec<fabricate::unroll::StripInput> = boundaries
        .into_iter()
        .enumerate()
        .map(|(k, (a, b))| fabricate::unroll::StripInput {
            id: format!("S-{k}"),
            a,
            b,
        })
        .collect();
    let settings = fabricate::unroll::StripSettings {
        sheet: job.fabrication.clone(),
        ..Default::default()
    };
    fabricate::unroll::fabricate_strips(&inputs, &settings)
        .map_err(|e| Error::Model(format!("{}: strip unrolling: {e}", job.source.display())))
}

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
    let (start, planes) = initial_strips(job, design, &section)?;
    laps.lap("surface_and_init_s");
    let surface = design.surface.surface();
    let settings = model::dstrip::StripSettings {
        max_iterations: job.solver.max_iterations,
        developability_target_deg: section.developability_target_deg,
        samples_per_span: section.samples_per_span,
        closeness_weight: section.closeness_weight,
        fairness_weight: section.fairness_weight,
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
        .map(|(level, o)| Level {
            level,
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

    // The sampled strips: every curve at the same parameters, shared by its two strips.
    let count = strips.fabrication_samples(STRIP_LENGTH_ACCURACY);
    let boundaries: Vec<_> = (0..strips.strips())
        .map(|k| strips.strip_boundaries(k, count))
        .collect();
    let row = count + 1;
    let us: Vec<Real> = (0..=count).map(|s| s as Real / count as Real).collect();
    let mut mesh = PolyMesh::default();
    for i in 0..strips.curves.len() {
        mesh.vertices.extend(strips.polyline(i, &us));
    }
    for k in 0..strips.strips() {
        for s in 0..count {
            let (a, b) = (k * row + s, (k + 1) * row + s);
            mesh.faces.push(vec![a, a + 1, b + 1, b]);
        }
    }
    let fabricated = fabricate_strips(job, boundaries)?;

    let surface_mesh = surface.tessellate(SURFACE_OBJ_ACCURACY);
    let mut report = Report {
        tool: format!("panelize {}", env!("CARGO_PKG_VERSION")),
        job: job.name.clone().unwrap_or_else(|| "job".into()),
        model: "dstrip".into(),
        units: "mm".into(),
        surface: design.description.clone(),
        vertices: mesh.vertices.len(),
        faces: mesh.faces.len(),
        levels,
        coverage: coverage(&mesh, &surface_mesh),
        ..Report::default()
    };
    for (name, stats) in strips.figures(surface, section.samples_per_span.max(5)) {
        report.figures.insert(name.into(), stats);
    }
    for (name, stats) in start.figures(surface, section.samples_per_span.max(5)) {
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
    for f in quality::FIGURES
        .iter()
        .filter(|f| model::dstrip::REPORTED_FIGURES.contains(&f.name))
    {
        for &(key, job_key, statistic) in f.tolerances {
            let (Some(tolerance), Some(stats)) = (
                job.tolerances.get(job_key),
                report.figures.get(f.name).copied(),
            ) else {
                continue;
            };
            report.tolerances.insert(key.to_string(), tolerance);
            let value = if statistic == quality::Statistic::Max {
                stats.max
            } else {
                stats.mean
            };
            if value.is_nan() || value > tolerance {
                report.misses.push(Miss {
                    figure: f.name.into(),
                    statistic: statistic.as_str().into(),
                    value,
                    tolerance,
                });
            }
        }
    }
    report.ok = report.misses.is_empty();
    report.for_fabrication = report.ok;
    fill_fabrication(&mut report, &fabricated.layout);

    laps.lap("figures_s");
    progress.stage("writing outputs");
    let marking = if report.for_fabrication {
        "for fabrication"
    } else {
        "NOT FOR FABRICATION: see report.html"
    };
    let header = vec![
        format!("panelize {} job {}", env!("CARGO_PKG_VERSION"), report.job),
        marking.to_string(),
    ];
    let names: Vec<String> = (0..strips.strips()).map(|k| format!("S-{k}")).collect();
    let faces: Vec<Vec<usize>> = (0..strips.strips())
        .map(|k| (k * count..(k + 1) * count).collect())
        .collect();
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
    let dev = strips.developability_deg(&us);
    let values: Vec<Real> = (0..strips.strips())
        .flat_map(|k| (0..count).map(move |s| (k, s)))
        .map(|(k, s)| dev[k][s].max(dev[k][s + 1]))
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
    let dxf = export::strips::strips_dxf_string(&fabricated, &dxf_options)
        .map_err(|e| output_error("strips.dxf", e))?;
    files.push(("strips.dxf".into(), dxf.into_bytes()));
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

    let out_dir = out_lock.dir().to_path_buf();
    let io = |path: std::path::PathBuf| {
        move |source: std::io::Error| Error::Output {
            path: path.clone(),
            source,
        }
    };
    let mut stage = out_lock.stage()?;
    for (name, bytes) in &files {
        stage.write(name, bytes).map_err(io(out_dir.join(name)))?;
    }
    report.files = stage.files().to_vec();
    report
        .files
        .extend(["report.json".to_string(), "report.html".to_string()]);
    laps.lap("output_s");
    report.timings = laps.finish();
    let json = serde_json::to_string_pretty(&report).expect("report serialises");
    stage
        .write("report.json", json)
        .map_err(io(out_dir.clone()))?;
    let html =
        export::html::render_report_html(&report).map_err(|e| output_error("report.html", e))?;
    stage
        .write("report.html", html)
        .map_err(io(out_dir.clone()))?;
    stage.commit()?;
    Ok(report)
}
