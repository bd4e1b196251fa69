//! Beam ends clear of each other at every node, re-measured from the written files alone:
//! node centres and axes from `nodes.csv`, beam ends and setbacks from `beams.csv`, the
//! section from the job. The measure here is independent of the library's: the part of each
//! beam's surface that lies inside another beam at the same node, by clipping polygons.

mod common;
use common::*;
use panelize::fabricate::SectionSide;
use panelize::math::Vec3;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// A point counts as inside another beam only this deep (mm): touching faces are not a clash,
/// and the files give node centres to 0.01 mm and axes to 1e-6, so beam ends re-made from them
/// lie up to about 0.01 mm from the ends as cut (`docs/beams.md`, Shop precision).
const DEPTH: f64 = 0.02;

/// Surface area (mm²) inside another beam above which an end clashes: rounding of the clipped
/// polygons is far below it, any real overlap of 80 mm sections far above.
const CLASH_AREA: f64 = 1e-6;

fn read_table(path: &Path) -> Vec<HashMap<String, String>> {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(path)
        .unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(str::to_string))
                .collect()
        })
        .collect()
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key}: {}", row[key]))
}

/// A beam as cut: its six faces as planar quadrilaterals.
struct Solid {
    faces: Vec<Vec<Vec3>>,
}

impl Solid {
    fn centre(&self) -> Vec3 {
        let all: Vec<&Vec3> = self.faces.iter().flatten().collect();
        all.iter().copied().sum::<Vec3>() / all.len() as f64
    }

    /// Outward planes `(point, unit normal)` of the faces.
    fn planes(&self) -> Vec<(Vec3, Vec3)> {
        let c = self.centre();
        self.faces
            .iter()
            .map(|f| {
                let p = f.iter().sum::<Vec3>() / f.len() as f64;
                let mut n = Vec3::zeros();
                for k in 0..f.len() {
                    n += f[k].cross(&f[(k + 1) % f.len()]);
                }
                let n = n.normalize();
                (p, if n.dot(&(p - c)) < 0.0 { -n } else { n })
            })
            .collect()
    }
}

fn area(poly: &[Vec3]) -> f64 {
    let mut n = Vec3::zeros();
    for k in 0..poly.len() {
        n += poly[k].cross(&poly[(k + 1) % poly.len()]);
    }
    0.5 * n.norm()
}

/// Keeps the part of a convex polygon at least `DEPTH` inside the plane.
fn clip(poly: &[Vec3], (p, n): &(Vec3, Vec3)) -> Vec<Vec3> {
    let d = |x: &Vec3| (x - p).dot(n) + DEPTH;
    let mut out = Vec::new();
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (da, db) = (d(&a), d(&b));
        if da <= 0.0 {
            out.push(a);
        }
        if (da < 0.0) != (db < 0.0) && da != db {
            out.push(a + (b - a) * (da / (da - db)));
        }
    }
    out
}

/// Surface of `a` inside `b` plus surface of `b` inside `a`, mm².
fn inside_area(a: &Solid, b: &Solid) -> f64 {
    let one_way = |x: &Solid, y: &Solid| {
        let planes = y.planes();
        x.faces
            .iter()
            .map(|f| {
                let clipped = planes
                    .iter()
                    .fold(f.clone(), |poly, plane| clip(&poly, plane));
                if clipped.len() < 3 {
                    0.0
                } else {
                    area(&clipped)
                }
            })
            .sum::<f64>()
    };
    one_way(a, b) + one_way(b, a)
}

/// A beam rebuilt from its rows: frame and miters as `docs/beams.md` defines them.
struct Beam {
    id: String,
    nodes: [String; 2],
    setbacks: [f64; 2],
    origin: Vec3,
    length: f64,
    t: Vec3,
    up: Vec3,
    n: Vec3,
    tan_miter: [f64; 2],
}

struct Layout {
    beams: Vec<Beam>,
    clearance: f64,
    /// Section height range along `up` from the edge line, and width.
    faces: (f64, f64),
    w: f64,
}

