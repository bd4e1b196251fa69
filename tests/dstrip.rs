//! D-strip samples reach the strip bars, re-measured from the files: closeness of `model.obj`
//! against `surface.obj`, one `g S-<k>` group per strip, strip developability in the report
//! and at every ruling of `model.obj`,
//! and the cut outlines of the strip sheet files as long as the strips' boundaries in `model.obj`.
//! Bad `[model.dstrip]` keys are exit 2 naming the key.

mod common;
use common::*;
use panelize::math::Vec3;
use panelize::mesh::PolyMesh;
use panelize::quality::{self, Stats};
use panelize::surfaces::MeshSurface;

fn check_sample(name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = run_job(
        dir.path(),
        &root().join(format!("samples/{name}.toml")),
        &out,
    );
    assert_eq!(code(&o), 0, "{name}: {}", text(&o));
    let report = read_report(&out);
    assert_eq!(
        report["ok"],
        serde_json::Value::Bool(true),
        "{}",
        report["misses"]
    );
    assert_eq!(report["for_fabrication"], serde_json::Value::Bool(true));
    check_files(name, &out, &report, 1e-3);
    // Generated strips cover the design surface, re-measured from the files: the strips'
    // sampled quads against the surface's tessellation, at the default tolerance.
    assert_eq!(report["tolerances"]["coverage"].as_f64(), Some(0.995));
    let ratio = read_obj(&out.join("model.obj")).area() / read_obj(&out.join("surface.obj")).area();
    eprintln!("{name}: coverage re-measured {:.2} %", 100.0 * ratio);
    assert!(ratio >= 0.995, "{name}: the strips cover {ratio}");
}

