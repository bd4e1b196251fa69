//! Hostile and careless input through the real binary: oversized layouts, special files,
//! out-of-range keys and malformed meshes each end with exit 2 and one message naming the
//! file, line or key, and nothing is written. Odd but valid encodings (a byte order mark,
//! CR line endings) are read.

mod common;
use common::*;
use std::fs;
use std::path::Path;

/// A unit square, the smallest job that runs end to end.
const QUAD: &str = "v 0 0 0\nv 1000 0 0\nv 1000 1000 0\nv 0 1000 0\nf 1 2 3 4\n";
/// The same square as OFF.
const QUAD_OFF: &str = "OFF\n4 1 0\n0 0 0\n1000 0 0\n1000 1000 0\n0 1000 0\n4 0 1 2 3\n";
/// A triangle of 30 × 20 m in plan: a design mesh that gets a plan grid.
const TRIANGLE: &str = "v 0 0 0\nv 30000 0 0\nv 0 20000 0\nf 1 2 3\n";

/// Runs `job` (written as `j.toml` in a fresh folder with `files`) and checks exit 2, one
/// message line containing every `expected` piece, and no output folder.
fn refused(what: &str, files: &[(&str, &[u8])], job: &str, expected: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (name, body) in files {
        fs::write(d.join(name), body).unwrap();
    }
    fs::write(d.join("j.toml"), job).unwrap();
    refused_in(what, d, "j.toml", expected);
}

/// As [`refused`], for a job file already in `d`.
fn refused_in(what: &str, d: &Path, job: &str, expected: &[&str]) {
    let o = panelize(d, &["run", job, "--out", "out", "--quiet"]);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(code(&o), 2, "{what}: {}", text(&o));
    for e in expected {
        assert!(stderr.contains(e), "{what}: message lacks `{e}`: {stderr}");
    }
    assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{what}: {stderr}");
    assert!(stderr.len() < 400, "{what}: a short message: {stderr}");
    assert!(
        !d.join("out").exists(),
        "{what}: an output folder was written"
    );
}

#[test]
fn oversized_layouts_are_refused_naming_the_key_and_the_size_needed() {
    let tri: &[(&str, &[u8])] = &[("tri.obj", TRIANGLE.as_bytes())];
    refused(
        "panel_size 10 mm on a design mesh",
        tri,
        "[surface]\nmesh = \"tri.obj\"\n[model]\npanel_size = 10\nlevels = 1\n",
        &["j.toml", "model.panel_size", "limit of 2000000", "at least"],
    );
    refused(
        "rows = 1e9",
        &[],
        "[surface]\nbuiltin = \"wave\"\n[model]\nlayout = \"parameter\"\nrows = 1000000000\n",
        &["j.toml", "model.rows: is 1e9", "between 1 and 2000000"],
    );
    refused(
        "rows and cols at the top of usize",
        &[],
        "[surface]\nbuiltin = \"hypar\"\n[model]\nlayout = \"parameter\"\nrows = 9223372036854775807\ncols = 9223372036854775807\nlevels = 6\n",
        &["j.toml", "is 9.223372036854776e18", "between 1 and 2000000"],
    );
    // Each in range, their product over the limit.
    refused(
        "rows × cols over the limit",
        &[],
        "[surface]\nbuiltin = \"hypar\"\n[model]\nlayout = \"parameter\"\nrows = 2000\ncols = 2000\nlevels = 2\n",
        &["j.toml", "model.rows × model.cols", "faces"],
    );
    refused(
        "principal net at panel_size 10 mm",
        &[],
        "[surface]\nbuiltin = \"wave\"\n[model]\npanel_size = 10\n",
        &["j.toml", "model.panel_size", "at least"],
    );
    refused(
        "parameter grid at the smallest positive panel size",
        &[],
        "[surface]\nbuiltin = \"dome\"\n[model]\nlayout = \"parameter\"\npanel_size = 5e-324\n",
        &["j.toml", "model.panel_size"],
    );
    refused(
        "six levels of a fine plan grid",
        tri,
        "[surface]\nmesh = \"tri.obj\"\n[model]\npanel_size = 10\nlevels = 6\n",
        &["j.toml", "model.panel_size", "at least"],
    );
}

