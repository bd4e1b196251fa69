//! Conical meshes, offsets, node axes and beams, re-measured from the written files:
//! `model.obj`, `offset.obj`, `nodes.csv`, `beams.csv`, the web plate sheets and the NC1 files.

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
    /// Every column by name, as written.
    cells: HashMap<String, String>,
}

impl BeamRow {
    fn num(&self, column: &str) -> f64 {
        self.cells[column]
            .parse()
            .unwrap_or_else(|_| panic!("{}: {column} = {:?}", self.id, self.cells[column]))
    }
}

fn records(path: &Path) -> Vec<csv::StringRecord> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.records().map(|x| x.unwrap()).collect()
}

/// A CSV file as rows of `column → cell`.
fn table(path: &Path) -> Vec<HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    r.records()
        .map(|x| {
            let rec = x.unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(str::to_string))
                .collect()
        })
        .collect()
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
    table(path)
        .into_iter()
        .map(|cells| {
            let f = |c: &str| cells[c].parse::<f64>().unwrap();
            BeamRow {
                id: cells["id"].clone(),
                start: cells["node_start"].clone(),
                end: cells["node_end"].clone(),
                length: f("length_mm"),
                cut_length: f("cut_length_mm"),
                start_angle: f("start_axis_angle_deg"),
                end_angle: f("end_axis_angle_deg"),
                twist: f("twist_deg"),
                cells,
            }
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

/// Every beams.csv row agrees with nodes.csv and model.obj. The files are written at the shop
/// precision (0.01 mm, 0.001°, unit vectors to 1e-6), so lengths recomputed from the node rows
/// agree within 0.02 mm and angles within 0.003° (half a step of each, carried through). Returns the recomputed twists (degrees) of the beams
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
        assert!((n.axis.norm() - 1.0).abs() < 2e-6);
        assert_eq!(n.valence, valence[n.vertex]);
    }
    let (mut inner, mut outer) = (Vec::new(), Vec::new());
    for b in &beams {
        let (s, e) = (&nodes[&b.start], &nodes[&b.end]);
        let length = (e.position - s.position).norm();
        assert!(
            (b.length - length).abs() <= 0.02,
            "{}: length {} vs {}",
            b.id,
            b.length,
            length
        );
        assert!(b.cut_length > 0.0 && b.cut_length.is_finite(), "{}", b.id);
        let a0 = quality::node_axis_angle(&s.position, &e.position, &s.axis).to_degrees();
        let a1 = quality::node_axis_angle(&e.position, &s.position, &e.axis).to_degrees();
        assert!((b.start_angle - a0).abs() < 3e-3, "{}: {a0}", b.id);
        assert!((b.end_angle - a1).abs() < 3e-3, "{}: {a1}", b.id);
        let twist = quality::beam_twist(&s.position, &e.position, &s.axis, &e.axis).to_degrees();
        assert!((b.twist - twist).abs() < 3e-3, "{}: twist {twist}", b.id);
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

    // Trimmed to the boundary: the panels cover the roof (re-measured against surface.obj),
    // some are cut (n_vertices in panels.csv, the model's own faces), and every cut panel
    // keeps the exact offset above.
    let surface = read_obj(&out.join("surface.obj"));
    let coverage = model.area() / surface.area();
    assert!(coverage >= 0.995, "coverage {coverage}");
    assert!(report["trim"]["cut"].as_u64().unwrap() > 0);
    assert_eq!(report["trim"]["fill_triangles"].as_u64(), Some(0));
    let rows = table(&out.join("panels.csv"));
    assert_eq!(rows.len(), model.faces.len());
    for row in &rows {
        let face: usize = row["face"].parse().unwrap();
        let n: usize = row["n_vertices"].parse().unwrap();
        assert_eq!(n, model.faces[face].len(), "{}", row["id"]);
    }

    let (inner, outer) = check_beams_against_geometry(&out, &model);
    let inner_max = inner.iter().copied().fold(0.0, f64::max);
    let outer_max = outer.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "conical roof: coverage {coverage:.4}, planarity {:.2e}, conical {:.2e} rad, offset {dist:.2e} / {angle:.2e} rad, twist interior {inner_max:.2e}° boundary {outer_max:.2e}°",
        planarity.max, conical.max
    );
    assert!(inner_max <= 1e-3, "interior beam twist {inner_max}°");
    // The boundary beams along the trimmed edges are torsion-free too: their node axes in the
    // bisector planes of the cut edges' two panels are chosen for it (fabricate::axes).
    assert!(!outer.is_empty());
    assert!(outer_max <= 1e-3, "boundary beam twist {outer_max}°");
    assert!(
        (report["figures"]["beam_twist_boundary_deg"]["max"]
            .as_f64()
            .unwrap()
            - outer_max)
            .abs()
            < 1e-4
    );

    // Web plates: one per beam, a clean DXF, and planar (the layout is torsion-free).
    let webs = sheet_files(&out, "web-");
    assert!(!webs.is_empty(), "no sheets/web-sheet-<n>.dxf");
    for f in &webs {
        if let Some((errors, fixes, log)) = ezdxf_audit(f) {
            assert_eq!((errors, fixes), (0, 0), "{}: {log}", f.display());
        }
    }
    let cut: Vec<_> = webs
        .iter()
        .flat_map(|f| read_dxf_polylines(f))
        .filter(|p| p.layer == "CUT")
        .collect();
    assert_eq!(cut.len(), model.edges().len());
    // Every engraved web ID inside its plate, the clearance from its cut lines.
    let clearance = panelize::fabricate::FabricationSettings::default().engrave_clearance;
    let engraved: usize = webs
        .iter()
        .map(|f| assert_engraving_clearance(f, clearance, "webs").0)
        .sum();
    assert!(engraved > 0);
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

/// An offset past the distance where node axes meet folds panels of the offset layer: an
/// outcome of the design, so exit 1 with every output written and marked not for fabrication,
/// the layer as the axes give it, web plates that cross themselves drawn in convex order, and
/// a `MISSED offset_panels_folded` line naming the panels and a `model.offset` that folds none;
/// with that value no panel folds and no web plate crosses itself.
#[test]
fn an_offset_that_folds_panels_is_exit_1_naming_the_panels_and_an_offset_that_works() {
    let dir = tempfile::tempdir().unwrap();
    let job_with = |offset: &str| {
        let body = std::fs::read_to_string(root().join("samples/conical-roof.toml"))
            .unwrap()
            .replace("offset = 150.0", &format!("offset = {offset}"))
            .replace("[nc1]\norder = \"ROOF-1\"\nphase = \"1\"\n", "");
        assert!(body.contains(&format!("offset = {offset}")));
        job_in(dir.path(), &body)
    };
    let job = job_with("-70000.0");
    let o = panelize(dir.path(), &["run", job.to_str().unwrap(), "--out", "out"]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let out = dir.path().join("out");
    for f in [
        "model.obj",
        "offset.obj",
        "sheets/web-sheet-1.dxf",
        "sheets/sheet-1.dxf",
        "report.json",
    ] {
        assert!(out.join(f).is_file(), "{f} not written");
    }
    let report = read_report(&out);
    assert_eq!(report["for_fabrication"], false);
    let m = report["misses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["figure"] == "offset_panels_folded")
        .unwrap_or_else(|| panic!("no offset_panels_folded miss: {}", text(&o)));
    let detail = m["detail"].as_str().unwrap();
    assert!(
        detail.contains("P-") && detail.contains("model.offset"),
        "{detail}"
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with("MISSED offset_panels_folded") && l.contains(detail)),
        "{stdout}"
    );
    // The layer written is the offset the axes give, with as many faces as the net.
    let base = read_obj(&out.join("model.obj"));
    let offset = read_obj(&out.join("offset.obj"));
    assert_eq!(offset.faces.len(), base.faces.len());
    let folded = m["value"].as_f64().unwrap() as usize;
    assert!(folded >= 1 && folded <= base.faces.len(), "{detail}");
    // The value given folds none.
    let at = detail.find("give model.offset =").unwrap() + "give model.offset =".len();
    let value: String = detail[at..]
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-')
        .collect();
    let works: f64 = value.parse().unwrap();
    assert!(works < 0.0 && works > -70000.0, "{detail}");
    let job = job_with(&format!("{works:.1}"));
    let o = panelize(dir.path(), &["run", job.to_str().unwrap(), "--out", "out2"]);
    assert!(code(&o) <= 1, "{}", text(&o));
    let report = read_report(&dir.path().join("out2"));
    assert!(
        !report["misses"]
            .as_array()
            .unwrap()
            .iter()
            .any(|m| m["figure"] == "offset_panels_folded" || m["figure"] == "web_plates_crossed"),
        "{}",
        text(&o)
    );
}

/// A DSTV NC1 file as the standard lays it out: `ST`, the 24 header fields one per line, then
/// blocks (two-letter name on its own line, data lines), the file closed by `EN`. Every data
/// line starts with two spaces; comment lines start with `**`. This reader is strict: a data
/// line without its two spaces, a missing field or anything after `EN` is an error.
struct Dstv {
    /// Header fields 1–24, the two leading spaces removed and the rest trimmed.
    header: Vec<String>,
    /// Data lines of each block after the header, by block name, the two spaces removed.
    blocks: Vec<(String, Vec<String>)>,
}

/// Header fields of the `ST` block in the order of the DSTV standard description.
const DSTV_FIELDS: [&str; 24] = [
    "order",
    "drawing",
    "phase",
    "piece",
    "steel quality",
    "quantity",
    "profile",
    "profile code",
    "length",
    "profile height",
    "flange width",
    "flange thickness",
    "web thickness",
    "radius",
    "weight per metre",
    "painting surface per metre",
    "web start cut",
    "web end cut",
    "flange start cut",
    "flange end cut",
    "text 1",
    "text 2",
    "text 3",
    "text 4",
];

fn read_dstv(text: &str) -> Result<Dstv, String> {
    let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with("**")).collect();
    if lines.first() != Some(&"ST") {
        return Err(format!("first line {:?}, not ST", lines.first()));
    }
    let data = |k: usize, what: &str| -> Result<String, String> {
        let l = lines
            .get(k)
            .ok_or(format!("file ends before {what} (line {k})"))?;
        let rest = l
            .strip_prefix("  ")
            .ok_or(format!("{what}: {l:?} does not start with two spaces"))?;
        Ok(rest.trim().to_string())
    };
    let mut header = Vec::new();
    for (k, what) in DSTV_FIELDS.iter().enumerate() {
        header.push(data(1 + k, what)?);
    }
    let mut blocks: Vec<(String, Vec<String>)> = Vec::new();
    let mut k = 1 + DSTV_FIELDS.len();
    loop {
        let name = *lines.get(k).ok_or("no EN at the end")?;
        k += 1;
        if name == "EN" {
            break;
        }
        if name.len() != 2 || !name.chars().all(|c| c.is_ascii_uppercase()) {
            return Err(format!("line {k}: {name:?} is not a block name"));
        }
        let mut rows = Vec::new();
        while let Some(l) = lines.get(k).filter(|l| l.starts_with("  ")) {
            rows.push(l[2..].to_string());
            k += 1;
        }
        blocks.push((name.to_string(), rows));
    }
    if k != lines.len() {
        return Err(format!("{} lines after EN", lines.len() - k));
    }
    Ok(Dstv { header, blocks })
}

/// `RHS <h>x<w>x<t>` → (h, w, t).
fn parse_profile(p: &str) -> (f64, f64, f64) {
    let dims: Vec<f64> = p
        .strip_prefix("RHS ")
        .unwrap_or_else(|| panic!("profile {p:?}"))
        .split('x')
        .map(|d| d.parse().unwrap())
        .collect();
    (dims[0], dims[1], dims[2])
}

/// Steel area (mm²) of a rectangular hollow section with outer corner radius `r`.
fn rhs_area(h: f64, w: f64, t: f64, r: f64) -> f64 {
    let ri = (r - t).max(0.0);
    let corners = 4.0 - std::f64::consts::PI;
    h * w - corners * r * r - ((h - 2.0 * t) * (w - 2.0 * t) - corners * ri * ri)
}

/// The steel files of a run with beams, checked against each other and the design of
/// `docs/beams.md`: groups, weights and tonnage; with `nc1`, every NC1 file read back.
/// `centre` is the section centre's offset from the edge line along the height, in units of h
/// (0.5 on the axis side, 0 centred); `radius` the outer corner radius.
fn check_steel_files(out: &Path, centre: f64, radius: f64, nc1: Option<(&str, &str)>) {
    let beams = read_beams(&out.join("beams.csv"));
    let groups = table(&out.join("beam_groups.csv"));
    // Quantities add up to the beam count, and every beam is in the group that names it.
    let quantity: usize = groups
        .iter()
        .map(|g| g["quantity"].parse::<usize>().unwrap())
        .sum();
    assert_eq!(quantity, beams.len(), "beam_groups.csv quantities");
    let by_id: HashMap<&str, &BeamRow> = beams.iter().map(|b| (b.id.as_str(), b)).collect();
    for g in &groups {
        let ids: Vec<&str> = g["beams"].split(' ').collect();
        assert_eq!(ids.len(), g["quantity"].parse::<usize>().unwrap());
        for id in ids {
            let b = by_id[id];
            assert_eq!(b.cells["group"], g["group"], "{id}");
            assert_eq!(b.cells["nc1_length_mm"], g["nc1_length_mm"], "{id}");
        }
    }
    // Weight per piece: profile × centre-line length × 7850 kg/m³, within 0.1 %.
    let mut worst: f64 = 0.0;
    let mut sum = 0.0;
    for b in &beams {
        let (h, w, t) = parse_profile(&b.cells["profile"]);
        let tan = |c: &str| b.num(c).to_radians().tan();
        let centreline = b.length
            - b.num("start_setback_mm")
            - b.num("end_setback_mm")
            - centre * h * (tan("start_miter_deg") + tan("end_miter_deg"));
        let kg = rhs_area(h, w, t, radius) * 1e-6 * 7850.0 * centreline * 1e-3;
        let rel = (b.num("weight_kg") - kg).abs() / kg;
        worst = worst.max(rel);
        sum += b.num("weight_kg");
        // The NC1 length is the stock length: never shorter than the cut length.
        assert!(b.num("nc1_length_mm") >= b.cut_length, "{}", b.id);
        // The orientation vector is a unit vector across the beam.
        let up = Vec3::new(b.num("up_x"), b.num("up_y"), b.num("up_z"));
        assert!((up.norm() - 1.0).abs() < 2e-6, "{}", b.id);
    }
    eprintln!(
        "{}: {} beams in {} groups, weights within {:.2e} of profile × length",
        out.display(),
        beams.len(),
        groups.len(),
        worst
    );
    assert!(worst <= 1e-3, "weight off by {worst:e}");
    let tonnage = table(&out.join("tonnage.csv"));
    let row = |item: &str| tonnage.iter().find(|r| r["item"] == item).cloned();
    let kg = |r: &HashMap<String, String>| r["weight_kg"].parse::<f64>().unwrap();
    let beams_row = row("beams").unwrap();
    assert!((kg(&beams_row) - sum).abs() <= 0.0005 * beams.len() as f64 + 0.001);
    let webs = row("web plates").map(|r| kg(&r)).unwrap_or(0.0);
    assert!((kg(&row("total").unwrap()) - kg(&beams_row) - webs).abs() <= 0.0011);

    let Some((order, phase)) = nc1 else { return };
    let mut files = 0;
    for entry in std::fs::read_dir(out.join("nc1")).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let d = read_dstv(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let id = path.file_stem().unwrap().to_str().unwrap();
        let b = by_id[id];
        let f = &d.header;
        let n = |k: usize| -> f64 {
            f[k - 1]
                .parse()
                .unwrap_or_else(|_| panic!("{id}: field {k} {:?}", f[k - 1]))
        };
        assert_eq!(&f[..3], [order, id, phase], "{id}: fields 1-3");
        assert_eq!(f[3], id, "{id}: piece");
        assert_eq!(f[4], b.cells["steel_grade"]);
        assert_eq!(f[5], "1", "{id}: quantity");
        assert_eq!(f[6], b.cells["profile"].replace(' ', ""));
        assert_eq!(f[7], "M");
        assert!(
            (n(9) - b.num("nc1_length_mm")).abs() <= 0.0051,
            "{id}: length"
        );
        let (h, w, t) = parse_profile(&b.cells["profile"]);
        assert_eq!([n(10), n(11), n(12), n(13), n(14)], [h, w, t, t, radius]);
        let per_m = rhs_area(h, w, t, radius) * 1e-6 * 7850.0;
        assert!((n(15) - per_m).abs() <= 0.0005, "{id}: weight per metre");
        let paint = (2.0 * (h + w) - (8.0 - 2.0 * std::f64::consts::PI) * radius) * 1e-3;
        assert!((n(16) - paint).abs() <= 0.0005, "{id}: painting surface");
        assert!((n(17) - b.num("start_miter_deg")).abs() <= 0.0011, "{id}");
        assert!((n(18) - b.num("end_miter_deg")).abs() <= 0.0011, "{id}");
        assert_eq!((n(19), n(20)), (0.0, 0.0));
        assert_eq!(f[20], format!("{}/{}", b.start, b.end));
        assert_eq!(&f[21..], ["", "", ""], "{id}: empty text fields");
        // The SI block marks the piece ID on the web, on the part.
        let (name, rows) = &d.blocks[0];
        assert_eq!((name.as_str(), rows.len(), d.blocks.len()), ("SI", 1, 1));
        let cells: Vec<&str> = rows[0].split_whitespace().collect();
        assert_eq!(cells[0], "v", "{id}: marked on the web");
        let (x, y): (f64, f64) = (cells[1].parse().unwrap(), cells[2].parse().unwrap());
        assert!(
            x > 0.0 && x < n(9) && y > 0.0 && y < h,
            "{id}: mark at {x}, {y}"
        );
        assert_eq!(cells.len(), 6, "{id}: SI cells {cells:?}");
        assert!(cells[4].parse::<f64>().unwrap() <= h / 3.0);
        assert_eq!(cells[5], id);
        files += 1;
    }
    assert_eq!(files, beams.len(), "one NC1 file per beam");
}

#[test]
fn steel_schedules_and_nc1_files_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_sample("conical-roof", dir.path());
    // Axis-side sections (centre at h/2), EN 10219 corner radius 2t = 10 mm.
    check_steel_files(&out, 0.5, 10.0, Some(("ROOF-1", "1")));
    // Web plates: between the two setbacks, on their own steel stock.
    let beams = read_beams(&out.join("beams.csv"));
    // Each sheet file at the origin: labels and outlines matched within their file.
    let files: Vec<_> = sheet_files(&out, "web-")
        .iter()
        .map(|f| {
            let cuts: Vec<_> = read_dxf_polylines(f)
                .into_iter()
                .filter(|p| p.layer == "CUT")
                .collect();
            (read_dxf_texts(f, "LABEL"), cuts)
        })
        .collect();
    let mut worst: f64 = 0.0;
    for b in &beams {
        let (labels, cuts) = files
            .iter()
            .find(|(l, _)| l.iter().any(|(t, _)| *t == b.id))
            .unwrap_or_else(|| panic!("{}: no web label", b.id));
        let (_, at) = labels.iter().find(|(t, _)| *t == b.id).unwrap();
        let web = cuts
            .iter()
            .find(|c| point_in_polygon(at, &c.points))
            .unwrap_or_else(|| panic!("{}: no web outline around its label", b.id));
        let base = b.length - b.num("start_setback_mm") - b.num("end_setback_mm");
        let longest = outline_edge_lengths(&web.points)
            .into_iter()
            .fold(0.0, f64::max);
        // The base edge runs between the setbacks; the offset edge differs by the miters.
        let edges = outline_edge_lengths(&web.points);
        let closest = edges
            .iter()
            .map(|e| (e - base).abs())
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(closest);
        // On a short beam (a trimmed edge piece) the longest edge is an end edge, from the
        // base layer to the offset at 150 mm.
        assert!(
            longest < b.length - 20.0 || longest < 1.05 * 150.0,
            "{}: web {longest} of {}",
            b.id,
            b.length
        );
    }
    eprintln!("web plates: base edge within {worst:.4} mm of length minus setbacks");
    assert!(worst <= 0.02);
    let report = read_report(&out);
    let plates = &report["structure"]["web_plates"];
    assert_eq!(plates["thickness_mm"], 10.0);
    assert_eq!(plates["material"], "S355");
    let sheets: Vec<_> = sheet_files(&out, "web-")
        .iter()
        .flat_map(|f| read_dxf_polylines(f))
        .filter(|p| p.layer == "SHEET" && p.closed && p.points.len() == 4)
        .collect();
    assert!(!sheets.is_empty());
    for s in &sheets {
        let e = outline_edge_lengths(&s.points);
        let (a, b) = (e[0].max(e[1]), e[0].min(e[1]));
        assert!(
            (a - 6000.0).abs() < 1e-6 && (b - 2000.0).abs() < 1e-6,
            "{e:?}"
        );
    }
}

