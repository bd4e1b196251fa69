//! Outcomes of the design, the same for every model kind: a generated layout that leaves the
//! design surface bare, parts too large for the sheet, parts too small for the joint and strips
//! too wide for the sheet all end with exit 1, the outputs written and marked not for
//! fabrication, and one `MISSED` line naming the figure, the parts and the keys with a value
//! that works. Checked from what the run wrote: `model.obj`, `report.json`, the sheet files.

mod common;
use common::*;
use panelize::math::{Real, Vec2};
use panelize::mesh::PolyMesh;
use std::path::Path;

/// `panelize run JOB --out OUT` (not quiet: the summary with its `MISSED` lines is printed).
fn run_loud(cwd: &Path, job: &Path, out: &Path) -> std::process::Output {
    panelize(
        cwd,
        &["run", job.to_str().unwrap(), "--out", out.to_str().unwrap()],
    )
}

/// The report's misses by figure.
fn miss<'a>(report: &'a serde_json::Value, figure: &str) -> Option<&'a serde_json::Value> {
    report["misses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["figure"] == figure)
}

/// Writes `samples/<name>.toml` plus `extra` into `dir` (mesh paths made absolute).
fn sample_job(dir: &Path, name: &str, extra: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root().join(format!("samples/{name}.toml"))).unwrap();
    let samples = root().join("samples");
    let text = text.replace(
        "mesh = \"",
        &format!(
            "mesh = \"{}/",
            samples.display().to_string().replace('\\', "/")
        ),
    );
    let job = dir.join(format!("{name}.toml"));
    std::fs::write(&job, format!("{text}\n{extra}")).unwrap();
    job
}

/// The first number after `key` in `text`.
fn number_after(text: &str, key: &str) -> Real {
    let at = text
        .find(key)
        .unwrap_or_else(|| panic!("{key:?} in {text}"))
        + key.len();
    let digits: String = text[at..]
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    digits
        .parse()
        .unwrap_or_else(|_| panic!("number after {key:?} in {text}"))
}

/// The outputs a run that missed must still leave, marked not for fabrication.
fn assert_written_not_for_fabrication(out: &Path, files: &[&str], label: &str) {
    for f in files {
        assert!(out.join(f).is_file(), "{label}: {f} not written");
    }
    let report = read_report(out);
    assert_eq!(report["ok"], false, "{label}");
    assert_eq!(report["for_fabrication"], false, "{label}");
}

/// The smallest bounding rectangle of a polygon (long side, short side), by trying every
/// direction in steps of 0.02° and refining around the best: independent of the nester's own.
fn min_rect(points: &[Vec2]) -> (Real, Real) {
    let size = |a: Real| {
        let (c, s) = (a.cos(), a.sin());
        let (mut lo, mut hi) = (
            Vec2::repeat(Real::INFINITY),
            Vec2::repeat(Real::NEG_INFINITY),
        );
        for p in points {
            let q = Vec2::new(c * p.x - s * p.y, s * p.x + c * p.y);
            lo = lo.inf(&q);
            hi = hi.sup(&q);
        }
        let d = hi - lo;
        (d.x.max(d.y), d.x.min(d.y))
    };
    let mut best = (0.0, Real::INFINITY);
    for k in 0..9000 {
        let a = (k as Real) * std::f64::consts::PI / 2.0 / 9000.0;
        let (w, h) = size(a);
        if w * h < best.1 {
            best = (a, w * h);
        }
    }
    size(best.0)
}

/// The cut outlines of a panels DXF.
fn cut_outlines(out: &Path, prefix: &str) -> Vec<Vec<Vec2>> {
    sheet_files(out, prefix)
        .iter()
        .flat_map(|f| read_dxf_polylines(f))
        .filter(|p| p.layer == "CUT" && p.closed)
        .map(|p| p.points)
        .collect()
}

/// `tests/fixtures/lilium.obj` (a real freeform shell, triangle mesh, about 2 × 2 × 0.55 units)
/// scaled by 20 to a 40 m roof in metres, written to `path`.
fn write_lilium(path: &Path) -> PolyMesh {
    write_scaled(&root().join("tests/fixtures/lilium.obj"), path, 20.0)
}