#[cfg(unix)]
#[test]
fn special_files_are_refused_without_reading_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::os::unix::fs::symlink("/dev/zero", d.join("zero.obj")).unwrap();
    std::os::unix::fs::symlink("/dev/urandom", d.join("random.off")).unwrap();
    fs::create_dir(d.join("folder.obj")).unwrap();
    let mut cases = vec![
        ("zero.obj", "a device"),
        ("random.off", "a device"),
        ("folder.obj", "a folder"),
    ];
    // A named pipe nobody writes to: opening it would block forever.
    let fifo = std::process::Command::new("mkfifo")
        .arg(d.join("pipe.obj"))
        .status()
        .is_ok_and(|s| s.success());
    if fifo {
        cases.push(("pipe.obj", "named pipe"));
    }
    for (mesh, kind) in cases {
        fs::write(d.join("j.toml"), format!("[surface]\nmesh = \"{mesh}\"\n")).unwrap();
        refused_in(mesh, d, "j.toml", &[mesh, kind, "not a regular file"]);
        // The same file as the designer's layout.
        fs::write(d.join("q.obj"), QUAD).unwrap();
        fs::write(
            d.join("j.toml"),
            format!("[surface]\nmesh = \"q.obj\"\n[model]\ninit = \"{mesh}\"\n"),
        )
        .unwrap();
        refused_in(mesh, d, "j.toml", &[mesh, kind]);
    }
    // Special files as the job file itself.
    std::os::unix::fs::symlink("/dev/zero", d.join("zero.toml")).unwrap();
    refused_in(
        "job from /dev/zero",
        d,
        "zero.toml",
        &["zero.toml", "a device"],
    );
    if fifo {
        std::os::unix::fs::symlink(d.join("pipe.obj"), d.join("pipe.toml")).unwrap();
        refused_in(
            "job from a FIFO",
            d,
            "pipe.toml",
            &["pipe.toml", "named pipe"],
        );
    }
}

#[test]
fn oversized_files_are_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Sparse files: their size is checked, not their content.
    let f = fs::File::create(d.join("huge.obj")).unwrap();
    f.set_len(panelize::input::MAX_MESH_BYTES + 1).unwrap();
    fs::write(d.join("j.toml"), "[surface]\nmesh = \"huge.obj\"\n").unwrap();
    refused_in(
        "mesh over the size limit",
        d,
        "j.toml",
        &["huge.obj", "limit"],
    );
    let f = fs::File::create(d.join("huge.toml")).unwrap();
    f.set_len(panelize::job::MAX_JOB_BYTES + 1).unwrap();
    refused_in(
        "job over the size limit",
        d,
        "huge.toml",
        &["huge.toml", "limit"],
    );
}

