//! Every file a run writes read back by its own kind of reader, as a shop receives it: a job
//! name full of line breaks, control characters, `#` and thousands of characters breaks no
//! file header (OBJ read back by `panelize check`, DXF through ezdxf's audit, CSV through a
//! CSV reader, NC1 line by line), and a run that misses a tolerance marks every file where
//! its reader sees it (a `status` column, a layer of its own, `asset.extras`, a comment, a
//! file in the folder) while a passing run carries no mark at all.

mod common;

use common::*;
use panelize::export::marking;
use std::path::{Path, PathBuf};

/// A job name no file header can take as it is.
fn hostile_name() -> String {
    format!(
        "roof\\n# not a comment\\r\\nv 1 2 3\\u0007\\u001b[2J; (G0 X0) 100% Dach über 屋根 <b>bold</b>, \\\"quoted\\\" #hash\\u2028 {}",
        "long-".repeat(1000)
    )
}

/// `samples/<sample>.toml` with the hostile name and the tables of `extra` added, run once per
/// test binary under `key`. A table the sample already has gets `extra`'s keys inside it, so a
/// sample's own `[tolerances]` is kept and not repeated (TOML refuses a table twice).
fn run_variant(key: &str, sample: &str, extra: &str) -> &'static SharedRun {
    let mut lines: Vec<String> =
        std::fs::read_to_string(root().join("samples").join(format!("{sample}.toml")))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with("name ="))
            .map(str::to_owned)
            .collect();
    let mut appended = Vec::new();
    let mut extra_lines = extra.lines().peekable();
    while let Some(header) = extra_lines.next() {
        let mut keys = Vec::new();
        while let Some(l) = extra_lines.next_if(|l| !l.starts_with('[')) {
            keys.push(l.to_owned());
        }
        match lines.iter().position(|l| l.trim() == header) {
            Some(at) => {
                lines.splice(at + 1..at + 1, keys);
            }
            None => {
                appended.push(header.to_owned());
                appended.extend(keys);
            }
        }
    }
    lines.extend(appended);
    let text = lines.join("\n");
    let dir = target_dir().join("test-jobs");
    std::fs::create_dir_all(&dir).unwrap();
    let job = dir.join(format!("{key}.toml"));
    std::fs::write(&job, format!("name = \"{}\"\n{text}\n", hostile_name())).unwrap();
    shared_run(key, &["run", job.to_str().unwrap(), "--quiet"])
}

/// A tolerance no run meets: the run ends with exit 1, outputs marked.
const MISS: &str = "[tolerances]\ncloseness_mean = 1e-12\n";

fn conical_passing() -> &'static SharedRun {
    run_variant(
        "conical-pass",
        "conical-roof",
        "[output]\ndxf_combined = true\n",
    )
}

fn conical_missing() -> &'static SharedRun {
    run_variant(
        "conical-miss",
        "conical-roof",
        &format!("{MISS}[output]\ndxf_combined = true\ndxf_version = \"r12\"\n"),
    )
}

fn strips_missing() -> &'static SharedRun {
    run_variant("strips-miss", "roof-strips", MISS)
}

fn ruled_missing() -> &'static SharedRun {
    run_variant("ruled-miss", "hyperboloid-mould", MISS)
}

/// Every file of `out`, relative names, sorted.
fn all_files(out: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut todo = vec![out.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            if e.path().is_dir() {
                todo.push(e.path());
            } else {
                files.push(e.path());
            }
        }
    }
    files.sort();
    files
}