/// Sections over part of a surface leave the rest bare: a generated strip layout that covers
/// less than 99.5 % is exit 1 with a MISSED coverage line naming the bare band, its outputs
/// written and marked; the same job with a `tolerances.coverage` it meets is exit 0.
#[test]
fn strips_over_part_of_the_surface_miss_coverage_naming_the_bare_band() {
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("half.toml");
    let body = "name = \"half\"\n[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n\
                levels = 1\n[model.dstrip]\ninit = \"sections\"\ndirection = [0.0, 0.0, 1.0]\n\
                heights = [3000.0, 6000.0, 9000.0]\ncontrol_points = 12\n";
    std::fs::write(&job, body).unwrap();
    let out = dir.path().join("out");
    let o = panelize(
        dir.path(),
        &["run", job.to_str().unwrap(), "--out", out.to_str().unwrap()],
    );
    assert_eq!(code(&o), 1, "{}", text(&o));
    let report = read_report(&out);
    let cov = report["coverage"].as_f64().unwrap();
    let ratio = read_obj(&out.join("model.obj")).area() / read_obj(&out.join("surface.obj")).area();
    assert!((cov - ratio).abs() < 1e-3, "report {cov}, files {ratio}");
    assert!(cov < 0.6, "{cov}");
    let line = text(&o)
        .lines()
        .find(|l| l.starts_with("MISSED") && l.contains("coverage"))
        .unwrap_or_else(|| panic!("no coverage miss: {}", text(&o)))
        .to_string();
    assert!(line.contains("bare region"), "{line}");
    assert!(out.join("NOT-FOR-FABRICATION").exists());
    assert!(out.join("strips.csv").exists() && out.join("model.obj").exists());
    // The bare bands are below 3 m and above 9 m: the largest named lies outside the strips.
    let detail = report["misses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["figure"] == "coverage")
        .and_then(|m| m["detail"].as_str())
        .unwrap()
        .to_string();
    let z: Vec<f64> = detail
        .split("z ")
        .nth(1)
        .unwrap()
        .split([')', ';'])
        .next()
        .unwrap()
        .split(" to ")
        .map(|t| t.trim().parse::<f64>().unwrap())
        .collect();
    assert!(z[1] <= 3100.0 || z[0] >= 8900.0, "{detail}");
    std::fs::write(
        &job,
        format!("{body}[tolerances]\ncoverage = {:.3}\n", cov - 0.01),
    )
    .unwrap();
    let out2 = dir.path().join("out2");
    let o = run_job(dir.path(), &job, &out2);
    assert_eq!(code(&o), 0, "{}", text(&o));
}

/// The strip bars re-measured from the written files, mean closeness against `closeness_bar`;
/// returns the closeness of `model.obj`'s vertices to `surface.obj`.
fn check_files(
    name: &str,
    out: &std::path::Path,
    report: &serde_json::Value,
    closeness_bar: f64,
) -> Stats {
    assert_eq!(report["model"], "dstrip");
    for (figure, bar) in [
        ("unroll_distortion", 1e-4),
        ("development_mismatch_mm", 0.1),
    ] {
        let max = report["figures"][figure]["max"].as_f64().unwrap();
        assert!(max <= bar, "{name}: {figure} {max}");
    }
    let dev = &report["figures"]["strip_developability_deg"];
    assert!(dev["max"].as_f64().unwrap() <= 0.01, "{name}: {dev}");
    // Every strip label reads upright on its sheet: its writing, the TEXT's own rotation
    // and its piece's INSERT together, runs at most 90° from the sheet's x axis.
    let sheets = sheet_files(out, "strip-");
    assert!(!sheets.is_empty(), "{name}: no strip sheets");
    let mut labels = 0;
    for sheet in &sheets {
        for (id, _, degrees) in read_dxf_turned_texts(sheet, "LABEL") {
            let a = (degrees + 180.0).rem_euclid(360.0) - 180.0;
            assert!(
                a.abs() <= 90.0 + 1e-6,
                "{name}: {id} on {} turned {a:.1}°",
                sheet.display()
            );
            labels += 1;
        }
    }
    eprintln!(
        "{name}: {labels} strip labels upright on {} sheets",
        sheets.len()
    );
    assert!(labels > 0, "{name}: no labels");
    let model = read_obj(&out.join("model.obj"));
    let surface = read_obj(&out.join("surface.obj"));
    let closeness = Stats::of(&quality::closeness(
        &model,
        &MeshSurface::new(&surface).unwrap(),
    ));
    eprintln!(
        "{name}: mean closeness of model.obj to surface.obj {:.3e}",
        closeness.mean
    );
    assert!(
        closeness.mean <= closeness_bar,
        "{name}: mean closeness {closeness:?}"
    );
    let reported = report["figures"]["closeness"]["mean"].as_f64().unwrap();
    assert!(
        reported <= closeness_bar,
        "{name}: reported mean closeness {reported}"
    );
    // One group per strip, in order.
    let obj = std::fs::read_to_string(out.join("model.obj")).unwrap();
    let groups: Vec<&str> = obj.lines().filter_map(|l| l.strip_prefix("g ")).collect();
    assert!(groups.len() >= 2, "{name}: {} groups", groups.len());
    for (k, g) in groups.iter().enumerate() {
        assert_eq!(*g, format!("S-{k}"));
    }
    assert!(!out.join("panels.dxf").exists() && sheet_files(out, "").is_empty());
    // Every strip is a band of quads, one per ruling interval, faces in ruling order (each
    // strip over its own range, so with its own count): its boundary is the two curves and
    // the end rulings; a piece cut at ruling `s` adds that ruling twice to the cut outlines.
    let group_faces = obj_group_face_counts(&obj);
    assert_eq!(group_faces.len(), groups.len());
    assert_eq!(group_faces.iter().sum::<usize>(), model.faces.len());
    let first: Vec<usize> = group_faces
        .iter()
        .scan(0, |at, &n| {
            *at += n;
            Some(*at - n)
        })
        .collect();
    let dev_files = ruling_developability_deg(&model, &group_faces, &first);
    eprintln!("{name}: developability at every written ruling, max {dev_files:.2e} deg");
    assert!(
        dev_files <= 0.01,
        "{name}: model.obj developability {dev_files} deg"
    );
    let len = |a: usize, b: usize| (model.vertices[a] - model.vertices[b]).norm();
    let mut boundary = 0.0;
    let mut cuts = 0.0;
    let csv = std::fs::read_to_string(out.join("strips.csv")).unwrap();
    let mut rows = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "piece_rulings").unwrap();
    for (k, row) in rows.enumerate() {
        let per_strip = group_faces[k];
        let faces = &model.faces[first[k]..first[k] + per_strip];
        for f in faces {
            boundary += len(f[0], f[1]) + len(f[2], f[3]);
        }
        boundary +=
            len(faces[0][0], faces[0][3]) + len(faces[per_strip - 1][1], faces[per_strip - 1][2]);
        let ranges: Vec<&str> = row.split(',').nth(col).unwrap().split(';').collect();
        for r in &ranges[..ranges.len() - 1] {
            let s: usize = r.split('-').nth(1).unwrap().parse().unwrap();
            cuts += 2.0 * len(faces[s][0], faces[s][3]);
        }
    }
    let files = sheet_files(out, "strip-");
    assert!(!files.is_empty(), "{name}: no sheets/strip-sheet-<n>.dxf");
    let flat: f64 = files
        .iter()
        .flat_map(|f| read_dxf_polylines(f))
        .filter(|p| p.layer == "CUT")
        .map(|p| {
            let n = p.points.len();
            (0..n)
                .map(|i| (p.points[(i + 1) % n] - p.points[i]).norm())
                .sum::<f64>()
        })
        .sum();
    let expected = boundary + cuts;
    eprintln!("{name}: cut outlines {flat:.3} mm, 3D boundaries and cuts {expected:.3} mm");
    assert!(
        (flat - expected).abs() <= 1e-4 * expected,
        "{name}: {flat} vs {expected}"
    );
    // Every engraved ID inside its piece, the clearance from every cut line; a piece without
    // its ID is named in the report.
    let clearance = panelize::fabricate::FabricationSettings::default().engrave_clearance;
    let (mut engraved, mut least) = (0, f64::INFINITY);
    for f in &files {
        let (n, l) = assert_engraving_clearance(f, clearance, name);
        engraved += n;
        least = least.min(l);
    }
    eprintln!("{name}: {engraved} engraved strokes, at least {least:.2} mm from the cut");
    assert!(engraved > 0, "{name}: nothing engraved");
    let labels: Vec<_> = files
        .iter()
        .flat_map(|f| read_dxf_texts(f, "LABEL"))
        .collect();
    let warnings = report["warnings"].to_string();
    let pieces = csv
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .flat_map(|row| {
            let col = header.iter().position(|h| *h == "piece_ids").unwrap();
            row.split(',')
                .nth(col)
                .unwrap()
                .split(';')
                .map(str::to_string)
                .collect::<Vec<_>>()
        });
    for piece in pieces {
        assert!(
            labels.iter().any(|(t, _)| *t == piece) || warnings.contains(&piece),
            "{name}: piece {piece} has no LABEL and is not named in the report"
        );
    }
    assert!(out.join("previews/developability.png").is_file());
    assert!(out.join("report.html").is_file());
    closeness
}