#[test]
fn every_out_of_range_key_is_named() {
    let cases: &[(&str, &str)] = &[
        ("solver", "polish_below = nan"),
        ("solver", "polish_below = -1e-3"),
        ("solver", "closeness_decay = nan"),
        ("solver", "closeness_decay = -0.5"),
        ("solver", "closeness_decay = 0"),
        ("solver", "closeness_decay = 1.5"),
        ("solver", "closeness_floor = nan"),
        ("solver", "closeness_floor = -1"),
        ("solver", "closeness_floor = 1"),
        ("solver", "fairness_floor = nan"),
        ("solver", "fairness_floor = -1"),
        ("solver", "max_step = nan"),
        ("solver", "max_step = -0.1"),
        ("solver", "max_step = 0"),
        ("solver", "convexity_weight = nan"),
        ("solver", "convexity_weight = -1"),
        ("solver", "boundary_weight = nan"),
        ("solver", "boundary_weight = -10"),
        ("solver", "stall_improvement = nan"),
        ("solver", "stall_improvement = -0.05"),
        ("solver", "stall_improvement = 1"),
        ("solver", "stall_window = 0"),
        ("solver", "damping = 0"),
        ("solver", "damping = inf"),
        ("solver", "max_iterations = 100000000"),
        ("solver", "planarity_target = nan"),
        ("axes", "twist_target = nan"),
        ("axes", "twist_target = 0"),
        ("axes", "stall_window = 0"),
        ("axes", "stall_improvement = nan"),
        ("axes", "damping = 0"),
        ("axes", "normal_weight = 0"),
        ("axes", "power = inf"),
        ("axes", "iterations = 100000000"),
        ("model", "levels = 7"),
        ("model", "panel_size = nan"),
        ("model", "offset = nan"),
    ];
    for (table, line) in cases {
        let key = line.split(' ').next().unwrap();
        refused(
            line,
            &[],
            // `[axes]` is read by a `pq` model beside `[beams]`.
            &format!(
                "[surface]\nbuiltin = \"wave\"\n{}[{table}]\n{line}\n",
                if *table == "axes" { "[beams]\n" } else { "" }
            ),
            &["j.toml", &format!("{table}.{key}")],
        );
    }
}

#[test]
fn keys_that_do_not_shape_the_layout_are_refused() {
    let quad: &[(&str, &[u8])] = &[("q.obj", QUAD.as_bytes())];
    refused(
        "rows with the principal layout",
        &[],
        "[surface]\nbuiltin = \"wave\"\n[model]\nrows = 12\n",
        &["j.toml", "model.rows", "layout = \"parameter\""],
    );
    refused(
        "cols with the principal layout",
        &[],
        "[surface]\nbuiltin = \"dome\"\n[model]\nlayout = \"principal\"\ncols = 12\n",
        &["j.toml", "model.cols", "principal"],
    );
    // Without `model.layout` a quad design mesh is its own layout (with it, a layout is
    // generated on its fit: tests/given_layout.rs).
    refused(
        "rows with a quad design mesh that is its own layout",
        quad,
        "[surface]\nmesh = \"q.obj\"\n[model]\nrows = 3\n",
        &["j.toml", "model.rows", "layout = \"parameter\""],
    );
    refused(
        "rows with model.init",
        quad,
        "[surface]\nbuiltin = \"hypar\"\n[model]\ninit = \"q.obj\"\nlayout = \"parameter\"\nrows = 3\n",
        &["j.toml", "model.rows", "model.init"],
    );
    refused(
        "a layout beside model.init",
        quad,
        "[surface]\nmesh = \"q.obj\"\n[model]\ninit = \"q.obj\"\nlayout = \"principal\"\n",
        &["j.toml", "model.layout", "model.init"],
    );
}

#[test]
fn bad_surface_parameters_name_the_job_and_the_table() {
    refused(
        "revolution profile going back down",
        &[],
        "[surface]\nbuiltin = \"revolution\"\n[surface.revolution]\nprofile = [[10000, 0], [12000, 5000], [9000, 3000]]\n",
        &[
            "j.toml",
            "surface.revolution",
            "profile point 2",
            "not above",
        ],
    );
    refused(
        "NaN dome axis",
        &[],
        "[surface]\nbuiltin = \"dome\"\n[surface.dome]\nsemi_axis_x = nan\n",
        &["j.toml", "surface.dome", "semi_axis_x"],
    );
}