/// No file but `report.json` (which keeps the name as given, JSON-escaped) carries the name's
/// control characters, line separators or raw markup; `report.html` shows it escaped, its
/// title on one line.
fn assert_name_contained(out: &Path, label: &str) {
    for f in all_files(out) {
        if f.extension().is_some_and(|e| e == "png" || e == "glb") {
            continue;
        }
        let bytes = std::fs::read(&f).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        assert!(
            !text.contains(['\u{7}', '\u{1b}']),
            "{label}: {} holds a control character of the name",
            f.display()
        );
        if f.file_name().is_some_and(|n| n != "report.json") {
            assert!(
                !text.contains('\u{2028}'),
                "{label}: {} holds the name's line separator",
                f.display()
            );
        }
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(!html.contains("<b>bold"), "{label}: markup of the name");
    assert!(
        html.contains("Dach über 屋根 &lt;b&gt;bold"),
        "{label}: the name, escaped"
    );
    let title = &html[html.find("<title>").unwrap()..html.find("</title>").unwrap()];
    assert!(
        title.contains("roof # not a comment v 1 2 3") && !title.contains('\n'),
        "{label}: {title}"
    );
}

/// The OBJ files parse, `panelize check` reads each back, and their header is two comment
/// lines: the program and job name on one line, then the status. Returns the status lines.
fn check_obj_files(out: &Path, label: &str) -> Vec<String> {
    let mut status = Vec::new();
    let objs = files_with_ext(out, "obj");
    assert!(objs.len() >= 2, "{label}: OBJ files {objs:?}");
    for obj in objs {
        let o = panelize(out, &["check", obj.to_str().unwrap()]);
        assert_eq!(
            code(&o),
            0,
            "{label}: panelize check {}: {}",
            obj.display(),
            text(&o)
        );
        let text = std::fs::read_to_string(&obj).unwrap();
        let comments: Vec<&str> = text.lines().filter(|l| l.starts_with('#')).collect();
        assert_eq!(
            comments.len(),
            2,
            "{label}: {}: {comments:?}",
            obj.display()
        );
        assert!(
            text.starts_with("# panelize ")
                && comments[0].contains(
                    " job roof # not a comment v 1 2 3 [2J; (G0 X0) 100% Dach über 屋根 <b>bold</b>, \"quoted\" #hash long-"
                ),
            "{label}: {}",
            comments[0]
        );
        assert!(
            comments[0].ends_with("..."),
            "{label}: the long name is cut"
        );
        assert!(comments[0].chars().count() < 200);
        for l in text.lines().skip(2) {
            assert!(
                l.starts_with("v ") || l.starts_with("f ") || l.starts_with("g "),
                "{label}: {}: stray line {l:?}",
                obj.display()
            );
        }
        status.push(comments[1].to_string());
    }
    status
}

/// Every CSV parses with a CSV reader, the header as its first row and every row as long as
/// the header. Returns (file, header, rows).
fn read_csvs(out: &Path) -> Vec<(PathBuf, Vec<String>, Vec<csv::StringRecord>)> {
    files_with_ext(out, "csv")
        .into_iter()
        .map(|path| {
            let mut r = csv::Reader::from_path(&path).unwrap();
            let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
            let rows: Vec<csv::StringRecord> = r
                .records()
                .map(|x| x.unwrap_or_else(|e| panic!("{}: {e}", path.display())))
                .collect();
            assert!(!rows.is_empty(), "{}: no rows", path.display());
            (path, header, rows)
        })
        .collect()
}

/// NC1 files keep their line structure: `ST` first, `EN` last, comment lines `**`, data lines
/// two spaces in, blocks `SI`; returns the files' texts.
fn check_nc1_files(out: &Path, label: &str) -> Vec<String> {
    let files = files_with_ext(out, "nc1");
    assert!(!files.is_empty(), "{label}: no NC1 files");
    files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            let lines: Vec<&str> = text.lines().collect();
            assert_eq!(lines.first(), Some(&"ST"), "{}", f.display());
            assert_eq!(lines.last(), Some(&"EN"), "{}", f.display());
            for l in &lines[1..lines.len() - 1] {
                assert!(
                    l.starts_with("**") || l.starts_with("  ") || *l == "SI",
                    "{label}: {}: line {l:?}",
                    f.display()
                );
                assert!(l.is_ascii() && !l.contains('\r'));
            }
            text
        })
        .collect()
}

/// The DXF files as ezdxf reads them (none for a hot-wire run), each audited clean, with its
/// units.
fn check_dxf_files(out: &Path, label: &str) -> Option<Vec<serde_json::Value>> {
    let dxfs = files_with_ext(out, "dxf");
    let read = ezdxf_read_all(&dxfs)?;
    for r in &read {
        let file = r["path"].as_str().unwrap();
        assert!(
            r["errors"].as_array().unwrap().is_empty() && r["fixes"].as_array().unwrap().is_empty(),
            "{label}: ezdxf audit of {file}: errors {} fixes {}",
            r["errors"],
            r["fixes"]
        );
        assert_eq!(r["insunits"], 4, "{label}: {file} $INSUNITS");
        assert_eq!(r["measurement"], 1, "{label}: {file} $MEASUREMENT");
    }
    Some(read)
}

