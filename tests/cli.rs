//! The command line through the real binary: exit codes, messages, and that a failed run
//! leaves an earlier output folder untouched.

mod common;
use common::*;
use std::fs;
use std::path::Path;

/// Writes `files` into `dir`.
fn write_all(dir: &Path, files: &[(&str, &str)]) {
    for (name, body) in files {
        fs::write(dir.join(name), body).unwrap();
    }
}

/// What is wrong, the files to write, and what the message must contain.
type BadInputCase = (
    &'static str,
    Vec<(&'static str, &'static str)>,
    &'static [&'static str],
);

const QUAD: &str = "v 0 0 0\nv 1000 0 0\nv 1000 1000 0\nv 0 1000 0\nf 1 2 3 4\n";

/// Snapshot of every file under `dir` (path, bytes).
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().display().to_string(),
                    fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn bad_inputs_exit_2_with_a_located_message_and_keep_earlier_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A good run first, so there is something to lose.
    let good = "[surface]\nmesh = \"surface.obj\"\n[model]\ninit = \"surface.obj\"\n";
    write_all(d, &[("surface.obj", QUAD), ("good.toml", good)]);
    let o = panelize(d, &["run", "good.toml", "--out", "out", "--quiet"]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let before = snapshot(&d.join("out"));
    assert!(!before.is_empty());

    let cases: Vec<BadInputCase> = vec![
        (
            "missing mesh file",
            vec![("j.toml", "[surface]\nmesh = \"nope.obj\"\n")],
            &["nope.obj"],
        ),
        (
            "malformed OBJ line",
            vec![
                ("m.obj", "v 0 0 0\nv 1 0\n"),
                ("j.toml", "[surface]\nmesh = \"m.obj\"\n"),
            ],
            &["m.obj:2:"],
        ),
        (
            "zero index",
            vec![
                ("m.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 1 2\n"),
                ("j.toml", "[surface]\nmesh = \"m.obj\"\n"),
            ],
            &["m.obj:4:", "index 0"],
        ),
        (
            "out-of-range index",
            vec![
                ("m.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 7\n"),
                ("j.toml", "[surface]\nmesh = \"m.obj\"\n"),
            ],
            &["m.obj:4:", "vertex 7"],
        ),
        (
            "NaN coordinate",
            vec![
                ("m.obj", "v 0 0 0\nv 1 NaN 0\nv 1 1 0\nf 1 2 3\n"),
                ("j.toml", "[surface]\nmesh = \"m.obj\"\n"),
            ],
            &["m.obj:2:", "finite"],
        ),
        (
            "infinite coordinate",
            vec![
                ("m.obj", "v 0 0 inf\nv 1 0 0\nv 1 1 0\nf 1 2 3\n"),
                ("j.toml", "[surface]\nmesh = \"m.obj\"\n"),
            ],
            &["m.obj:1:"],
        ),
        (
            "degenerate face",
            vec![
                ("m.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3 4\n"),
                ("j.toml", "[surface]\nmesh = \"m.obj\"\n"),
            ],
            &["m.obj:5:", "degenerate"],
        ),
        (
            "non-manifold edge",
            vec![
                (
                    "m.obj",
                    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
                ),
                ("j.toml", "[surface]\nmesh = \"m.obj\"\n"),
            ],
            &["m.obj:8:", "non-manifold"],
        ),
        (
            "triangle in PQ init mesh",
            vec![
                (
                    "m.obj",
                    "v 0 0 0\nv 1000 0 0\nv 1000 1000 0\nv 0 1000 0\nv -1000 500 0\nf 1 2 3 4\nf 1 4 5\n",
                ),
                (
                    "j.toml",
                    "[surface]\nmesh = \"surface.obj\"\n[model]\ninit = \"m.obj\"\n",
                ),
            ],
            &["m.obj:7:", "quadrilaterals"],
        ),
        (
            "unknown job key",
            vec![(
                "j.toml",
                "[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"pq\"\npanel_sise = 1\n",
            )],
            &["j.toml:5:", "panel_sise"],
        ),
        (
            "unknown section",
            vec![("j.toml", "[surface]\nbuiltin = \"wave\"\n[solvr]\n")],
            &["j.toml:3:", "solvr"],
        ),
        (
            "negative sheet size",
            vec![(
                "j.toml",
                "[surface]\nbuiltin = \"wave\"\n[fabrication]\nsheet_width = -100\n",
            )],
            &["j.toml", "sheet_width"],
        ),
        (
            "impossible tolerance",
            vec![(
                "j.toml",
                "[surface]\nbuiltin = \"wave\"\n[tolerances]\nplanarity = 0\n",
            )],
            &["j.toml", "tolerances.planarity"],
        ),
        (
            "unknown beam key",
            vec![(
                "j.toml",
                "[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"conical\"\n[beams]\nheight = 100\n",
            )],
            &["j.toml:6:", "height"],
        ),
        (
            "zero beam section",
            vec![(
                "j.toml",
                "[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"conical\"\n[beams]\nw = 0\n",
            )],
            &["j.toml", "beams", "w"],
        ),
        (
            "zero offset",
            vec![(
                "j.toml",
                "[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"conical\"\noffset = 0\n",
            )],
            &["j.toml", "model.offset"],
        ),
        (
            "nc1 without beams",
            vec![(
                "j.toml",
                "[surface]\nbuiltin = \"wave\"\n[nc1]\norder = \"A\"\n",
            )],
            &["j.toml", "nc1", "[beams]"],
        ),
        ("missing job file", vec![], &["missing.toml"]),
        (
            "OFF with bad count",
            vec![
                ("m.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n"),
                ("j.toml", "[surface]\nmesh = \"m.off\"\n"),
            ],
            &["m.off", "vertices"],
        ),
    ];
    for (what, files, expected) in cases {
        write_all(d, &files);
        let job = if files.is_empty() {
            "missing.toml"
        } else {
            "j.toml"
        };
        let o = panelize(d, &["run", job, "--out", "out"]);
        let stderr = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(code(&o), 2, "{what}: {}", text(&o));
        for e in expected {
            assert!(stderr.contains(e), "{what}: message lacks `{e}`: {stderr}");
        }
        assert!(!stderr.contains("panicked"), "{what}: {stderr}");
        assert_eq!(
            stderr.trim().lines().count(),
            1,
            "{what}: one clear message: {stderr}"
        );
        assert_eq!(
            snapshot(&d.join("out")),
            before,
            "{what}: earlier outputs changed"
        );
        let _ = fs::remove_file(d.join("j.toml"));
    }
}