#[test]
fn malformed_meshes_are_located() {
    let job = |mesh: &str| format!("[surface]\nmesh = \"{mesh}\"\n");
    let body = "0 0 0\n1000 0 0\n1000 1000 0\n0 1000 0\n4 0 1 2 3\n3 0 1 2\n";
    refused(
        "OFF face count lower than its faces",
        &[("m.off", format!("OFF\n4 1 0\n{body}").as_bytes())],
        &job("m.off"),
        &["m.off:8:", "1 faces announced on line 2"],
    );
    refused(
        "OFF face count higher than its faces",
        &[("m.off", format!("OFF\n4 3 0\n{body}").as_bytes())],
        &job("m.off"),
        &["m.off", "2 of 3 faces"],
    );
    refused(
        "OFF vertex count higher than its vertices",
        &[("m.off", b"OFF\n99999999999 1 0\n0 0 0\n")],
        &job("m.off"),
        &["m.off", "99999999999 vertices"],
    );
    refused(
        "CR-only endings with a bad coordinate",
        &[("m.obj", b"v 0 0 0\rv 1 0 0\rv 1 x 0\rf 1 2 3\r")],
        &job("m.obj"),
        &["m.obj:3:", "'x' is not a number"],
    );
    refused(
        "binary file",
        &[("m.obj", b"v 0 0 0\n\x00\xff\xfe\x80 garbage\n")],
        &job("m.obj"),
        &["m.obj", "line 2", "not UTF-8"],
    );
    let junk = format!("\u{1b}[31m{}", "Z".repeat(100_000));
    refused(
        "a huge first token",
        &[("m.obj", junk.as_bytes()), ("n.off", junk.as_bytes())],
        &job("m.obj"),
        &["m.obj:1:", "unknown statement", "…"],
    );
    refused(
        "a huge OFF header",
        &[("n.off", junk.as_bytes())],
        &job("n.off"),
        &["n.off:1:", "'OFF'", "…"],
    );
    refused(
        "a huge unknown job key",
        &[],
        &format!(
            "[surface]\nbuiltin = \"wave\"\n{} = 1\n",
            "k".repeat(10_000)
        ),
        &["j.toml:3:", "unknown field", "…"],
    );
}

/// Rewrites a text file's bytes (a BOM, other line endings).
type Encoding = fn(&str) -> String;

#[test]
fn byte_order_marks_and_any_line_endings_are_read() {
    let variants: [(&str, Encoding); 3] = [
        ("BOM", |s| format!("\u{feff}{s}")),
        ("CR", |s| s.replace('\n', "\r")),
        ("CRLF", |s| s.replace('\n', "\r\n")),
    ];
    for (what, encode) in variants {
        for (mesh, body) in [("q.obj", QUAD), ("q.off", QUAD_OFF)] {
            let dir = tempfile::tempdir().unwrap();
            let d = dir.path();
            fs::write(d.join(mesh), encode(body)).unwrap();
            let job = format!("[surface]\nmesh = \"{mesh}\"\n[model]\ninit = \"{mesh}\"\n");
            fs::write(d.join("j.toml"), encode(&job)).unwrap();
            let o = run_job(d, Path::new("j.toml"), Path::new("out"));
            assert_eq!(code(&o), 0, "{what} {mesh}: {}", text(&o));
            assert_eq!(read_obj(&d.join("out/model.obj")).faces.len(), 1);
        }
    }
    // Line numbers stay right with a BOM and CR endings in a job file.
    refused(
        "unknown key in a BOM + CR job",
        &[],
        "\u{feff}[surface]\rbuiltin = \"wave\"\r[model]\rpanel_sise = 3\r",
        &["j.toml:4:", "panel_sise"],
    );
}

/// As [`refused`], with an earlier run's folder in place: it must be left as it was.
fn refused_keeping_earlier(what: &str, files: &[(&str, &[u8])], job: &str, expected: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (name, body) in files {
        fs::write(d.join(name), body).unwrap();
    }
    fs::write(d.join("j.toml"), job).unwrap();
    fs::create_dir(d.join("out")).unwrap();
    fs::write(d.join("out/report.json"), "{\"earlier\": true}").unwrap();
    let started = std::time::Instant::now();
    let o = panelize(d, &["run", "j.toml", "--out", "out", "--quiet"]);
    // "Under a second" on an idle machine; generous for a loaded CI runner.
    let took = started.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(code(&o), 2, "{what}: {}", text(&o));
    assert!(took < 10.0, "{what}: refused only after {took:.1} s");
    for e in expected {
        assert!(stderr.contains(e), "{what}: message lacks `{e}`: {stderr}");
    }
    for internal in ["NaN", "inf ", "panicked", "18446744073709551615"] {
        assert!(!stderr.contains(internal), "{what}: {stderr}");
    }
    assert_eq!(stderr.trim().lines().count(), 1, "{what}: {stderr}");
    assert!(stderr.len() < 500, "{what}: a short message: {stderr}");
    let names: Vec<_> = fs::read_dir(d.join("out")).unwrap().collect();
    assert_eq!(names.len(), 1, "{what}: the earlier folder changed");
    assert_eq!(
        fs::read_to_string(d.join("out/report.json")).unwrap(),
        "{\"earlier\": true}",
        "{what}: the earlier report was touched"
    );
}