/// The bar: a generated layout that covers less than 99.5 % of a real design mesh never exits
/// 0 unless the job lowers `tolerances.coverage`. The parameter-line layout over the lilium
/// shell's fit stops short of its boundary (about 72 %): the run misses coverage (measured
/// here from `model.obj` against the mesh itself, not from the report), names the bare
/// region, and marks its outputs; with `tolerances.coverage` lowered, coverage is no miss.
#[test]
fn generated_layout_on_a_real_mesh_that_leaves_it_bare_never_exits_0() {
    let dir = tempfile::tempdir().unwrap();
    let design = write_lilium(&dir.path().join("lilium.obj"));
    let head = "[surface]\nmesh = \"lilium.obj\"\nunit = \"m\"\n[model]\nlayout = \"parameter\"\n";
    let job = dir.path().join("lilium.toml");
    std::fs::write(&job, head).unwrap();
    let out = dir.path().join("out");
    let o = run_loud(dir.path(), &job, &out);
    assert_eq!(code(&o), 1, "{}", text(&o));
    assert_written_not_for_fabrication(
        &out,
        &[
            "model.obj",
            "report.json",
            "report.html",
            "sheets/sheet-1.dxf",
        ],
        "lilium",
    );
    let model = read_obj(&out.join("model.obj"));
    // model.obj is in millimetres, the mesh in metres.
    let measured = model.area() / (design.area() * 1e6);
    assert!(measured < 0.995, "measured coverage {measured}");
    let report = read_report(&out);
    let m = miss(&report, "coverage").expect("coverage missed");
    assert_eq!(m["statistic"], "min");
    assert_eq!(m["tolerance"], 0.995);
    let reported = m["value"].as_f64().unwrap();
    assert!(
        (reported - measured).abs() < 0.02,
        "reported {reported}, measured {measured}"
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    let line = stdout
        .lines()
        .find(|l| l.starts_with("MISSED min coverage"))
        .unwrap_or_else(|| panic!("no MISSED coverage line: {}", text(&o)));
    assert!(
        line.contains("bare region") && line.contains(" m"),
        "{line}"
    );
    assert!(!stdout.contains("all tolerances met"), "{stdout}");

    // Lowered by the job: coverage is checked against it and is no longer a miss.
    std::fs::write(&job, format!("{head}[tolerances]\ncoverage = 0.5\n")).unwrap();
    let out2 = dir.path().join("out2");
    let o = run_loud(dir.path(), &job, &out2);
    assert!(code(&o) == 0 || code(&o) == 1, "{}", text(&o));
    let report = read_report(&out2);
    assert_eq!(report["tolerances"]["coverage"], 0.5);
    assert!(miss(&report, "coverage").is_none(), "{}", text(&o));
}

/// The samples whose layouts are generated on a design mesh are checked against the default
/// coverage and meet it, measured from `model.obj` against the sample's own mesh.
#[test]
fn sample_layouts_on_design_meshes_meet_the_default_coverage() {
    for name in ["canopy-mesh", "facade-mesh"] {
        let run = sample_run(name);
        assert_eq!(run.code, 0, "{name}: {}", run.text);
        let report = read_report(&run.out);
        assert_eq!(report["tolerances"]["coverage"], 0.995, "{name}");
        let model = read_obj(&run.out.join("model.obj"));
        let design = read_obj(&root().join(format!("samples/{name}.obj")));
        let measured = model.area() / design.area();
        assert!(measured >= 0.99, "{name}: measured coverage {measured}");
        assert!(
            report["coverage"].as_f64().unwrap() >= 0.995,
            "{name}: {}",
            report["coverage"]
        );
    }
}

/// A panel larger than the sheet is an outcome, not bad input: exit 1, every output written
/// (the oversize parts each alone on a sheet of their own size), and a `MISSED` line naming
/// the largest part with its size (checked against the cut outlines of the sheet files) and the
/// keys with a sheet size that holds every part; run again with that size, nothing is too
/// large.
#[test]
fn part_too_large_for_the_sheet_is_exit_1_naming_the_largest_and_the_keys() {
    let dir = tempfile::tempdir().unwrap();
    let job = sample_job(
        dir.path(),
        "hypar",
        "[fabrication]\nsheet_width = 1500.0\nsheet_height = 1000.0\n",
    );
    let out = dir.path().join("out");
    let o = run_loud(dir.path(), &job, &out);
    assert_eq!(code(&o), 1, "{}", text(&o));
    assert_written_not_for_fabrication(
        &out,
        &[
            "model.obj",
            "report.json",
            "report.html",
            "sheets/sheet-1.dxf",
            "panels.csv",
            "installation.dxf",
            "previews/sheet-1.png",
        ],
        "oversize",
    );
    let report = read_report(&out);
    let m = miss(&report, "parts_too_large_for_sheet").expect("parts_too_large_for_sheet");
    assert_eq!(m["statistic"], "count");
    let detail = m["detail"].as_str().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let line = stdout
        .lines()
        .find(|l| l.starts_with("MISSED parts_too_large_for_sheet"))
        .unwrap_or_else(|| panic!("no MISSED line: {}", text(&o)));
    assert!(line.contains(detail), "{line}");
    assert!(
        detail.contains("fabrication.sheet_width") && detail.contains("fabrication.sheet_height"),
        "{detail}"
    );
    let size = detail.split("needs").nth(1).unwrap();
    let (w, h) = (number_after(size, ""), number_after(size, "×"));
    let need_w = number_after(detail, "fabrication.sheet_width ≥");
    let need_h = number_after(detail, "fabrication.sheet_height ≥");

    // From the cut outlines: the largest part's rectangle is the one named, and the sheet
    // asked for holds every part with the margin.
    let rects: Vec<(Real, Real)> = cut_outlines(&out, "").iter().map(|p| min_rect(p)).collect();
    assert_eq!(rects.len(), report["faces"].as_u64().unwrap() as usize);
    let largest = rects.iter().map(|r| r.0 * r.1).fold(0.0, Real::max);
    assert!(
        (largest - w * h).abs() <= 2e-3 * largest,
        "largest rectangle {largest} mm², named {w} × {h}"
    );
    let margin = 20.0;
    for (a, b) in &rects {
        assert!(
            *a <= need_w - 2.0 * margin && *b <= need_h - 2.0 * margin,
            "{a} × {b} vs {need_w} × {need_h}"
        );
    }
    let too_large = rects
        .iter()
        .filter(|(a, b)| *a > 1500.0 - 2.0 * margin || *b > 1000.0 - 2.0 * margin)
        .count();
    assert_eq!(m["value"].as_f64().unwrap() as usize, too_large);

    // The value the message gives works.
    let job = sample_job(
        dir.path(),
        "hypar",
        &format!("[fabrication]\nsheet_width = {need_w}\nsheet_height = {need_h}\n"),
    );
    let out2 = dir.path().join("out2");
    let o = run_loud(dir.path(), &job, &out2);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert!(miss(&read_report(&out2), "parts_too_large_for_sheet").is_none());
}

/// "A part too small for the joint" ends the same for a kind that optimises (pq, on the
/// designer's layout) and one built as laid out (gridshell): 80 mm panels under the largest
/// joint a shop range allows (100 mm) exit 1, outputs written, a `MISSED` line naming the
/// key. A joint past that range is refused alike on both (exit 2, naming the key).
#[test]
fn part_too_small_for_the_joint_is_exit_1_for_every_kind() {
    let dir = tempfile::tempdir().unwrap();
    let gentle = |x: f64, y: f64| 1e-4 * (x * x - y * y);
    grid_obj(
        &dir.path().join("quads.obj"),
        6,
        (0.0, 480.0),
        gentle,
        false,
    );
    grid_obj(
        &dir.path().join("triangles.obj"),
        6,
        (0.0, 480.0),
        gentle,
        true,
    );
    let jobs = [
        (
            "pq",
            "[surface]\nmesh = \"quads.obj\"\n[model]\nkind = \"pq\"\ninit = \"quads.obj\"\n",
        ),
        (
            "gridshell",
            "[surface]\nmesh = \"triangles.obj\"\n[model]\nkind = \"gridshell\"\n\
             [beams]\nh = 20.0\nw = 10.0\nwall_thickness = 1.0\ncorner_radius = 1.0\n",
        ),
    ];
    for (name, table) in jobs {
        let refused = dir.path().join(format!("{name}-refused.toml"));
        std::fs::write(
            &refused,
            format!("{table}[fabrication]\njoint_gap = 100000.0\n"),
        )
        .unwrap();
        let o = run_loud(
            dir.path(),
            &refused,
            &dir.path().join(format!("refused-{name}")),
        );
        assert_eq!(code(&o), 2, "{name}: {}", text(&o));
        assert!(
            text(&o).contains("fabrication.joint_gap"),
            "{name}: {}",
            text(&o)
        );
        let job = dir.path().join(format!("{name}.toml"));
        std::fs::write(&job, format!("{table}[fabrication]\njoint_gap = 100.0\n")).unwrap();
        let out = dir.path().join(format!("out-{name}"));
        let o = run_loud(dir.path(), &job, &out);
        assert_eq!(code(&o), 1, "{name}: {}", text(&o));
        assert_written_not_for_fabrication(
            &out,
            &["model.obj", "report.json", "sheets/sheet-1.dxf"],
            name,
        );
        let report = read_report(&out);
        let m = miss(&report, "panels_too_small_for_joint").expect("panels_too_small_for_joint");
        assert_eq!(
            m["value"].as_f64().unwrap() as u64,
            report["faces"].as_u64().unwrap(),
            "{name}: every 80 mm panel collapses under a 100 mm joint"
        );
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout
                .lines()
                .any(|l| l.starts_with("MISSED panels_too_small_for_joint")
                    && l.contains("fabrication.joint_gap")),
            "{name}: {stdout}"
        );
        // Drawn without the inset: one cut outline per panel.
        assert_eq!(
            cut_outlines(&out, "").len() as u64,
            report["faces"].as_u64().unwrap(),
            "{name}"
        );
    }
}