#[test]
fn usage_errors_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let o = panelize(dir.path(), &["frobnicate"]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    let o = panelize(dir.path(), &["run", "--bogus"]);
    assert_eq!(code(&o), 2, "{}", text(&o));
}

#[test]
fn impossible_tolerance_exits_1_and_marks_outputs() {
    // A non-conjugate jittered layout with a fixed boundary cannot become planar to 1e-9.
    let dir = tempfile::tempdir().unwrap();
    let job = root().join("tests/fixtures/impossible.toml");
    let o = panelize(dir.path(), &["run", job.to_str().unwrap(), "--out", "out"]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let out = dir.path().join("out");
    let report = read_report(&out);
    assert_eq!(report["ok"], false);
    assert_eq!(report["for_fabrication"], false);
    let misses = report["misses"].as_array().unwrap();
    let planarity = misses
        .iter()
        .find(|m| m["figure"] == "planarity")
        .expect("planarity miss reported");
    assert!(planarity["value"].as_f64().unwrap() > planarity["tolerance"].as_f64().unwrap());
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("MISSED max planarity"),
        "{}",
        text(&o)
    );
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("NOT FOR FABRICATION"));
    let dxf = fs::read_to_string(out.join("sheets/sheet-1.dxf")).unwrap();
    assert!(dxf.contains("NOT FOR FABRICATION"));
    let csv = fs::read_to_string(out.join("panels.csv")).unwrap();
    assert!(csv.contains("NOT FOR FABRICATION"));
    assert!(
        fs::read_to_string(out.join("model.obj"))
            .unwrap()
            .contains("NOT FOR FABRICATION")
    );
}