/// The number after `prefix` in `message` (a value the message advises).
fn advised(message: &str, prefix: &str) -> String {
    let at = message
        .find(prefix)
        .unwrap_or_else(|| panic!("no `{prefix}` in {message}"));
    message[at + prefix.len()..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == 'e' || *c == '-')
        .collect()
}

#[test]
fn strip_sections_are_bounded_before_any_is_made() {
    // The 18 m tower of samples/facade-strips.toml.
    let dstrip = |table: &str| {
        format!(
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\n{table}"
        )
    };
    // Out of any shop's range: refused as the job is read.
    for spacing in ["1e-300", "1e-9", "0.001"] {
        refused_keeping_earlier(
            &format!("spacing {spacing}"),
            &[],
            &dstrip(&format!("spacing = {spacing}\n")),
            &["j.toml", "model.dstrip.spacing", "between 10 and"],
        );
    }
    // In range, but too many sections over this surface: counted before any is made.
    let job = dstrip("spacing = 10\n");
    refused_keeping_earlier(
        "spacing 10",
        &[],
        &job,
        &[
            "j.toml",
            "model.dstrip.spacing",
            "more than the limit",
            "at least",
        ],
    );
    // The documented largest list of heights: too many sections for the default model.
    let heights: Vec<String> = (0..10_000).map(|k| format!("{}", 1000 + k)).collect();
    let job = dstrip(&format!("heights = [{}]\n", heights.join(", ")));
    refused_keeping_earlier(
        "10,000 heights",
        &[],
        &job,
        &["j.toml", "model.dstrip.heights", "give at most"],
    );
}

#[test]
fn every_numeric_key_has_a_range_a_shop_could_use() {
    let cases: &[(&str, &str, &str)] = &[
        ("fabrication", "label_height = 1e300", "1000"),
        ("fabrication", "label_height = 1e-300", "between 1 and"),
        ("fabrication", "sheet_width = 1e300", "100000"),
        ("fabrication", "joint_gap = 1e9", "between 0 and 100"),
        ("model", "panel_size = 1e308", "between 10 and"),
        ("solver", "planarity_target = 1e-300", "1e-12"),
        ("tolerances", "planarity = 1e-300", "1e-12"),
        ("axes", "power = 1e9", "64"),
        ("output", "sheet_previews = 1000000000", "10000"),
        ("surface.wave", "span_x = 1e300", "1e7"),
    ];
    for (table, line, range) in cases {
        let key = line.split(' ').next().unwrap();
        refused_keeping_earlier(
            line,
            &[],
            &format!(
                "[surface]\nbuiltin = \"wave\"\n{}[{table}]\n{line}\n",
                if *table == "axes" { "[beams]\n" } else { "" }
            ),
            &["j.toml", &format!("{table}.{key}: is "), range],
        );
    }
    // Defaults are named where a key has one.
    refused(
        "label 1e300 high",
        &[],
        "[surface]\nbuiltin = \"wave\"\n[fabrication]\nlabel_height = 1e300\n",
        &["the default is 50"],
    );
    // Ruled tolerances a hot wire can hold.
    refused_keeping_earlier(
        "ruling deviation 1e-300",
        &[],
        "[surface]\nbuiltin = \"hypar\"\n[model]\nkind = \"ruled\"\n[tolerances]\nruling_deviation_mm = 1e-300\n",
        &[
            "j.toml",
            "tolerances.ruling_deviation_mm",
            "between 0.01 and",
        ],
    );
}