/// Checks of every marked run: the folder's file, the status column of every CSV, the mark
/// layer of every DXF, the OBJ comment, and whatever else the route wrote.
fn assert_marked(run: &SharedRun, label: &str) {
    assert_eq!(run.code, 1, "{label}: {}", run.text);
    let out = &run.out;
    let report = read_report(out);
    assert_eq!(report["for_fabrication"], false, "{label}");
    let note = std::fs::read_to_string(out.join(marking::FILE_NAME))
        .unwrap_or_else(|e| panic!("{label}: no {} file: {e}", marking::FILE_NAME));
    assert!(note.starts_with(marking::NOT_FOR_FABRICATION));
    assert!(
        note.contains("closeness"),
        "{label}: the note names the miss: {note}"
    );
    let listed = report["files"].to_string();
    assert!(listed.contains(marking::FILE_NAME), "{label}: {listed}");

    assert_name_contained(out, label);
    for status in check_obj_files(out, label) {
        assert_eq!(status, format!("# {}", marking::WARNING), "{label}");
    }
    let csvs = read_csvs(out);
    for (path, header, rows) in &csvs {
        assert_eq!(
            header[0],
            marking::CSV_COLUMN,
            "{label}: {}",
            path.display()
        );
        assert!(
            rows.iter().all(|r| &r[0] == marking::NOT_FOR_FABRICATION),
            "{label}: {}",
            path.display()
        );
        let first = std::fs::read_to_string(path).unwrap();
        assert!(first.starts_with("status,"), "{label}: {}", path.display());
    }
    eprintln!("{label}: {} CSV files with a status column", csvs.len());
    if let Some(read) = check_dxf_files(out, label) {
        for r in &read {
            let file = r["path"].as_str().unwrap();
            assert!(
                r["layers"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|l| l == marking::DXF_LAYER.0),
                "{label}: {file} has no {} layer",
                marking::DXF_LAYER.0
            );
            let on_layer: Vec<&serde_json::Value> = r["entities"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|e| e["layer"] == marking::DXF_LAYER.0)
                .collect();
            assert!(
                on_layer.iter().any(|e| e["type"] == "TEXT"
                    && e["text"]
                        .as_str()
                        .unwrap()
                        .contains(marking::NOT_FOR_FABRICATION))
                    && on_layer.iter().any(|e| e["type"] != "TEXT"),
                "{label}: {file}: the warning as TEXT and strokes on its layer"
            );
            // Nothing else moved onto it: the parts stay on their layers.
            assert!(
                r["entities"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|e| e["layer"] != marking::DXF_LAYER.0)
            );
        }
        eprintln!(
            "{label}: {} DXF files with the mark layer, audited clean",
            read.len()
        );
    }
}

#[test]
fn a_hostile_job_name_breaks_no_file_and_a_passing_run_is_unmarked() {
    let run = conical_passing();
    assert_eq!(run.code, 0, "{}", run.text);
    let out = &run.out;
    // report.json keeps the name as given.
    let report = read_report(out);
    assert!(
        report["job"]
            .as_str()
            .unwrap()
            .contains("roof\n# not a comment\r\n")
    );
    assert_name_contained(out, "pass");
    // The terminal summary names the job on its one first line, without the escapes.
    let summary = panelize::pipeline::summary(
        &panelize::report::Report {
            job: report["job"].as_str().unwrap().to_string(),
            ..Default::default()
        },
        out,
    );
    let first = summary.lines().next().unwrap();
    assert!(
        first.starts_with("job roof # not a comment v 1 2 3 [2J; (G0 X0)")
            && !summary.contains(['\u{7}', '\u{1b}', '\r', '\u{2028}']),
        "{summary}"
    );
    for status in check_obj_files(out, "pass") {
        assert_eq!(status, format!("# {}", marking::FOR_FABRICATION));
    }
    let csvs = read_csvs(out);
    assert!(csvs.len() >= 5, "{csvs:?}");
    for (path, header, _) in &csvs {
        assert!(
            header.iter().all(|h| h != marking::CSV_COLUMN),
            "{}",
            path.display()
        );
    }
    check_nc1_files(out, "pass");
    if let Some(read) = check_dxf_files(out, "pass") {
        // panels, installation, beam webs, one per sheet.
        assert!(read.len() >= 4, "{read:?}");
        for r in &read {
            assert_eq!(r["version"], "AC1015");
            assert!(
                !r["layers"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|l| l == marking::DXF_LAYER.0)
            );
        }
    }
    // No file carries a mark, in any form.
    assert!(!out.join(marking::FILE_NAME).exists());
    for f in all_files(out) {
        if f.extension().is_some_and(|e| e == "png") {
            continue;
        }
        let bytes = std::fs::read(&f).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        for mark in [marking::NOT_FOR_FABRICATION, marking::TOKEN] {
            assert!(!text.contains(mark), "{}: {mark}", f.display());
        }
    }
    let (json, _) = read_glb(&out.join("model.glb"));
    assert!(json["asset"].get("extras").is_none());
    assert_eq!(json["nodes"][0]["name"], "model");
}