#[test]
fn check_prints_figures_and_writes_json() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = root().join("samples/inspired-roof.off");
    let o = panelize(
        dir.path(),
        &["check", mesh.to_str().unwrap(), "--json", "fig.json"],
    );
    assert_eq!(code(&o), 0, "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("planarity"), "{stdout}");
    let v: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.path().join("fig.json")).unwrap()).unwrap();
    // As given, this mesh has max planarity 0.0137 (data README).
    let max = v["figures"]["planarity"]["max"].as_f64().unwrap();
    assert!((max - 0.0137).abs() < 5e-4, "max planarity {max}");
    // A quad mesh also gets its conical defect and the beam twist about vertex normals.
    assert!(v["figures"]["conical_defect"]["max"].as_f64().unwrap() > 0.0);
    assert!(v["figures"]["beam_twist_naive_deg"]["max"].is_f64());
}

#[test]
fn same_input_gives_byte_identical_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let job = root().join("samples/minimal.toml");
    for out in ["a", "b"] {
        let o = panelize(
            dir.path(),
            &["run", job.to_str().unwrap(), "--out", out, "--quiet"],
        );
        assert_eq!(code(&o), 0, "{}", text(&o));
    }
    let (a, b) = (
        snapshot(&dir.path().join("a")),
        snapshot(&dir.path().join("b")),
    );
    assert_eq!(
        a.iter().map(|f| &f.0).collect::<Vec<_>>(),
        b.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        if name == "report.json" || name == "report.html" {
            continue; // timings differ by design
        }
        assert!(x == y, "{name} differs between identical runs");
    }
    // report.json is identical once timings are removed.
    let strip = |d: &str| {
        let mut v = read_report(&dir.path().join(d));
        v.as_object_mut().unwrap().remove("timings");
        v
    };
    assert_eq!(strip("a"), strip("b"));
}

/// A layout far from conjugate: the solver must not make it flat by folding panels (every
/// step that folds one is undone), so the run ends with exit 1, planarity missed, no folded
/// panel in `model.obj`, and a diagnosis that says why and what to do.
#[test]
fn layouts_far_from_conjugate_exit_1_unfolded_with_the_cause() {
    for (fixture, cause) in [
        ("folded.toml", "not conjugate"),
        ("asymptotic.toml", "asymptotic directions"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let job = root().join("tests/fixtures").join(fixture);
        let o = panelize(dir.path(), &["run", job.to_str().unwrap(), "--out", "out"]);
        assert_eq!(code(&o), 1, "{fixture}: {}", text(&o));
        assert!(text(&o).contains(cause), "{fixture}: {}", text(&o));
        let out = dir.path().join("out");
        let report = read_report(&out);
        let misses = report["misses"].as_array().unwrap();
        assert!(
            misses.iter().any(|m| m["figure"] == "planarity"),
            "{fixture}: {misses:?}"
        );
        assert_eq!(report["for_fabrication"], false);
        let diagnosis = report["diagnosis"].as_str().unwrap();
        assert!(
            diagnosis.contains(cause) && diagnosis.contains("P-"),
            "{diagnosis}"
        );
        assert!(out.join("previews/conjugacy.png").is_file(), "{fixture}");
        // No panel folded: every corner of every face turns the same way as its face.
        let model = read_obj(&out.join("model.obj"));
        assert_eq!(
            panelize::solver::convexity::folded_faces(&model.faces, &model.vertices),
            0,
            "{fixture}: folded panels were written"
        );
    }
}

/// The asymptotic layout with the material's joint: the optimisation shrinks an interior
/// panel's edge below the joint, which is the result's doing, not bad input: exit 1, the
/// message names the panel and what to change, and the report and outputs are written, marked
/// not for fabrication, with that panel drawn without the inset.
#[test]
fn a_panel_the_optimisation_made_too_small_for_the_joint_is_exit_1_with_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let fixture = std::fs::read_to_string(root().join("tests/fixtures/asymptotic.toml")).unwrap();
    let job = dir.path().join("joint.toml");
    std::fs::write(&job, fixture.replace("joint_gap = 0.0", "")).unwrap();
    let o = panelize(dir.path(), &["run", job.to_str().unwrap(), "--out", "out"]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("after optimisation") && t.contains("P-") && t.contains("joint_gap"),
        "{t}"
    );
    let report = read_report(&dir.path().join("out"));
    assert_eq!(report["for_fabrication"], false);
    let warnings = report["warnings"].as_array().unwrap();
    assert!(
        warnings.iter().any(|w| w
            .as_str()
            .is_some_and(|w| w.contains("collapse") && w.contains("joint_gap"))),
        "{warnings:?}"
    );
    assert!(
        report["diagnosis"]
            .as_str()
            .unwrap()
            .contains("asymptotic directions")
    );
}