fn read_layout(job: &Path, out: &Path) -> Layout {
    let settings = panelize::job::Job::load(job).unwrap().beams.unwrap();
    let h = settings.h;
    let faces = match settings.section_side {
        SectionSide::AxisSide => (0.0, h),
        SectionSide::Opposite => (-h, 0.0),
        SectionSide::Centred => (-0.5 * h, 0.5 * h),
    };
    let nodes: HashMap<String, (Vec3, Vec3)> = read_table(&out.join("nodes.csv"))
        .iter()
        .map(|r| {
            let p = Vec3::new(num(r, "x_mm"), num(r, "y_mm"), num(r, "z_mm"));
            let a = Vec3::new(num(r, "axis_x"), num(r, "axis_y"), num(r, "axis_z"));
            (r["id"].clone(), (p, a))
        })
        .collect();
    let beams = read_table(&out.join("beams.csv"))
        .iter()
        .map(|r| {
            let (pi, ai) = nodes[&r["node_start"]];
            let (pj, aj) = nodes[&r["node_end"]];
            let length = (pj - pi).norm();
            // Written to 0.01 mm, from node centres written to 0.01 mm.
            assert!((num(r, "length_mm") - length).abs() <= 0.02);
            let t = (pj - pi) / length;
            let (ni, mut nj) = (t.cross(&ai).normalize(), t.cross(&aj).normalize());
            if ni.dot(&nj) < 0.0 {
                nj = -nj;
            }
            let n = (ni + nj).normalize();
            let up = n.cross(&t);
            let tan_miter = [ai.dot(&t) / ai.dot(&up), -aj.dot(&t) / aj.dot(&up)];
            let b = Beam {
                id: r["id"].clone(),
                nodes: [r["node_start"].clone(), r["node_end"].clone()],
                setbacks: [num(r, "start_setback_mm"), num(r, "end_setback_mm")],
                origin: pi,
                length,
                t,
                up,
                n,
                tan_miter,
            };
            // The cut length written is the longest edge between the written setbacks.
            let edge =
                |u: f64| length - b.setbacks[0] - b.setbacks[1] - u * (tan_miter[0] + tan_miter[1]);
            let cut = edge(faces.0).max(edge(faces.1));
            assert!(
                (num(r, "cut_length_mm") - cut).abs() <= 0.03,
                "{}: cut length {} vs {cut}",
                b.id,
                r["cut_length_mm"]
            );
            b
        })
        .collect();
    Layout {
        beams,
        clearance: settings.clearance,
        faces,
        w: settings.w,
    }
}

fn solid(b: &Beam, setbacks: [f64; 2], (lo, hi): (f64, f64), w: f64) -> Solid {
    // corner[u][end][v]
    let corner = |u: usize, end: usize, v: usize| {
        let h = [lo, hi][u];
        let x = if end == 0 {
            setbacks[0] + h * b.tan_miter[0]
        } else {
            b.length - setbacks[1] - h * b.tan_miter[1]
        };
        b.origin + b.t * x + b.up * h + b.n * ([-0.5, 0.5][v] * w)
    };
    let quad = |f: &dyn Fn(usize, usize) -> Vec3| vec![f(0, 0), f(1, 0), f(1, 1), f(0, 1)];
    let mut faces = Vec::new();
    for end in 0..2 {
        faces.push(quad(&|u, v| corner(u, end, v)));
    }
    for u in 0..2 {
        faces.push(quad(&|e, v| corner(u, e, v)));
    }
    for v in 0..2 {
        faces.push(quad(&|u, e| corner(u, e, v)));
    }
    Solid { faces }
}

/// Per beam end `(beam id, node id)`: the largest surface area inside another beam at that
/// node, with every setback shortened by `shorten` (0: as written).
fn clashes(l: &Layout, shorten: f64) -> BTreeMap<(String, String), f64> {
    let solids: Vec<Solid> = l
        .beams
        .iter()
        .map(|b| {
            let s = b.setbacks.map(|x| (x - shorten).max(0.0));
            solid(b, s, l.faces, l.w)
        })
        .collect();
    let mut at: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (k, b) in l.beams.iter().enumerate() {
        for node in &b.nodes {
            at.entry(node).or_default().push(k);
        }
    }
    let mut out = BTreeMap::new();
    for (node, beams) in at {
        for (x, &i) in beams.iter().enumerate() {
            for &j in &beams[x + 1..] {
                let a = inside_area(&solids[i], &solids[j]);
                for k in [i, j] {
                    let e = out
                        .entry((l.beams[k].id.clone(), node.to_string()))
                        .or_insert(0.0_f64);
                    *e = e.max(a);
                }
            }
        }
    }
    out
}

