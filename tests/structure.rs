//! Conical meshes, offsets, node axes and beams, re-measured from the written files:
//! `model.obj`, `offset.obj`, `nodes.csv`, `beams.csv`, `beam-webs.dxf` and the NC1 files.

mod common;
use common::*;
use panelize::math::Vec3;
use panelize::mesh::PolyMesh;
use panelize::quality::{self, Stats};
use std::collections::HashMap;
use std::path::Path;

struct NodeRow {
    vertex: usize,
    position: Vec3,
    axis: Vec3,
    valence: usize,
}

struct BeamRow {
    id: String,
    start: String,
    end: String,
    length: f64,
    cut_length: f64,
    start_angle: f64,
    end_angle: f64,
    twist: f64,
}

fn records(path: &Path) -> Vec<csv::StringRecord> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.records().map(|x| x.unwrap()).collect()
}

fn read_nodes(path: &Path) -> HashMap<String, NodeRow> {
    let f = |r: &csv::StringRecord, i: usize| r[i].parse::<f64>().unwrap();
    records(path)
        .iter()
        .map(|r| {
            (
                r[0].to_string(),
                NodeRow {
                    vertex: r[1].parse().unwrap(),
                    position: Vec3::new(f(r, 2), f(r, 3), f(r, 4)),
                    axis: Vec3::new(f(r, 5), f(r, 6), f(r, 7)),
                    valence: r[8].parse().unwrap(),
                },
            )
        })
        .collect()
}

fn read_beams(path: &Path) -> Vec<BeamRow> {
    let f = |r: &csv::StringRecord, i: usize| r[i].parse::<f64>().unwrap();
    records(path)
        .iter()
        .map(|r| BeamRow {
            id: r[0].to_string(),
            start: r[1].to_string(),
            end: r[2].to_string(),
            length: f(r, 3),
            cut_length: f(r, 4),
            start_angle: f(r, 6),
            end_angle: f(r, 7),
            twist: f(r, 10),
        })
        .collect()
}

fn run_sample(name: &str, dir: &Path) -> std::path::PathBuf {
    let job = root().join(format!("samples/{name}.toml"));
    let out = dir.join(name);
    let o = run_job(dir, &job, &out);
    assert_eq!(code(&o), 0, "{name}: {}", text(&o));
    out
}

/// Every beams.csv row agrees with nodes.csv and model.obj: lengths within 1e-6 relative,
/// angles and twist within 1e-4°. Returns the recomputed twists (degrees) of the beams
/// between interior nodes and of those touching the boundary.
fn check_beams_against_geometry(out: &Path, model: &PolyMesh) -> (Vec<f64>, Vec<f64>) {
    let nodes = read_nodes(&out.join("nodes.csv"));
    let beams = read_beams(&out.join("beams.csv"));
    assert_eq!(nodes.len(), model.vertices.len());
    assert_eq!(beams.len(), model.edges().len());
    let boundary = model.boundary_vertices();
    let scale = model.bbox().diagonal();
    let mut valence = vec![0usize; model.vertices.len()];
    for (i, j) in model.edges() {
        valence[i] += 1;
        valence[j] += 1;
    }
    for n in nodes.values() {
        assert!((n.position - model.vertices[n.vertex]).norm() <= 1e-6 * scale);
        assert!((n.axis.norm() - 1.0).abs() < 1e-9);
        assert_eq!(n.valence, valence[n.vertex]);
    }
    let (mut inner, mut outer) = (Vec::new(), Vec::new());
    for b in &beams {
        let (s, e) = (&nodes[&b.start], &nodes[&b.end]);
        let length = (e.position - s.position).norm();
        assert!(
            (b.length - length).abs() <= 1e-6 * length,
            "{}: length {} vs {}",
            b.id,
            b.length,
            length
        );
        assert!(b.cut_length > 0.0 && b.cut_length.is_finite(), "{}", b.id);
        let a0 = quality::node_axis_angle(&s.position, &e.position, &s.axis).to_degrees();
        let a1 = quality::node_axis_angle(&e.position, &s.position, &e.axis).to_degrees();
        assert!((b.start_angle - a0).abs() < 1e-4, "{}: {a0}", b.id);
        assert!((b.end_angle - a1).abs() < 1e-4, "{}: {a1}", b.id);
        let twist = quality::beam_twist(&s.position, &e.position, &s.axis, &e.axis).to_degrees();
        assert!((b.twist - twist).abs() < 1e-4, "{}: twist {twist}", b.id);
        if boundary[s.vertex] || boundary[e.vertex] {
            outer.push(twist);
        } else {
            inner.push(twist);
        }
    }
    (inner, outer)
}