#[test]
fn timings_add_up_and_levels_are_numbered_alike() {
    let dir = tempfile::tempdir().unwrap();
    let job = root().join("samples/minimal.toml");
    let o = panelize(dir.path(), &["run", job.to_str().unwrap(), "--out", "out"]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let report = read_report(&dir.path().join("out"));
    let t = report["timings"].as_object().unwrap();
    let total = t["total_s"].as_f64().unwrap();
    let stages: f64 = t
        .iter()
        .filter(|(k, _)| *k != "total_s" && *k != "within")
        .map(|(_, v)| v.as_f64().unwrap())
        .sum();
    eprintln!("stages {stages:.4} s, total {total:.4} s");
    assert!(total > 0.0 && (stages - total).abs() <= 0.05 * total);
    // Levels: 1-based in the report, the timings and the HTML alike.
    let levels = report["levels"].as_array().unwrap();
    let within = t["within"].as_object().unwrap();
    for (k, l) in levels.iter().enumerate() {
        assert_eq!(l["level"].as_u64().unwrap() as usize, k + 1);
        assert!(within.contains_key(&format!("level_{}_solve_s", k + 1)));
    }
    let html = fs::read_to_string(dir.path().join("out/report.html")).unwrap();
    assert!(html.contains("Level 1 ·") && !html.contains("Level 0 ·"));
    // Angles in degrees with fixed decimals, never in scientific notation.
    let stdout = String::from_utf8_lossy(&o.stdout);
    for line in stdout.lines().filter(|l| l.contains("_deg ")) {
        assert!(
            line.contains('°') && !line.contains("e1") && !line.contains("e-"),
            "{line}"
        );
    }
}

#[test]
fn a_surface_of_implausible_size_is_named_with_its_unit_key() {
    let dir = tempfile::tempdir().unwrap();
    // The gridshell mesh is in metres: read as millimetres, it is 24 mm across.
    let mesh = root().join("samples/gridshell.obj");
    let job = format!(
        "[surface]\nmesh = {mesh:?}\n[model]\nkind = \"gridshell\"\n[beams]\nh = 140.0\nw = 70.0\n"
    );
    write_all(dir.path(), &[("job.toml", &job)]);
    let o = panelize(dir.path(), &["run", "job.toml", "--out", "out"]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("surface.unit") && t.contains("24.0000"), "{t}");
    assert!(!dir.path().join("out").exists());
    // A run that goes through says it in its report and on the command line.
    let job = "[surface]\nmesh = \"tiny.obj\"\n[model]\ninit = \"tiny.obj\"\n";
    let tiny = "v 0 0 0\nv 100 0 0\nv 100 100 0\nv 0 100 0\nf 1 2 3 4\n";
    write_all(dir.path(), &[("tiny.toml", job), ("tiny.obj", tiny)]);
    let o = panelize(dir.path(), &["run", "tiny.toml", "--out", "tiny"]);
    assert!(code(&o) <= 1, "{}", text(&o));
    assert!(text(&o).contains("WARNING") && text(&o).contains("surface.unit"));
    let report = read_report(&dir.path().join("tiny"));
    assert!(report["warnings"][0].as_str().unwrap().contains("100.0000"));
    // Strip models take their own route and say it as well.
    let grid: String = (0..16)
        .map(|k| format!("v {} {} 0\n", 30 * (k % 4), 30 * (k / 4)))
        .chain((0..9).map(|k| {
            let a = k / 3 * 4 + k % 3 + 1;
            format!("f {a} {} {} {}\n", a + 1, a + 5, a + 4)
        }))
        .collect();
    let job = "[surface]\nmesh = \"grid.obj\"\n[model]\nkind = \"dstrip\"\ninit = \"grid.obj\"\n";
    write_all(dir.path(), &[("strips.toml", job), ("grid.obj", &grid)]);
    let o = panelize(dir.path(), &["run", "strips.toml", "--out", "strips"]);
    assert!(code(&o) <= 1, "{}", text(&o));
    let report = read_report(&dir.path().join("strips"));
    assert!(
        report["warnings"][0].as_str().unwrap().contains("90.0000"),
        "{}",
        text(&o)
    );
}

/// `check --json` never writes over the mesh it measures nor the `--surface` file, however the
/// path is spelled: the same name, `./`, through `..`, absolute, a symbolic link or a hard link.
#[cfg(unix)]
#[test]
fn check_json_refuses_the_files_it_reads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fs::copy(root().join("samples/layout.obj"), d.join("mesh.obj")).unwrap();
    fs::copy(root().join("samples/roof.obj"), d.join("surface.obj")).unwrap();
    fs::create_dir(d.join("sub")).unwrap();
    std::os::unix::fs::symlink("mesh.obj", d.join("mesh-link.json")).unwrap();
    // A link back up to the folder, kept outside it so the snapshot does not loop.
    let elsewhere = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink(d, elsewhere.path().join("up")).unwrap();
    let via_link = |name: &str| elsewhere.path().join("up").join(name).display().to_string();
    let (mesh_via_link, surface_via_link) = (via_link("mesh.obj"), via_link("surface.obj"));
    fs::hard_link(d.join("mesh.obj"), d.join("mesh-hard.json")).unwrap();
    fs::hard_link(d.join("surface.obj"), d.join("surface-hard.json")).unwrap();
    let before = snapshot(d);
    let abs_mesh = d.join("mesh.obj").display().to_string();
    for (json, input) in [
        ("mesh.obj", "mesh.obj"),
        ("./mesh.obj", "mesh.obj"),
        ("sub/../mesh.obj", "mesh.obj"),
        (abs_mesh.as_str(), "mesh.obj"),
        (mesh_via_link.as_str(), "mesh.obj"),
        ("mesh-link.json", "mesh.obj"),
        ("mesh-hard.json", "mesh.obj"),
        ("surface.obj", "surface.obj"),
        (surface_via_link.as_str(), "surface.obj"),
        ("surface-hard.json", "surface.obj"),
    ] {
        let o = panelize(
            d,
            &[
                "check",
                "mesh.obj",
                "--surface",
                "surface.obj",
                "--json",
                json,
            ],
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(code(&o), 2, "--json {json}: {}", text(&o));
        assert_eq!(err.trim_end().lines().count(), 1, "--json {json}: {err}");
        assert!(
            err.contains(json) && err.contains(input) && err.contains("--json figures.json"),
            "--json {json}: {err}"
        );
        assert!(o.stdout.is_empty(), "--json {json}: nothing measured");
        assert_eq!(snapshot(d), before, "--json {json}: nothing written");
    }
    // Another file is written, and the inputs are as they were.
    let o = panelize(
        d,
        &[
            "check",
            "mesh.obj",
            "--surface",
            "surface.obj",
            "--json",
            "sub/fig.json",
        ],
    );
    assert_eq!(code(&o), 0, "{}", text(&o));
    let v: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("sub/fig.json")).unwrap()).unwrap();
    assert!(v["figures"]["closeness"]["max"].is_number(), "{v}");
    let after: Vec<_> = snapshot(d)
        .into_iter()
        .filter(|(p, _)| p != "sub/fig.json")
        .collect();
    assert_eq!(after, before);
}