#[test]
fn hostile_sizes_name_the_key_and_a_value_that_works() {
    // The 24 m hypar of samples/hypar.toml.
    let hypar = |model: &str| format!("[surface]\nbuiltin = \"hypar\"\n[model]\n{model}");
    refused_keeping_earlier(
        "panel_size 1e6 on a 24 m hypar",
        &[],
        &hypar("panel_size = 1e6\n"),
        &[
            "j.toml",
            "model.panel_size: is 1000000",
            "between 10 and 100000 mm",
            "default is",
        ],
    );
    refused_keeping_earlier(
        "panel_size 1e308",
        &[],
        &hypar("panel_size = 1e308\n"),
        &["j.toml", "model.panel_size: is 1e308", "between 10 and"],
    );
    // Ruled: a tolerance needing more strips than a model is built with names the least that fits.
    let ruled =
        |extra: &str| format!("[surface]\nbuiltin = \"hypar\"\n[model]\nkind = \"ruled\"\n{extra}");
    refused_keeping_earlier(
        "2000 strips of 100 control points",
        &[],
        &ruled("[model.ruled]\nstrips = 2000\ntraced_curves = 100\ncontrol_points = 100\n"),
        &[
            "j.toml",
            "model.ruled.control_points",
            "more than the limit",
            "at most 53",
        ],
    );
    refused_keeping_earlier(
        "10,000 rulings on 2000 strips",
        &[],
        &ruled("[model.ruled]\nstrips = 2000\nrulings = 10000\n"),
        &["j.toml", "model.ruled.rulings", "at most 500"],
    );
}

#[test]
fn a_panel_size_longer_than_the_surface_is_refused_with_one_that_fits() {
    let job = |p: &str| format!("[surface]\nbuiltin = \"hypar\"\n[model]\npanel_size = {p}\n");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fs::write(d.join("j.toml"), job("50000")).unwrap();
    let o = panelize(d, &["run", "j.toml", "--out", "out", "--quiet"]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    let message = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(
        message.contains("j.toml") && message.contains("model.panel_size = 50000 mm"),
        "{message}"
    );
    let most = advised(&message, "give model.panel_size of at most ");
    refused_keeping_earlier(
        "panel 50 m on a 24 m hypar",
        &[],
        &job("50000"),
        &["model.panel_size", "longer than the design surface"],
    );
    // The size advised runs (on sheets its panels fit: the sheet is a key of its own).
    fs::write(
        d.join("j.toml"),
        job(&most) + "levels = 1\n[fabrication]\nsheet_width = 100000\nsheet_height = 100000\n",
    )
    .unwrap();
    let o = panelize(d, &["run", "j.toml", "--out", "out", "--quiet"]);
    assert!(
        code(&o) == 0 || code(&o) == 1,
        "panel_size {most}: {}",
        text(&o)
    );
}

#[test]
fn tables_a_kind_does_not_read_are_refused_naming_the_kinds_that_do() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "ruled",
            "[beams]\n",
            &["[beams]", "`ruled`", "pq, conical, gridshell"],
        ),
        (
            "ruled",
            "[nc1]\n",
            &["[nc1]", "`ruled`", "conical, gridshell"],
        ),
        (
            "ruled",
            "[axes]\n",
            &["[axes]", "`ruled`", "pq (with [beams]), gridshell"],
        ),
        (
            "ruled",
            "[fabrication]\nlabel_height = 20\n",
            &["[fabrication]", "`ruled`", "dstrip"],
        ),
        (
            "dstrip",
            "[beams]\n",
            &["[beams]", "`dstrip`", "pq, conical, gridshell"],
        ),
        ("dstrip", "[nc1]\n", &["[nc1]", "`dstrip`"]),
        ("conical", "[axes]\n", &["[axes]", "`conical`", "gridshell"]),
        (
            "pq",
            "[model.dstrip]\n",
            &["[model.dstrip]", "`pq`", "read by dstrip"],
        ),
        (
            "dstrip",
            "[model.ruled]\n",
            &["[model.ruled]", "`dstrip`", "read by ruled"],
        ),
        (
            "ruled",
            "[solver]\nmax_iterations = 20\nplanarity_target = 1e-6\n",
            &[
                "solver.planarity_target",
                "`ruled`",
                "only solver.max_iterations",
            ],
        ),
        (
            "dstrip",
            "[solver]\ndamping = 0.1\n",
            &["solver.damping", "`dstrip`", "model.dstrip.init = \"pq\""],
        ),
        (
            "pq",
            "[axes]\n",
            &["[axes]", "`pq`", "with a [beams] table"],
        ),
    ];
    // A dstrip model whose curves come from its own PQ solve reads the whole [solver].
    let own_pq = "[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\n\
                  init = \"pq\"\n[solver]\ndamping = 0.1\n";
    panelize::job::Job::parse(own_pq, Path::new("j.toml"), Path::new(".")).unwrap();
    for (kind, table, expected) in cases {
        let surface = if *kind == "ruled" { "hypar" } else { "wave" };
        refused_keeping_earlier(
            &format!("{table} on {kind}"),
            &[],
            &format!("[surface]\nbuiltin = \"{surface}\"\n[model]\nkind = \"{kind}\"\n{table}"),
            &[&["j.toml"][..], expected].concat(),
        );
    }
}