#[test]
fn conical_roof_has_exact_offsets_and_torsion_free_beams() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_sample("conical-roof", dir.path());
    let report = read_report(&out);
    assert_eq!(report["ok"], true);
    let model = read_obj(&out.join("model.obj"));
    let offset = read_obj(&out.join("offset.obj"));
    assert_eq!(offset.faces, model.faces);

    let planarity = Stats::of(&quality::planarity(&model));
    assert!(planarity.max <= 1e-5, "planarity {:e}", planarity.max);
    let conical: Vec<f64> = quality::conical_defects(&model)
        .iter()
        .map(|d| d.1)
        .collect();
    assert!(conical.len() > 100);
    let conical = Stats::of(&conical);
    assert!(conical.max <= 1e-6, "conical defect {:e}", conical.max);

    let d = 150.0;
    let errors = quality::offset_errors(&model, &offset, d);
    let dist = errors.iter().map(|e| e.0).fold(0.0, f64::max);
    let angle = errors.iter().map(|e| e.1).fold(0.0, f64::max);
    assert!(dist <= 1e-6, "offset error {dist:e}");
    assert!(angle <= 1e-6, "offset normal angle {angle:e} rad");

    let (inner, outer) = check_beams_against_geometry(&out, &model);
    let inner_max = inner.iter().copied().fold(0.0, f64::max);
    let outer_max = outer.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "conical roof: planarity {:.2e}, conical {:.2e} rad, offset {dist:.2e} / {angle:.2e} rad, twist interior {inner_max:.2e}° boundary {outer_max:.2e}°",
        planarity.max, conical.max
    );
    assert!(inner_max <= 1e-3, "interior beam twist {inner_max}°");
    assert!(
        (report["figures"]["beam_twist_boundary_deg"]["max"]
            .as_f64()
            .unwrap()
            - outer_max)
            .abs()
            < 1e-4
    );

    // Web plates: one per beam, a clean DXF, and planar (the layout is torsion-free).
    if let Some((errors, fixes, log)) = ezdxf_audit(&out.join("beam-webs.dxf")) {
        assert_eq!((errors, fixes), (0, 0), "{log}");
    }
    let cut: Vec<_> = read_dxf_polylines(&out.join("beam-webs.dxf"))
        .into_iter()
        .filter(|p| p.layer == "CUT")
        .collect();
    assert_eq!(cut.len(), model.edges().len());
    let web = report["figures"]["web_planarity"]["max"].as_f64().unwrap();
    assert!(web <= 1e-6, "web planarity {web:e}");

    // One NC1 file per beam, each a header block that ends the file.
    let nc1: Vec<_> = std::fs::read_dir(out.join("nc1")).unwrap().collect();
    assert_eq!(nc1.len(), model.edges().len());
    let first = std::fs::read_to_string(out.join("nc1/B-0.nc1")).unwrap();
    assert!(first.starts_with("ST"));
    assert!(first.trim_end().ends_with("EN"));

    // Curvature from the offset pair is in the report and previewed.
    assert!(report["figures"]["mean_curvature_per_mm"].is_object());
    assert!(out.join("previews/mean-curvature.png").is_file());
}

#[test]
fn gridshell_axes_halve_the_twist_of_vertex_normals() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_sample("gridshell", dir.path());
    let model = read_obj(&out.join("model.obj"));
    assert!(model.faces.iter().all(|f| f.len() == 3));
    let (inner, outer) = check_beams_against_geometry(&out, &model);
    let optimised = inner.iter().chain(&outer).copied().fold(0.0, f64::max);
    // The naive axes, recomputed from the written model.
    let normals = panelize::fabricate::axes::area_weighted_normals(&model);
    let naive = model
        .edges()
        .iter()
        .map(|&(i, j)| {
            quality::beam_twist(
                &model.vertices[i],
                &model.vertices[j],
                &normals[i],
                &normals[j],
            )
            .to_degrees()
        })
        .fold(0.0, f64::max);
    eprintln!("gridshell: max twist {naive:.3}° with vertex normals, {optimised:.3}° optimised");
    assert!(optimised <= 0.5 * naive, "{optimised} vs {naive}");
    let report = read_report(&out);
    let f = &report["figures"];
    let reported_naive = f["beam_twist_naive_deg"]["max"]
        .as_f64()
        .unwrap()
        .max(f["beam_twist_boundary_naive_deg"]["max"].as_f64().unwrap());
    assert!((reported_naive - naive).abs() < 1e-4);
    assert!(!out.join("offset.obj").exists(), "no exact offset exists");
    assert!(out.join("previews/beam-twist.png").is_file());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("beam_twist_naive_deg") && html.contains("beam_twist_deg"));
}

fn job_in(dir: &Path, body: &str) -> std::path::PathBuf {
    let p = dir.join("job.toml");
    std::fs::write(&p, body).unwrap();
    p
}

#[test]
fn conical_on_triangles_is_refused_naming_the_face() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = root().join("samples/gridshell.obj");
    let job = job_in(
        dir.path(),
        &format!(
            "[surface]\nmesh = {:?}\nunit = \"m\"\n[model]\nkind = \"conical\"\ninit = {:?}\n",
            mesh, mesh
        ),
    );
    let o = panelize(dir.path(), &["run", job.to_str().unwrap(), "--out", "out"]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("gridshell.obj") && t.contains("face"), "{t}");
    assert!(!dir.path().join("out").exists());
}

#[test]
fn an_offset_that_folds_panels_is_reported_not_written() {
    let dir = tempfile::tempdir().unwrap();
    let body = std::fs::read_to_string(root().join("samples/conical-roof.toml"))
        .unwrap()
        .replace("offset = 150.0", "offset = -40000.0")
        .replace("[nc1]\norder = \"ROOF-1\"\nphase = \"1\"\n", "");
    let job = job_in(dir.path(), &body);
    let o = panelize(dir.path(), &["run", job.to_str().unwrap(), "--out", "out"]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("offset") && t.contains("P-"), "{t}");
    assert!(!dir.path().join("out").exists());
}