/// Strip developability re-measured at every ruling of `model.obj` (each strip a band of
/// quads `[a_s, a_s+1, b_s+1, b_s]` in ruling order): the angle between `r × a'` and `r × b'`
/// at both ends of ruling `r = b − a`, tangents by second-order differences along each
/// boundary. The written rulings lie far closer together than the report's samples, so a fold
/// between those would show here.
fn ruling_developability_deg(model: &PolyMesh, group_faces: &[usize], first: &[usize]) -> f64 {
    ruling_developability_per_strip(model, group_faces, first)
        .iter()
        .flatten()
        .fold(0.0, |w: f64, &d| w.max(d))
}

/// [`ruling_developability_deg`] per strip, ruling after ruling (first ruling at the strip's
/// `u0`, last at its `u1`).
fn ruling_developability_per_strip(
    model: &PolyMesh,
    group_faces: &[usize],
    first: &[usize],
) -> Vec<Vec<f64>> {
    let mut all = Vec::new();
    for (k, &n) in group_faces.iter().enumerate() {
        let faces = &model.faces[first[k]..first[k] + n];
        let side = |c0: usize, c1: usize| -> Vec<Vec3> {
            let mut pts: Vec<Vec3> = faces.iter().map(|f| model.vertices[f[c0]]).collect();
            pts.push(model.vertices[faces[n - 1][c1]]);
            pts
        };
        let (a, b) = (side(0, 1), side(3, 2));
        let tangent = |p: &[Vec3], s: usize| -> Vec3 {
            let m = p.len() - 1;
            if m < 2 {
                p[m] - p[0]
            } else if s == 0 {
                -3.0 * p[0] + 4.0 * p[1] - p[2]
            } else if s == m {
                3.0 * p[m] - 4.0 * p[m - 1] + p[m - 2]
            } else {
                p[s + 1] - p[s - 1]
            }
        };
        all.push(
            (0..a.len())
                .map(|s| {
                    let r = b[s] - a[s];
                    let (na, nb) = (r.cross(&tangent(&a, s)), r.cross(&tangent(&b, s)));
                    na.cross(&nb).norm().atan2(na.dot(&nb)).to_degrees()
                })
                .collect(),
        );
    }
    all
}