#[test]
fn a_mesh_run_that_misses_marks_every_file() {
    let run = conical_missing();
    assert_marked(run, "conical");
    let out = &run.out;
    // R12 throughout (the DXF checks above read every file's units).
    if let Some(read) = ezdxf_read_all(&files_with_ext(out, "dxf")) {
        assert!(read.iter().all(|r| r["version"] == "AC1009"));
    }
    for name in [
        "panels.csv",
        "nodes.csv",
        "beams.csv",
        "beam_groups.csv",
        "tonnage.csv",
    ] {
        assert!(out.join(name).is_file(), "{name}");
    }
    for name in [
        "panels.dxf",
        "installation.dxf",
        "beam-webs.dxf",
        "sheets/sheet-1.dxf",
        "sheets/web-sheet-1.dxf",
    ] {
        assert!(out.join(name).is_file(), "{name}");
    }
    // NC1: the comment below ST and the text field, line structure kept.
    for text in check_nc1_files(out, "conical") {
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[2], format!("** {}", marking::WARNING));
        assert!(lines.contains(&format!("  {}", marking::TOKEN).as_str()));
    }
    // glTF: asset.extras and the node's name; still valid glTF.
    let glb = out.join("model.glb");
    let (json, _) = read_glb(&glb);
    assert_eq!(json["asset"]["extras"]["for_fabrication"], false);
    assert_eq!(json["asset"]["extras"]["warning"], marking::WARNING);
    assert!(
        json["nodes"][0]["name"]
            .as_str()
            .unwrap()
            .contains(marking::NOT_FOR_FABRICATION)
    );
    if let Some(r) = gltf_validate(&[glb]) {
        assert_eq!(r[0]["errors"], 0, "{}", r[0]["messages"]);
    }
    // model.js carries the same GLB.
    let js = std::fs::read_to_string(out.join("model.js")).unwrap();
    assert!(js.starts_with("window.PANELIZE_MODEL_GLB = \""));
}

#[test]
fn a_strip_run_that_misses_marks_every_file() {
    let run = strips_missing();
    assert_marked(run, "strips");
    assert!(
        run.out.join("strips.csv").is_file() && run.out.join("sheets/strip-sheet-1.dxf").is_file()
    );
}

#[test]
fn a_ruled_run_that_misses_marks_every_file() {
    let run = ruled_missing();
    assert_marked(run, "ruled");
    let out = &run.out;
    assert!(out.join("moulds.csv").is_file() && out.join("hotwire/rulings.csv").is_file());
    let programs = files_with_ext(out, "gcode");
    assert!(!programs.is_empty());
    for p in programs {
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(
            text.lines().next(),
            Some(format!("({})", marking::WARNING).as_str()),
            "{}",
            p.display()
        );
        assert!(text.is_ascii() && !text.contains('\r'), "{}", p.display());
        // Every comment is one closed, unnested pair of parentheses.
        for l in text.lines().filter(|l| l.starts_with('(')) {
            assert!(l.ends_with(')') && l[1..l.len() - 1].chars().all(|c| c != '(' && c != ')'));
        }
    }
}