/// Runs a sample, re-measures its beam ends and returns the largest setback written.
fn sample_is_clash_free(name: &str) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let job = root().join(format!("samples/{name}.toml"));
    let out = dir.path().join(name);
    let o = run_job(dir.path(), &job, &out);
    assert_eq!(code(&o), 0, "{name}: {}", text(&o));
    let l = read_layout(&job, &out);
    let setbacks: Vec<f64> = l.beams.iter().flat_map(|b| b.setbacks).collect();
    assert!(setbacks.iter().all(|&s| s >= l.clearance));
    let max_setback = setbacks.iter().copied().fold(0.0, f64::max);

    let measured = clashes(&l, 0.0);
    assert_eq!(measured.len(), 2 * l.beams.len());
    let clashing: Vec<_> = measured.iter().filter(|(_, a)| **a > CLASH_AREA).collect();
    // Cut 1 mm closer to the node axes, the same beams do overlap: the measure can fail.
    let short = clashes(&l, 1.0);
    let short_clashing = short.values().filter(|a| **a > CLASH_AREA).count();
    let report = read_report(&out);
    let figure = &report["figures"]["beam_clash_mm"];
    eprintln!(
        "{name}: {} beam ends, setbacks up to {max_setback:.1} mm, {} clashing \
         (reported max overlap {} mm); 1 mm shorter setbacks: {short_clashing} clashing",
        measured.len(),
        clashing.len(),
        figure["max"]
    );
    assert!(
        clashing.is_empty(),
        "{name}: {:?}",
        &clashing[..clashing.len().min(5)]
    );
    assert!(short_clashing * 4 > measured.len(), "{short_clashing}");
    let max = figure["max"].as_f64().unwrap();
    assert!(max <= report["tolerances"]["beam_clash_mm"].as_f64().unwrap());
    assert_eq!(report["tolerances"]["beam_clash_mm"].as_f64(), Some(1e-3));
    let setback_max = report["figures"]["beam_setback_mm"]["max"]
        .as_f64()
        .unwrap();
    assert!((setback_max - max_setback).abs() < 1e-9);
    max_setback
}

#[test]
fn conical_roof_beam_ends_do_not_overlap() {
    // 80 mm wide beams meeting at 90° and less need at least 40 mm; the job's clearance is 20.
    let max = sample_is_clash_free("conical-roof");
    assert!(max >= 40.0, "{max}");
}

#[test]
fn gridshell_beam_ends_do_not_overlap() {
    // Its sharpest corner, 27.4° between 70 mm beams, needs 35 / tan 13.7° = 143.6 mm.
    let max = sample_is_clash_free("gridshell");
    assert!(max >= 143.0, "{max}");
}

#[test]
fn cutting_at_the_clearance_alone_misses_the_clash_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = root().join("samples/gridshell.obj");
    let body = std::fs::read_to_string(root().join("samples/gridshell.toml"))
        .unwrap()
        .replace("mesh = \"gridshell.obj\"", &format!("mesh = {mesh:?}"))
        .replace("[beams]\n", "[beams]\nsetback = \"clearance\"\n");
    let job = dir.path().join("fixed.toml");
    std::fs::write(&job, body).unwrap();
    let out = dir.path().join("out");
    let o = panelize(dir.path(), &["run", job.to_str().unwrap(), "--out", "out"]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("MISSED max beam_clash_mm"),
        "{}",
        text(&o)
    );
    let report = read_report(&out);
    let miss = report["misses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["figure"] == "beam_clash_mm")
        .expect("the clash is a miss");
    let depth = miss["value"].as_f64().unwrap();
    let beams_csv = std::fs::read_to_string(out.join("beams.csv")).unwrap();
    assert!(beams_csv.starts_with("status,") && beams_csv.contains("\nNOT FOR FABRICATION,"));
    let notes = report["structure"]["notes"].to_string();
    assert!(notes.contains("overlap another beam"), "{notes}");
    // Re-measured from the files: every end cut on the node axis, and most of them clash.
    let l = read_layout(&job, &out);
    assert!(l.beams.iter().all(|b| b.setbacks == [0.0, 0.0]));
    let measured = clashes(&l, 0.0);
    let clashing = measured.values().filter(|a| **a > CLASH_AREA).count();
    eprintln!(
        "gridshell cut on the node axes: {clashing} of {} ends clash, reported overlap up to {depth:.1} mm",
        measured.len()
    );
    assert!(clashing * 2 > measured.len(), "{clashing}");
    assert!(depth > 10.0, "{depth}");
}