#[test]
fn gridshell_twist_and_axes_are_checked_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_sample("gridshell", dir.path());
    check_steel_files(&out, 0.0, 10.0, None);
    let report = read_report(&out);
    let t = &report["tolerances"];
    assert_eq!(t["beam_twist_deg"], 2.0);
    assert_eq!(t["node_axis_normal_angle_deg"], 15.0);
    let f = &report["figures"];
    let twist = f["beam_twist_deg"]["max"].as_f64().unwrap();
    let tilt = f["node_axis_normal_angle_deg"]["max"].as_f64().unwrap();
    eprintln!("gridshell: twist {twist:.3}°, axes up to {tilt:.3}° from the normals");
    assert!(twist <= 2.0 && tilt <= 15.0);
    // The axes' tilt re-measured from nodes.csv and model.obj.
    let model = read_obj(&out.join("model.obj"));
    let normals = panelize::fabricate::axes::area_weighted_normals(&model);
    let nodes = read_nodes(&out.join("nodes.csv"));
    let measured = nodes
        .values()
        .map(|n| n.axis.angle(&normals[n.vertex]).to_degrees())
        .fold(0.0, f64::max);
    assert!((measured - tilt).abs() < 1e-3, "{measured} vs {tilt}");
    // Figures without a tolerance are named as unchecked, in the JSON and the HTML.
    let unchecked: Vec<&str> = report["unchecked"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(
        unchecked.contains(&"beam_twist_boundary_deg"),
        "{unchecked:?}"
    );
    assert!(!unchecked.contains(&"beam_twist_deg"));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Unchecked (no tolerance"));
    // With the default normal weight the axes twist the beams past the default: a miss.
    let body = std::fs::read_to_string(root().join("samples/gridshell.toml"))
        .unwrap()
        .replace("normal_weight = 0.32", "normal_weight = 0.5")
        .replace(
            "mesh = \"gridshell.obj\"",
            &format!("mesh = {:?}", root().join("samples/gridshell.obj")),
        );
    let job = job_in(dir.path(), &body);
    let o = panelize(
        dir.path(),
        &["run", job.to_str().unwrap(), "--out", "loose"],
    );
    assert_eq!(code(&o), 1, "{}", text(&o));
    assert!(
        text(&o).contains("MISSED max beam_twist_deg = 2.343°"),
        "{}",
        text(&o)
    );
}

#[test]
fn identical_beams_share_one_nc1_file_with_their_quantity() {
    // A surface of revolution on its parameter grid: every ring repeats one beam all round.
    let dir = tempfile::tempdir().unwrap();
    let job = job_in(
        dir.path(),
        "[surface]\nbuiltin = \"revolution\"\n[model]\nlayout = \"parameter\"\nlevels = 1\n\
         [beams]\nh = 120.0\nw = 60.0\n[nc1]\norder = \"R\"\ngrouping = \"group\"\n",
    );
    let out = dir.path().join("out");
    let o = run_job(dir.path(), &job, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    check_steel_files(&out, 0.5, 10.0, None);
    let beams = read_beams(&out.join("beams.csv"));
    let groups = table(&out.join("beam_groups.csv"));
    assert!(groups.len() * 4 < beams.len(), "{} groups", groups.len());
    let by_id: HashMap<&str, &BeamRow> = beams.iter().map(|b| (b.id.as_str(), b)).collect();
    let mut quantity = 0;
    for g in &groups {
        let mark = &g["group"];
        let text = std::fs::read_to_string(out.join(format!("nc1/{mark}.nc1"))).unwrap();
        let d = read_dstv(&text).unwrap_or_else(|e| panic!("{mark}: {e}"));
        let f = &d.header;
        assert_eq!((f[0].as_str(), f[3].as_str()), ("R", mark.as_str()));
        assert_eq!(f[5], g["quantity"], "{mark}: quantity field");
        quantity += f[5].parse::<usize>().unwrap();
        assert_eq!(
            f[8].parse::<f64>().unwrap(),
            g["nc1_length_mm"].parse::<f64>().unwrap()
        );
        assert!(
            d.blocks[0].1[0].ends_with(&format!(" {mark}")),
            "{mark}: SI mark"
        );
        // Every beam of the group is the same part, turned round where its row says so.
        let model = by_id[g["beams"].split(' ').next().unwrap()];
        let ends = |b: &BeamRow| {
            let m = [b.num("start_miter_deg"), b.num("end_miter_deg")];
            if b.cells["group_start_node"] == b.start {
                m
            } else {
                assert_eq!(b.cells["group_start_node"], b.end);
                [m[1], m[0]]
            }
        };
        for id in g["beams"].split(' ') {
            let b = by_id[id];
            assert_eq!(ends(b), ends(model), "{id} in {mark}");
            assert_eq!(b.cut_length, model.cut_length, "{id} in {mark}");
        }
    }
    assert_eq!(quantity, beams.len());
    let files = std::fs::read_dir(out.join("nc1")).unwrap().count();
    eprintln!(
        "revolution grid: {} beams, {} groups, {files} NC1 files",
        beams.len(),
        groups.len()
    );
    assert_eq!(files, groups.len());
}