#[test]
fn meshes_that_are_no_building_surface_are_named_in_lengths() {
    // A quad mesh a micrometre wide: no building surface in millimetres.
    let tiny = "v 0 0 0\nv 0.000001 0 0\nv 0.000001 0.000001 0\nv 0 0.000001 0\nf 1 2 3 4\n";
    refused_keeping_earlier(
        "a quad mesh 1e-6 mm wide",
        &[("t.obj", tiny.as_bytes())],
        "[surface]\nmesh = \"t.obj\"\n",
        &[
            "t.obj",
            "too small to be a building surface",
            "surface.unit = \"mm\"",
        ],
    );
    // A strip a micrometre wide and a metre long.
    let thin = "v 0 0 0\nv 1000 0 0\nv 1000 0.000001 0\nv 0 0.000001 0\nf 1 2 3 4\n";
    refused_keeping_earlier(
        "a quad mesh 1e-6 mm wide and 1 m long",
        &[("t.obj", thin.as_bytes())],
        "[surface]\nmesh = \"t.obj\"\n",
        &["t.obj", "too small to be a building surface"],
    );
    // The same as a designer's layout on a real surface.
    refused_keeping_earlier(
        "a layout 1e-6 mm wide",
        &[("t.obj", tiny.as_bytes())],
        "[surface]\nbuiltin = \"hypar\"\n[model]\ninit = \"t.obj\"\n",
        &["t.obj", "too small to be a building surface"],
    );
    // A layout drawn a million metres from the surface.
    let far = "v 1e9 0 0\nv 1000001000 0 0\nv 1000001000 1000 0\nv 1e9 1000 0\nf 1 2 3 4\n";
    refused_keeping_earlier(
        "a layout 1e9 mm away",
        &[("far.obj", far.as_bytes())],
        "[surface]\nbuiltin = \"hypar\"\n[model]\ninit = \"far.obj\"\n",
        &[
            "far.obj",
            "the layout lies",
            "mm from the design surface",
            "surface.unit",
        ],
    );
    // And as the curves of a D-strip model.
    refused_keeping_earlier(
        "a D-strip layout 1e9 mm away",
        &[("far.obj", far.as_bytes())],
        "[surface]\nbuiltin = \"hypar\"\n[model]\nkind = \"dstrip\"\ninit = \"far.obj\"\n",
        &["far.obj", "the layout lies"],
    );
}