/// Faces after each `g` line of an OBJ, group after group.
fn obj_group_face_counts(obj: &str) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::new();
    for l in obj.lines() {
        if l.starts_with("g ") {
            out.push(0);
        } else if l.starts_with("f ")
            && let Some(n) = out.last_mut()
        {
            *n += 1;
        }
    }
    out
}

#[test]
fn facade_from_floor_slab_sections_meets_the_bars() {
    check_sample("facade-strips");
}

#[test]
fn roof_from_its_own_pq_mesh_meets_the_bars() {
    check_sample("roof-strips");
}

/// A real roof mesh (not made by this project, ragged boundary) as design surface and
/// `model.init`: its largest block of whole quads starts the strips, which are not developable
/// as given and need the optimisation. Every figure meets its default tolerance (the sample
/// sets none), closeness too, re-measured from `model.obj` against `surface.obj`: mean within
/// 1e-3 of the bbox diagonal, max within the default 5e-3.
#[test]
fn real_roof_mesh_rows_are_optimised_to_developable_strips() {
    let name = "inspired-roof-strips";
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = run_job(
        dir.path(),
        &root().join(format!("samples/{name}.toml")),
        &out,
    );
    let report = read_report(&out);
    let first = &report["levels"][0]["history"];
    assert!(
        !first.as_array().unwrap().is_empty(),
        "the roof's rows must need optimisation"
    );
    let start = report["initial_figures"]["strip_developability_deg"]["max"]
        .as_f64()
        .unwrap();
    assert!(start > 1.0, "initial developability {start}");
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_eq!(
        report["ok"],
        serde_json::Value::Bool(true),
        "{}",
        report["misses"]
    );
    for (figure, default) in [("closeness", 5e-3), ("closeness_mean", 1e-3)] {
        assert_eq!(
            report["tolerances"][figure].as_f64(),
            Some(default),
            "{figure}"
        );
    }
    let closeness = check_files(name, &out, &report, 1e-3);
    assert!(closeness.max <= 5e-3, "{name}: closeness {closeness:?}");
    // No strip is squeezed on the way (the projection slides curves along the roof): the
    // narrowest ruling of `model.obj` (vertex `s` of one curve to vertex `s` of the next) is
    // at least 0.4 of the mean ruling.
    let model = read_obj(&out.join("model.obj"));
    let curves = report["levels"][1]["faces"].as_u64().unwrap() as usize + 1;
    let row = model.vertices.len() / curves;
    let rulings: Vec<f64> = (0..(curves - 1) * row)
        .map(|v| (model.vertices[v + row] - model.vertices[v]).norm())
        .collect();
    let mean = rulings.iter().sum::<f64>() / rulings.len() as f64;
    let least = rulings.iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!("{name}: rulings {least:.0} mm to mean {mean:.0} mm");
    assert!(
        least >= 0.4 * mean,
        "{name}: a ruling of {least} mm, mean {mean} mm"
    );
}

/// Quads that cannot be labelled as one grid are exit 2 naming the vertex or face.
#[test]
fn a_quad_mesh_that_is_no_grid_is_exit_2_naming_where() {
    let dir = tempfile::tempdir().unwrap();
    // A closed band of 4 × 2 quads: walking around it meets the first column again.
    let mut obj = String::new();
    for r in 0..3 {
        for c in 0..4 {
            let a = std::f64::consts::TAU * c as f64 / 4.0;
            obj += &format!(
                "v {} {} {}\n",
                1000.0 * a.cos(),
                1000.0 * a.sin(),
                500.0 * r as f64
            );
        }
    }
    for r in 0..2 {
        for c in 0..4 {
            let v = |r: usize, c: usize| r * 4 + c % 4 + 1;
            obj += &format!(
                "f {} {} {} {}\n",
                v(r, c),
                v(r, c + 1),
                v(r + 1, c + 1),
                v(r + 1, c)
            );
        }
    }
    std::fs::write(dir.path().join("band.obj"), obj).unwrap();
    let job = dir.path().join("j.toml");
    std::fs::write(
        &job,
        "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\ninit = \"band.obj\"\n",
    )
    .unwrap();
    let o = run_job(dir.path(), &job, &dir.path().join("out"));
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(text(&o).contains("band.obj"), "{}", text(&o));
    assert!(
        text(&o).contains("reached both at grid position"),
        "{}",
        text(&o)
    );
    assert!(!dir.path().join("out").exists());
    // `model.dstrip.init` beside `model.init` is refused naming the key.
    std::fs::write(
        &job,
        "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\ninit = \"band.obj\"\n[model.dstrip]\ninit = \"sections\"\n",
    )
    .unwrap();
    let o = run_job(dir.path(), &job, &dir.path().join("out"));
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(text(&o).contains("model.dstrip.init"), "{}", text(&o));
}

