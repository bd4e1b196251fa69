//! Writes a sample `report.html` with mesh and sheet previews into a folder, to look at the
//! report's layout without running a job: `cargo run --release --example report_preview -- DIR`.

use panelize::export::html::render_report_html;
use panelize::export::png::{
    ColorScale, MeshPreviewOptions, SheetPreviewOptions, mesh_preview, sheet_preview,
};
use panelize::math::{Vec2, Vec3};
use panelize::mesh::PolyMesh;
use panelize::quality::{Stats, planarity};
use panelize::report::{Level, Miss, PanelSummary, Report, SheetSummary};
use panelize::solver::IterationRecord;
use std::path::PathBuf;

/// A wavy 30×20 quad grid over 12 m × 8 m, like a canopy before optimisation.
fn wavy_grid() -> PolyMesh {
    PolyMesh::from_grid(20, 30, |r, c| {
        let (x, y) = (c as f64 * 400.0, r as f64 * 400.0);
        let z = 900.0 * (x / 2500.0).sin() * (y / 3000.0).cos() + 300.0 * (x * y / 9.0e6).sin();
        Vec3::new(x, y, z)
    })
}

fn history(n: usize, from: f64, to: f64) -> Vec<IterationRecord> {
    (1..=n)
        .map(|i| {
            let t = i as f64 / n as f64;
            let p = 10f64.powf(from.log10() + (to.log10() - from.log10()) * t.powf(0.8));
            IterationRecord {
                iteration: i,
                figures: [("planarity".to_string(), p)].into(),
                energy: 40.0 * p.sqrt() + 0.02,
                seconds: 0.05,
            }
        })
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).ok_or("usage: report_preview DIR")?);
    let failed = std::env::args().nth(2).is_some_and(|a| a == "--failed");
    std::fs::create_dir_all(dir.join("previews"))?;

    let mesh = wavy_grid();
    let before = planarity(&mesh);
    // Stand-in for the optimised mesh: same shape, planarity four decades lower.
    let after: Vec<f64> = before.iter().map(|p| p * 1e-4).collect();
    let opts = MeshPreviewOptions {
        title: "PLANARITY - INITIAL".into(),
        ..Default::default()
    };
    std::fs::write(
        dir.join("previews/model-planarity-initial.png"),
        mesh_preview(&mesh, &before, ColorScale::PLANARITY, &opts)?,
    )?;
    let opts = MeshPreviewOptions {
        title: "PLANARITY - FINAL".into(),
        ..Default::default()
    };
    std::fs::write(
        dir.join("previews/model-planarity.png"),
        mesh_preview(&mesh, &after, ColorScale::PLANARITY, &opts)?,
    )?;

    let mut r = Report {
        tool: "panelize 0.1.0".into(),
        job: "canopy".into(),
        model: "pq".into(),
        units: "mm".into(),
        surface: "builtin wave, 12000 × 8000 mm".into(),
        vertices: mesh.vertices.len(),
        faces: mesh.faces.len(),
        ok: !failed,
        for_fabrication: !failed,
        ..Default::default()
    };
    let fin = Stats::of(&after);
    r.initial_figures
        .insert("planarity".into(), Stats::of(&before));
    r.figures.insert(
        "planarity".into(),
        if failed {
            Stats { max: 3.2e-4, ..fin }
        } else {
            fin
        },
    );
    r.initial_figures.insert(
        "closeness".into(),
        Stats {
            max: 0.0,
            mean: 0.0,
            p95: 0.0,
        },
    );
    r.figures.insert(
        "closeness".into(),
        Stats {
            max: 1.1e-3,
            mean: 4.2e-4,
            p95: 8.7e-4,
        },
    );
    r.figures.insert(
        "fairness".into(),
        Stats {
            max: 0.083,
            mean: 0.021,
            p95: 0.052,
        },
    );
    r.initial_figures.insert(
        "fairness".into(),
        Stats {
            max: 0.071,
            mean: 0.019,
            p95: 0.047,
        },
    );
    r.tolerances.insert("planarity".into(), 1e-5);
    r.tolerances.insert("closeness".into(), 2e-3);
    r.tolerances.insert("closeness_mean".into(), 5e-4);
    if failed {
        r.misses.push(Miss {
            figure: "planarity".into(),
            statistic: "max".into(),
            value: 3.2e-4,
            tolerance: 1e-5,
            detail: None,
        });
    }
    r.levels.push(Level {
        level: 1,
        faces: 150,
        history: history(15, 1.2e-2, 6e-5),
        termination: "max_iterations".into(),
    });
    r.levels.push(Level {
        level: 2,
        faces: 600,
        history: history(15, 2e-3, 8e-7),
        termination: "converged".into(),
    });

    // Three sheets of 3210 × 2250 with 40 panels of about 700 × 380 in rows.
    let (sw, sh) = (3210.0, 2250.0);
    let per_sheet = [16usize, 16, 8];
    let mut k = 0;
    for (s, &n) in per_sheet.iter().enumerate() {
        let mut parts = Vec::new();
        let mut labels = Vec::new();
        for j in 0..n {
            let (x, y) = (40.0 + (j % 4) as f64 * 780.0, 40.0 + (j / 4) as f64 * 540.0);
            let skew = 30.0 * ((k as f64) * 0.7).sin();
            parts.push(vec![
                Vec2::new(x, y),
                Vec2::new(x + 720.0, y + skew.max(0.0)),
                Vec2::new(x + 720.0 - skew.abs(), y + 500.0),
                Vec2::new(x + skew.abs(), y + 480.0),
            ]);
            let id = format!("P-{}-{}", k / 8, k % 8);
            labels.push(id.clone());
            r.panels.push(PanelSummary {
                id,
                face: k,
                area: 3.5e5 + 1.0e3 * k as f64,
                planarity: after[k * 7 % after.len()] * if failed && k == 13 { 300.0 } else { 1.0 },
                flatten_deviation: 0.004 + 0.0003 * (k % 5) as f64,
                sheet: s + 1,
            });
            k += 1;
        }
        let file = format!("previews/sheet-{}.png", s + 1);
        let o = SheetPreviewOptions {
            title: format!("SHEET {} - {} PARTS", s + 1, n),
            ..Default::default()
        };
        let labels: Vec<&str> = labels.iter().map(String::as_str).collect();
        std::fs::write(dir.join(&file), sheet_preview(sw, sh, &parts, &labels, &o)?)?;
        let used = n as f64 * 3.5e5;
        r.sheets.push(SheetSummary {
            sheet: s + 1,
            width: sw,
            height: sh,
            parts: n,
            utilisation: used / (sw * sh),
        });
        r.previews.push(file);
    }
    r.utilisation = 40.0 * 3.5e5 / (3.0 * sw * sh);
    r.previews.insert(0, "previews/model-planarity.png".into());
    r.previews
        .insert(0, "previews/model-planarity-initial.png".into());
    r.files = [
        "report.json",
        "report.html",
        "surface.obj",
        "model.obj",
        "sheets/sheet-1.dxf",
        "panels.csv",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain(r.previews.iter().cloned())
    .collect();
    r.timings = [
        ("input", 0.012),
        ("model", 0.08),
        ("solve", 1.62),
        ("fabricate", 0.21),
        ("export", 0.35),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), *v))
    .collect();
    std::fs::write(dir.join("report.html"), render_report_html(&r)?)?;
    Ok(())
}