/// A strip sheet too small is the stock's doing, not the optimisation's, and ends like a
/// panel too large for the sheet: exit 1, everything written (no strip left out of the
/// strip cut files or `strips.csv`), each piece that fits no sheet drawn alone on a sheet of its
/// own size, and a `MISSED` line naming the largest piece, its size and the keys with a sheet
/// that holds it; with that sheet every piece is nested on stock, exit 0.
#[test]
fn strip_sheet_too_small_draws_each_oversize_piece_alone_and_names_the_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let (stock_w, stock_h) = (600.0, 400.0);
    let job = sample_job(
        dir.path(),
        "roof-strips",
        &format!("[fabrication]\nsheet_width = {stock_w:.1}\nsheet_height = {stock_h:.1}\n"),
    );
    let out = dir.path().join("out");
    let o = run_loud(dir.path(), &job, &out);
    assert_eq!(code(&o), 1, "{}", text(&o));
    assert_written_not_for_fabrication(
        &out,
        &[
            "model.obj",
            "report.json",
            "sheets/strip-sheet-1.dxf",
            "strips.csv",
        ],
        "strips",
    );
    let all = text(&o);
    assert!(
        !all.contains("widened") && !all.contains("left out"),
        "{all}"
    );
    let report = read_report(&out);
    assert!(miss(&report, "strips_collapsed").is_none());
    let m = miss(&report, "strips_too_large_for_sheet").expect("strips_too_large_for_sheet");
    let detail = m["detail"].as_str().unwrap();
    assert!(detail.contains("the largest, S-"), "{detail}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with("MISSED strips_too_large_for_sheet") && l.contains(detail)),
        "{stdout}"
    );
    let size = detail.split("needs").nth(1).unwrap();
    let (w, h) = (number_after(size, ""), number_after(size, "×"));
    let margin = number_after(detail, "with margin");
    let need_w = number_after(detail, "fabrication.sheet_width ≥");
    let need_h = number_after(detail, "fabrication.sheet_height ≥");
    assert!(need_w > stock_w || need_h > stock_h, "{detail}");

    // Every strip is in strips.csv, and every piece in the strip sheet files.
    let strips = report["levels"].as_array().unwrap().last().unwrap()["faces"]
        .as_u64()
        .unwrap() as usize;
    let rows = read_csv(&out.join("strips.csv"));
    assert_eq!(rows.len(), strips, "a row per strip");
    let pieces: usize = rows
        .iter()
        .map(|r| r["pieces"].parse::<usize>().unwrap())
        .sum();
    // One sheet per file, at the origin: each file's cut outlines and its sheet rectangle.
    let bounds = |pts: &[Vec2]| {
        let lo = pts
            .iter()
            .fold(Vec2::repeat(Real::INFINITY), |a, q| a.inf(q));
        let hi = pts
            .iter()
            .fold(Vec2::repeat(Real::NEG_INFINITY), |a, q| a.sup(q));
        (lo, hi)
    };
    let mut cuts: Vec<Vec<Vec2>> = Vec::new();
    let mut file_of: Vec<usize> = Vec::new();
    let mut sheets: Vec<(Vec2, Vec2)> = Vec::new();
    for (k, f) in sheet_files(&out, "strip-").iter().enumerate() {
        let polys = read_dxf_polylines(f);
        let sheet = polys
            .iter()
            .find(|p| p.layer == "SHEET" && p.closed)
            .unwrap_or_else(|| panic!("{} has no sheet outline", f.display()));
        sheets.push(bounds(&sheet.points));
        for p in polys.into_iter().filter(|p| p.layer == "CUT" && p.closed) {
            cuts.push(p.points);
            file_of.push(k);
        }
    }
    assert_eq!(cuts.len(), pieces, "a cut outline per piece");
    // The oversize pieces: named and counted as the DXF shows them, the largest the one named,
    // each alone on its sheet, and the sheet asked for holds every piece.
    let rects: Vec<(Real, Real)> = cuts.iter().map(|p| min_rect(p)).collect();
    let over: Vec<usize> = (0..cuts.len())
        .filter(|&k| rects[k].0 > stock_w - 2.0 * margin || rects[k].1 > stock_h - 2.0 * margin)
        .collect();
    assert!(!over.is_empty());
    assert_eq!(
        m["value"].as_f64().unwrap() as usize,
        over.len(),
        "{detail}"
    );
    let largest = over
        .iter()
        .map(|&k| rects[k].0 * rects[k].1)
        .fold(0.0, Real::max);
    assert!(
        (largest - w * h).abs() <= 2e-3 * largest,
        "largest rectangle {largest} mm², named {w} × {h}"
    );
    for (a, b) in &rects {
        assert!(
            *a <= need_w - 2.0 * margin && *b <= need_h - 2.0 * margin,
            "{a} × {b} vs {need_w} × {need_h}"
        );
    }
    for &k in &over {
        let on_it = file_of.iter().filter(|&&f| f == file_of[k]).count();
        assert_eq!(on_it, 1, "an oversize piece is alone on its sheet");
        let sheet = sheets[file_of[k]];
        let (sw, sh) = (sheet.1.x - sheet.0.x, sheet.1.y - sheet.0.y);
        assert!(sw.max(sh) > stock_w.max(stock_h) || sw.min(sh) > stock_w.min(stock_h));
        let (lo, hi) = bounds(&cuts[k]);
        assert!(
            lo.x >= sheet.0.x - 1e-6
                && lo.y >= sheet.0.y - 1e-6
                && hi.x <= sheet.1.x + 1e-6
                && hi.y <= sheet.1.y + 1e-6,
            "piece {k} inside its sheet"
        );
    }

    let job = sample_job(
        dir.path(),
        "roof-strips",
        &format!("[fabrication]\nsheet_width = {need_w}\nsheet_height = {need_h}\n"),
    );
    let out2 = dir.path().join("out2");
    let o = run_loud(dir.path(), &job, &out2);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let report = read_report(&out2);
    assert!(miss(&report, "strips_too_large_for_sheet").is_none());
    let rows = read_csv(&out2.join("strips.csv"));
    assert_eq!(rows.len(), strips, "a row per strip");
    assert!(
        !cut_outlines(&out2, "strip-").is_empty(),
        "the strip sheets hold the strips"
    );
}