/// A design mesh: the section curves are traced on its fitted surface and closeness is
/// measured against the mesh; a canopy sectioned by vertical planes every 2 m is doubly
/// curved where the strips cannot follow it, which the run names per strip (exit 1).
#[test]
fn strips_on_a_design_mesh_are_traced_on_its_fit() {
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("canopy.toml");
    std::fs::write(
        &job,
        format!(
            "[surface]\nmesh = \"{}\"\n[model]\nkind = \"dstrip\"\nlevels = 1\n[model.dstrip]\ndirection = [0.0, 1.0, 0.0]\nspacing = 2000.0\n",
            root().join("samples/canopy-mesh.obj").display()
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run_job(dir.path(), &job, &out);
    assert!(code(&o) <= 1, "{}", text(&o));
    let report = read_report(&out);
    assert!(
        report["surface"].as_str().unwrap().contains("fitted"),
        "{}",
        report["surface"]
    );
    assert!(report["figures"]["fit_deviation"]["max"].is_number());
    // Closeness in the report is against the mesh: re-measured from model.obj.
    let model = read_obj(&out.join("model.obj"));
    let mesh = read_obj(&root().join("samples/canopy-mesh.obj"));
    let c = Stats::of(&quality::closeness(
        &model,
        &MeshSurface::new(&mesh).unwrap(),
    ));
    let reported = report["figures"]["closeness"]["mean"].as_f64().unwrap();
    assert!(
        c.mean <= 2.0 * reported + 1e-6 && c.mean >= 0.5 * reported - 1e-6,
        "{c:?} vs {reported}"
    );
    assert!(out.join("sheets/strip-sheet-1.dxf").is_file());
}

/// Close horizontal sections of the canopy mesh: the optimisation collapses a strip, which is
/// the run's outcome, not bad input: exit 1, a report naming the strip and what to do, outputs
/// marked not for fabrication, the collapsed strip left out of the cutting patterns.
#[test]
fn a_strip_the_optimisation_collapsed_is_exit_1_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("canopy.toml");
    std::fs::write(
        &job,
        format!(
            "[surface]\nmesh = \"{}\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\nspacing = 300.0\n",
            root().join("samples/canopy-mesh.obj").display()
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run_job(dir.path(), &job, &out);
    let t = text(&o);
    assert_eq!(code(&o), 1, "{t}");
    let report = read_report(&out);
    assert_eq!(report["for_fabrication"], false);
    let warnings = report["warnings"].to_string();
    let collapsed: Vec<&str> = warnings
        .split("strip S-")
        .skip(1)
        .filter(|w| w.contains("left out of the strip cut files"))
        .map(|w| w.split(|c: char| !c.is_ascii_digit()).next().unwrap())
        .collect();
    eprintln!("collapsed strips: {collapsed:?}");
    if collapsed.is_empty() {
        // No strip collapsed: the run is exit 1 for a tolerance it missed.
        assert!(
            report["misses"].as_array().is_some_and(|m| !m.is_empty()),
            "{report}"
        );
        return;
    }
    assert!(warnings.contains("spacing"), "{warnings}");
    let csv = std::fs::read_to_string(out.join("strips.csv")).unwrap();
    assert!(csv.contains("NOT FOR FABRICATION"), "{csv}");
    for k in collapsed {
        let id = format!("S-{k},");
        assert!(
            !csv.lines().any(|l| l.starts_with(&id)),
            "collapsed S-{k} has a row in strips.csv"
        );
    }
    assert!(out.join("model.obj").is_file() && out.join("sheets/strip-sheet-1.dxf").is_file());
}

#[test]
fn bad_strip_keys_are_exit_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (body, key) in [
        (
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"pq\"\n[model.dstrip]\nspacing = 3000.0\n",
            "model.dstrip",
        ),
        (
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\nheights = [3000.0, 1000.0]\n",
            "model.dstrip.heights",
        ),
        (
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\ncontrol_points = 2\n",
            "model.dstrip.control_points",
        ),
        (
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\npolish_below_deg = 0.0\n",
            "model.dstrip.polish_below_deg",
        ),
        (
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\nprojection_normal_stiffness = -1.0\n",
            "model.dstrip.projection_normal_stiffness",
        ),
        (
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n[tolerances]\nconical_defect = 1e-6\n",
            "tolerances.conical_defect",
        ),
        (
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\nheights = [100.0, 90000.0]\n",
            "90000",
        ),
        (
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\ncover = \"all\"\n",
            "model.dstrip.cover",
        ),
        (
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\ninit = \"x.obj\"\n[model.dstrip]\ncover = \"some\"\n",
            "expected `block` or `all`",
        ),
    ] {
        let job = dir.path().join("j.toml");
        std::fs::write(&job, body).unwrap();
        let o = run_job(dir.path(), &job, &dir.path().join("out"));
        assert_eq!(code(&o), 2, "{body}: {}", text(&o));
        assert!(text(&o).contains(key), "{body}: {}", text(&o));
    }
}

/// Straight sections of a hyperbolic paraboloid 4 m apart: the strips between them twist, and
/// developable strips this wide cannot stay on the surface. The run is exit 1 and names, per
/// strip, the figure, the value against its tolerance and where, in the summary, report.json
/// and report.html; the place named lies on that strip in `model.obj`.
#[test]
fn too_few_strips_on_a_doubly_curved_surface_are_named_per_strip() {
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("few.toml");
    std::fs::write(
        &job,
        "name = \"few-strips\"\n[surface]\nbuiltin = \"hypar\"\n[model]\nkind = \"dstrip\"\nlevels = 1\n\
         [model.dstrip]\ninit = \"sections\"\ndirection = [0.0, 1.0, 0.0]\nspacing = 4000.0\ncontrol_points = 8\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = panelize(
        dir.path(),
        &["run", job.to_str().unwrap(), "--out", out.to_str().unwrap()],
    );
    assert_eq!(code(&o), 1, "{}", text(&o));
    let report = read_report(&out);
    assert_eq!(report["ok"], serde_json::Value::Bool(false));
    let diagnosis = report["diagnosis"]
        .as_str()
        .expect("a diagnosis")
        .to_string();
    assert!(text(&o).contains(&diagnosis), "{}", text(&o));
    // The summary counts strips, pieces and sheets, not panels.
    let strips = report["levels"][0]["faces"].as_u64().unwrap();
    assert!(
        text(&o).contains(&format!(" {strips} strips covering "))
            && text(&o).contains(" pieces on "),
        "{}",
        text(&o)
    );
    assert!(!text(&o).contains(" panels covering "), "{}", text(&o));
    let html = std::fs::read_to_string(out.join("report.html"))
        .unwrap()
        .replace("&gt;", ">")
        .replace("&lt;", "<")
        .replace("&#x2f;", "/")
        .replace("&#x27;", "'")
        .replace("&quot;", "\"")
        .replace("&amp;", "&");
    let worst = diagnosis.split("worst first: ").nth(1).unwrap();
    let first = worst.split("; ").next().unwrap();
    assert!(html.contains(first), "report.html lacks {first}");
    // Every missed figure of the strips is named for at least one strip (coverage, a figure
    // of the whole model, names its bare regions in its own line).
    for m in report["misses"].as_array().unwrap() {
        let figure = m["figure"].as_str().unwrap();
        if figure == "coverage" {
            continue;
        }
        // The first 12 worst entries are named, the rest counted: a figure missed by less
        // may be among those counted.
        assert!(
            diagnosis.contains(&format!(" {figure} ")) || diagnosis.contains(" more. "),
            "{figure} not named: {diagnosis}"
        );
    }
    // The worst entry: `strip S-<k> <figure> max = <value> > <tolerance> (<factor>x) at u = <u>
    // (<x>, <y>, <z>) mm`; its strip's worst value is the run's max of that figure.
    let words: Vec<&str> = first.split_whitespace().collect();
    assert_eq!(words[0], "strip");
    let id = words[1];
    let figure = words[2];
    assert_eq!(words[3], "max");
    let value: f64 = words[5].trim_end_matches('°').parse().unwrap();
    let max = report["figures"][figure]["max"].as_f64().unwrap();
    assert!((value - max).abs() <= 1e-3 * max, "{value} vs {max}");
    let tolerance: f64 = words[7].trim_end_matches('°').parse().unwrap();
    assert!(value > tolerance);
    let open = first.rfind('(').unwrap();
    let xyz: Vec<f64> = first[open + 1..first.rfind(')').unwrap()]
        .split(", ")
        .map(|c| c.parse().unwrap())
        .collect();
    let at = panelize::math::Vec3::new(xyz[0], xyz[1], xyz[2]);
    // The place lies within strip `id` of model.obj (its group's quads), not on another.
    let model = read_obj(&out.join("model.obj"));
    let obj = std::fs::read_to_string(out.join("model.obj")).unwrap();
    let groups: Vec<&str> = obj.lines().filter_map(|l| l.strip_prefix("g ")).collect();
    let per = model.faces.len() / groups.len();
    let distance_to_group = |g: usize| {
        model.faces[g * per..(g + 1) * per]
            .iter()
            .map(|f| {
                let c = f
                    .iter()
                    .map(|&v| model.vertices[v])
                    .sum::<panelize::math::Vec3>()
                    / 4.0;
                (c - at).norm()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let k = groups.iter().position(|g| *g == id).unwrap();
    let nearest = (0..groups.len())
        .min_by(|&a, &b| distance_to_group(a).total_cmp(&distance_to_group(b)))
        .unwrap();
    assert_eq!(nearest, k, "{first}: nearest strip is {}", groups[nearest]);
    assert!(
        !std::fs::read_to_string(out.join("strips.csv"))
            .unwrap()
            .contains("for fabrication\n")
    );
}

/// A ragged (staircase) quad mesh on a cylinder, rows around its axis: with
/// `model.dstrip.cover = "all"` every run of quads between two rows is a strip over its own
/// range (a row with a notch is two curves), so the strips cover the whole mesh, and every
/// bar holds, re-measured from the files (outline lengths against `model.obj`'s groups).
#[test]
fn a_ragged_mesh_is_covered_whole_by_strips_over_their_own_ranges() {
    let dir = tempfile::tempdir().unwrap();
    // Row pairs r = 0..6 take the quads of columns lo..hi (5° each, radius 8 m), rows 1 m
    // apart along the axis; row pair 3 misses columns 7 and 8 (two strips there).
    let cols: [(usize, usize); 6] = [(4, 10), (2, 13), (0, 16), (1, 15), (3, 14), (5, 9)];
    let at = |r: usize, c: usize| {
        let t = (5.0 * c as f64).to_radians();
        [1000.0 * r as f64, 8000.0 * t.sin(), 8000.0 * t.cos()]
    };
    let mut obj = String::new();
    for r in 0..=6 {
        for c in 0..=16 {
            let p = at(r, c);
            obj += &format!("v {} {} {}\n", p[0], p[1], p[2]);
        }
    }
    let v = |r: usize, c: usize| r * 17 + c + 1;
    let mut quads = 0;
    for (r, &(lo, hi)) in cols.iter().enumerate() {
        for c in lo..hi {
            if r == 3 && (7..9).contains(&c) {
                continue;
            }
            obj += &format!(
                "f {} {} {} {}\n",
                v(r, c),
                v(r, c + 1),
                v(r + 1, c + 1),
                v(r + 1, c)
            );
            quads += 1;
        }
    }
    std::fs::write(dir.path().join("ragged.obj"), &obj).unwrap();
    let job = dir.path().join("ragged.toml");
    std::fs::write(
        &job,
        "name = \"ragged\"\n[surface]\nmesh = \"ragged.obj\"\n[model]\nkind = \"dstrip\"\ninit = \"ragged.obj\"\n[model.dstrip]\ncover = \"all\"\ncontrol_points = 12\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run_job(dir.path(), &job, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let report = read_report(&out);
    assert_eq!(
        report["ok"],
        serde_json::Value::Bool(true),
        "{}",
        report["misses"]
    );
    let coverage = report["coverage"].as_f64().unwrap();
    eprintln!("ragged: {quads} quads, coverage {coverage:.4}");
    assert!(coverage >= 0.995, "coverage {coverage}");
    // 6 row pairs, one of them in two runs: 7 strips on the first level.
    assert_eq!(report["levels"][0]["faces"].as_u64(), Some(7));
    check_files("ragged", &out, &report, 1e-3);
}

/// A generated tower facade in metres, as a designer would bring it: a sheet two radians wide
/// around a vertical axis, 60 m high, twisting by 1.2 rad over its height and bulging by 30 %
/// at mid-height (radius 12 m at top and bottom), a 36 × 60 grid of quads split into triangles.
/// Its side edges are helices, so the horizontal sections meet them obliquely.
fn twisted_tower_obj() -> String {
    let (nu, nv, h) = (36usize, 60usize, 60.0f64);
    let mut obj = String::from("# twisted, bulging tower facade, metres\n");
    for j in 0..=nv {
        let z = h * j as f64 / nv as f64;
        let r = 12.0 * (1.0 + 0.3 * (std::f64::consts::PI * z / h).sin());
        for i in 0..=nu {
            let phi = -1.0 + 2.0 * i as f64 / nu as f64 + 1.2 * z / h;
            obj += &format!("v {:.6} {:.6} {:.6}\n", r * phi.cos(), r * phi.sin(), z);
        }
    }
    for j in 0..nv {
        for i in 0..nu {
            let a = j * (nu + 1) + i + 1;
            let (b, c, d) = (a + 1, a + nu + 2, a + nu + 1);
            obj += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
        }
    }
    obj
}

/// The twisted tower with the default D-strip job: no ruling flips at a strip's ends (the
/// developability at the first and last rulings of every strip in `model.obj` within the
/// strip tolerance, as inside), and the strips reach the facade's boundary (coverage
/// re-measured from `model.obj` against `surface.obj`). Per-strip developability along `u` is
/// printed. Open: the solve slides the curves' ends along the sections, so the strips draw
/// back from the helical side edges (85.6 % coverage) and the end rulings turn until they fold
/// (174° at u = 0.953); holding the ends keeps the coverage (97.8 % to 99.4 %) but then the
/// end rulings, fixed on the boundary off the conjugate direction, fold instead.
#[test]
#[ignore = "open: strip ends on an oblique boundary fold or draw back (docs/dstrip.md)"]
fn twisted_tower_strips_reach_the_boundary_without_a_ruling_flip() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tower.obj"), twisted_tower_obj()).unwrap();
    let job = dir.path().join("tower.toml");
    std::fs::write(
        &job,
        "name = \"tower\"\n[surface]\nmesh = \"tower.obj\"\nunit = \"m\"\n[model]\nkind = \"dstrip\"\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run_job(dir.path(), &job, &out);
    assert!(code(&o) <= 1, "{}", text(&o));
    let obj = std::fs::read_to_string(out.join("model.obj")).unwrap();
    let model = read_obj(&out.join("model.obj"));
    let counts = obj_group_face_counts(&obj);
    let first: Vec<usize> = counts
        .iter()
        .scan(0, |s, &n| {
            let f = *s;
            *s += n;
            Some(f)
        })
        .collect();
    let per = ruling_developability_per_strip(&model, &counts, &first);
    let tol = 0.01;
    let mut flips = Vec::new();
    for (k, d) in per.iter().enumerate() {
        let m = d.len() - 1;
        let along: Vec<String> = (0..=8).map(|q| format!("{:.3}", d[q * m / 8])).collect();
        let inner = d[1..m].iter().fold(0.0f64, |w, &x| w.max(x));
        eprintln!(
            "S-{k}: ends {:.3}° {:.3}°, interior max {inner:.3}°, along u: {}",
            d[0],
            d[m],
            along.join(" ")
        );
        if d[0].max(d[m]) > tol {
            flips.push(format!("S-{k} ({:.3}°, {:.3}°)", d[0], d[m]));
        }
    }
    let coverage = model.area() / read_obj(&out.join("surface.obj")).area();
    eprintln!("coverage re-measured {:.2} %", 100.0 * coverage);
    assert!(
        flips.is_empty(),
        "developability at strip ends: {}",
        flips.join(", ")
    );
    assert!(coverage >= 0.995, "the strips cover {coverage}");
}
