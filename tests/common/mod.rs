//! Shared helpers for the integration tests: run the real binary, read back what it wrote.
#![allow(dead_code)]

use panelize::math::{Vec2, Vec3};
use panelize::mesh::PolyMesh;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Crate root (where `samples/` lives).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the real `panelize` binary in `cwd` with `args`.
pub fn panelize(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_panelize"))
        .current_dir(cwd)
        .args(args)
        .output()
        .expect("binary runs")
}

/// Exit code, stdout and stderr as text.
/// `panelize run JOB --out OUT --quiet` from `cwd`.
pub fn run_job(cwd: &Path, job: &Path, out: &Path) -> Output {
    panelize(
        cwd,
        &[
            "run",
            job.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
    )
}

pub fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

pub fn text(o: &Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Reads an OBJ file the run wrote.
pub fn read_obj(path: &Path) -> PolyMesh {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    panelize::input::parse_obj(&text, path).unwrap().mesh
}

/// The mesh of `src` (OBJ or OFF) written as OBJ to `dst` with its coordinates scaled by
/// `scale` (a real mesh given in other units, or at building size); returns the scaled mesh.
pub fn write_scaled(src: &Path, dst: &Path, scale: f64) -> PolyMesh {
    let (mut mesh, _) = panelize::input::read_mesh_with(src, 1.0, false, |_| ()).unwrap();
    mesh.vertices.iter_mut().for_each(|v| *v *= scale);
    let mut s = String::new();
    for v in &mesh.vertices {
        s += &format!("v {:.6} {:.6} {:.6}\n", v.x, v.y, v.z);
    }
    for f in &mesh.faces {
        let idx: Vec<String> = f.iter().map(|i| (i + 1).to_string()).collect();
        s += &format!("f {}\n", idx.join(" "));
    }
    std::fs::write(dst, s).unwrap();
    mesh
}

/// The report as JSON.
pub fn read_report(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("report.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// One polyline entity read from a DXF file.
#[derive(Debug, Clone)]
pub struct DxfPolyline {
    pub layer: String,
    pub closed: bool,
    pub points: Vec<Vec2>,
    /// Colour number (group 62) if the entity sets one; BYLAYER entities leave it None or 256.
    pub color: Option<i32>,
}

/// A DXF file as (group code, value) pairs.
fn group_pairs(text: &str) -> Vec<(i32, &str)> {
    let lines: Vec<&str> = text.lines().collect();
    lines
        .chunks(2)
        .filter(|c| c.len() == 2)
        .map(|c| (c[0].trim().parse().unwrap(), c[1].trim()))
        .collect()
}

/// One entity of a DXF file as the minimal reader below sees it.
#[derive(Debug, Clone)]
enum DxfEntity {
    Poly(DxfPolyline),
    Text {
        layer: String,
        text: String,
        at: Vec2,
        /// Rotation (group code 50), degrees.
        degrees: f64,
    },
    Insert {
        layer: String,
        name: String,
        at: Vec2,
        scale: Vec2,
        degrees: f64,
    },
}

/// The entities from `pairs[i]` up to the group `(0, end)` (`ENDSEC` or `ENDBLK`).
fn read_entities(pairs: &[(i32, &str)], mut i: usize, end: &str) -> (Vec<DxfEntity>, usize) {
    let mut out = Vec::new();
    while i < pairs.len() && pairs[i] != (0, end) {
        let (c, v) = pairs[i];
        if c == 0 && v == "LWPOLYLINE" {
            let mut p = DxfPolyline {
                layer: String::new(),
                closed: false,
                points: Vec::new(),
                color: None,
            };
            let mut x = None;
            i += 1;
            while i < pairs.len() && pairs[i].0 != 0 {
                let (c, v) = pairs[i];
                match c {
                    8 => p.layer = v.to_string(),
                    62 => p.color = v.parse().ok(),
                    70 => p.closed = v.parse::<i32>().unwrap() & 1 == 1,
                    10 => x = Some(v.parse::<f64>().unwrap()),
                    20 => p
                        .points
                        .push(Vec2::new(x.take().unwrap(), v.parse().unwrap())),
                    _ => {}
                }
                i += 1;
            }
            out.push(DxfEntity::Poly(p));
            continue;
        }
        if c == 0 && v == "POLYLINE" {
            let mut p = DxfPolyline {
                layer: String::new(),
                closed: false,
                points: Vec::new(),
                color: None,
            };
            i += 1;
            while i < pairs.len() && pairs[i].0 != 0 {
                match pairs[i] {
                    (8, v) => p.layer = v.to_string(),
                    (62, v) => p.color = v.parse().ok(),
                    (70, v) => p.closed = v.parse::<i32>().unwrap() & 1 == 1,
                    _ => {}
                }
                i += 1;
            }
            while i < pairs.len() && pairs[i] == (0, "VERTEX") {
                i += 1;
                let mut x = 0.0;
                while i < pairs.len() && pairs[i].0 != 0 {
                    match pairs[i] {
                        (10, v) => x = v.parse().unwrap(),
                        (20, v) => p.points.push(Vec2::new(x, v.parse().unwrap())),
                        _ => {}
                    }
                    i += 1;
                }
            }
            out.push(DxfEntity::Poly(p));
            continue;
        }
        if c == 0 && v == "TEXT" {
            let (mut layer, mut text, mut at) = (String::new(), String::new(), Vec2::zeros());
            let mut degrees = 0.0;
            i += 1;
            while i < pairs.len() && pairs[i].0 != 0 {
                match pairs[i] {
                    (8, v) => layer = v.to_string(),
                    (1, v) => text = v.to_string(),
                    (10, v) => at.x = v.parse().unwrap(),
                    (20, v) => at.y = v.parse().unwrap(),
                    (50, v) => degrees = v.parse().unwrap(),
                    _ => {}
                }
                i += 1;
            }
            out.push(DxfEntity::Text {
                layer,
                text,
                at,
                degrees,
            });
            continue;
        }
        if c == 0 && v == "INSERT" {
            let (mut layer, mut name) = (String::new(), String::new());
            let (mut at, mut scale, mut degrees) = (Vec2::zeros(), Vec2::new(1.0, 1.0), 0.0);
            i += 1;
            while i < pairs.len() && pairs[i].0 != 0 {
                match pairs[i] {
                    (8, v) => layer = v.to_string(),
                    (2, v) => name = v.to_string(),
                    (10, v) => at.x = v.parse().unwrap(),
                    (20, v) => at.y = v.parse().unwrap(),
                    (41, v) => scale.x = v.parse().unwrap(),
                    (42, v) => scale.y = v.parse().unwrap(),
                    (50, v) => degrees = v.parse().unwrap(),
                    _ => {}
                }
                i += 1;
            }
            out.push(DxfEntity::Insert {
                layer,
                name,
                at,
                scale,
                degrees,
            });
            continue;
        }
        i += 1;
    }
    (out, i)
}

/// A DXF file read by the minimal reader: its blocks by name (base point, entities) and its
/// model-space entities.
struct DxfFile {
    blocks: std::collections::BTreeMap<String, (Vec2, Vec<DxfEntity>)>,
    entities: Vec<DxfEntity>,
}

fn read_dxf_file(path: &Path) -> DxfFile {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let pairs = group_pairs(&text);
    let mut blocks = std::collections::BTreeMap::new();
    let mut i = 0;
    while i < pairs.len() && pairs[i] != (2, "ENTITIES") {
        if pairs[i] == (0, "BLOCK") {
            let (mut name, mut base) = (String::new(), Vec2::zeros());
            i += 1;
            while i < pairs.len() && pairs[i].0 != 0 {
                match pairs[i] {
                    (2, v) => name = v.to_string(),
                    (10, v) => base.x = v.parse().unwrap(),
                    (20, v) => base.y = v.parse().unwrap(),
                    _ => {}
                }
                i += 1;
            }
            let (ents, end) = read_entities(&pairs, i, "ENDBLK");
            blocks.insert(name, (base, ents));
            i = end;
        }
        i += 1;
    }
    assert!(i < pairs.len(), "{}: no ENTITIES section", path.display());
    let (entities, _) = read_entities(&pairs, i + 1, "ENDSEC");
    DxfFile { blocks, entities }
}

/// A placement of a block: `p` maps to `at + R(degrees) (scale ∘ (p - base))`.
#[derive(Clone, Copy)]
struct Frame {
    at: Vec2,
    cos: f64,
    sin: f64,
    scale: Vec2,
}

impl Frame {
    fn identity() -> Frame {
        Frame {
            at: Vec2::zeros(),
            cos: 1.0,
            sin: 0.0,
            scale: Vec2::new(1.0, 1.0),
        }
    }

    fn apply(&self, p: Vec2) -> Vec2 {
        let q = p.component_mul(&self.scale);
        self.at
            + Vec2::new(
                self.cos * q.x - self.sin * q.y,
                self.sin * q.x + self.cos * q.y,
            )
    }

    /// This frame after an INSERT at `at`, turned and scaled, of a block with base `base`.
    fn then(&self, at: Vec2, degrees: f64, scale: Vec2, base: Vec2) -> Frame {
        let (s, c) = degrees.to_radians().sin_cos();
        // Inner: p -> at + R (scale ∘ (p - base)); outer applied after it. Only uniform
        // scales are nested, so the composition stays of this form.
        let inner_at = at - {
            let q = base.component_mul(&scale);
            Vec2::new(c * q.x - s * q.y, s * q.x + c * q.y)
        };
        Frame {
            at: self.apply(inner_at),
            cos: self.cos * c - self.sin * s,
            sin: self.sin * c + self.cos * s,
            scale: self.scale.component_mul(&scale),
        }
    }
}

/// What sees each exploded entity with its chain of INSERTs (layer, block name).
type Visit<'v> = dyn FnMut(&DxfEntity, &[(String, String)]) + 'v;

/// Every entity of the file in drawing coordinates, INSERTs exploded (recursively); `visit`
/// gets each with the chain of INSERTs (layer, block name) it came through, outermost first.
fn explode(path: &Path, visit: &mut Visit<'_>) {
    fn walk(
        file: &DxfFile,
        ents: &[DxfEntity],
        frame: Frame,
        chain: &mut Vec<(String, String)>,
        visit: &mut Visit<'_>,
    ) {
        for e in ents {
            match e {
                DxfEntity::Poly(p) => visit(
                    &DxfEntity::Poly(DxfPolyline {
                        points: p.points.iter().map(|q| frame.apply(*q)).collect(),
                        ..p.clone()
                    }),
                    chain,
                ),
                DxfEntity::Text {
                    layer,
                    text,
                    at,
                    degrees,
                } => visit(
                    &DxfEntity::Text {
                        layer: layer.clone(),
                        text: text.clone(),
                        at: frame.apply(*at),
                        degrees: degrees + frame.sin.atan2(frame.cos).to_degrees(),
                    },
                    chain,
                ),
                DxfEntity::Insert {
                    layer,
                    name,
                    at,
                    scale,
                    degrees,
                } => {
                    let (base, inner) = file
                        .blocks
                        .get(name)
                        .unwrap_or_else(|| panic!("INSERT of undefined block {name}"));
                    chain.push((layer.clone(), name.clone()));
                    let f = frame.then(*at, *degrees, *scale, *base);
                    walk(file, inner, f, chain, visit);
                    chain.pop();
                }
            }
        }
    }
    let file = read_dxf_file(path);
    walk(
        &file,
        &file.entities,
        Frame::identity(),
        &mut Vec::new(),
        visit,
    );
}

/// A deliberately independent, minimal DXF reader: group-code/value pairs, LWPOLYLINE and
/// POLYLINE/VERTEX entities of the ENTITIES section, with every INSERT exploded (its block's
/// polylines moved, turned and scaled into place).
pub fn read_dxf_polylines(path: &Path) -> Vec<DxfPolyline> {
    let mut out = Vec::new();
    explode(path, &mut |e, _| {
        if let DxfEntity::Poly(p) = e {
            out.push(p.clone());
        }
    });
    out
}

/// The parts of a cut-sheet DXF: per INSERT of model space, its block name and its exploded
/// polylines in drawing coordinates.
pub fn read_dxf_parts(path: &Path) -> Vec<(String, Vec<DxfPolyline>)> {
    let mut out: Vec<(String, Vec<DxfPolyline>)> = Vec::new();
    let mut last: Option<usize> = None;
    explode(path, &mut |e, chain| {
        let Some((_, name)) = chain.first() else {
            last = None;
            return;
        };
        if let DxfEntity::Poly(p) = e {
            // Entities of one INSERT come one after another; part names are unique.
            if last.is_none_or(|k| out[k].0 != *name) {
                out.push((name.clone(), Vec::new()));
                last = Some(out.len() - 1);
            }
            if let Some(k) = last {
                out[k].1.push(p.clone());
            }
        }
    });
    out
}

/// TEXT entities of a layer, INSERTs exploded: (text, insertion point).
pub fn read_dxf_texts(path: &Path, layer: &str) -> Vec<(String, Vec2)> {
    let mut out = Vec::new();
    explode(path, &mut |e, _| {
        if let DxfEntity::Text {
            layer: l, text, at, ..
        } = e
            && l == layer
        {
            out.push((text.clone(), *at));
        }
    });
    out
}

/// TEXT entities of a layer, INSERTs exploded: (text, insertion point, rotation on the
/// drawing in degrees, the text's own rotation plus every INSERT's it came through).
pub fn read_dxf_turned_texts(path: &Path, layer: &str) -> Vec<(String, Vec2, f64)> {
    let mut out = Vec::new();
    explode(path, &mut |e, _| {
        if let DxfEntity::Text {
            layer: l,
            text,
            at,
            degrees,
        } = e
            && l == layer
        {
            out.push((text.clone(), *at, *degrees));
        }
    });
    out
}

/// Edge lengths of a 3D face projected into its least-squares plane.
pub fn projected_edge_lengths(pts: &[Vec3]) -> Vec<f64> {
    let (c, n) = panelize::quality::fit_plane(pts);
    let proj: Vec<Vec3> = pts.iter().map(|p| p - n * (p - c).dot(&n)).collect();
    (0..proj.len())
        .map(|k| (proj[(k + 1) % proj.len()] - proj[k]).norm())
        .collect()
}

/// Edge lengths of a closed 2D outline.
pub fn outline_edge_lengths(pts: &[Vec2]) -> Vec<f64> {
    (0..pts.len())
        .map(|k| (pts[(k + 1) % pts.len()] - pts[k]).norm())
        .collect()
}

/// True when `p` is inside the closed polygon (even-odd rule).
pub fn point_in_polygon(p: &Vec2, poly: &[Vec2]) -> bool {
    let mut inside = false;
    let n = poly.len();
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y) {
            inside = !inside;
        }
    }
    inside
}

/// True when segments ab and cd properly intersect or touch.
pub fn segments_intersect(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let cross = |o: Vec2, p: Vec2, q: Vec2| (p - o).perp(&(q - o));
    let (d1, d2, d3, d4) = (
        cross(c, d, a),
        cross(c, d, b),
        cross(a, b, c),
        cross(a, b, d),
    );
    ((d1 > 0.0) != (d2 > 0.0)) && ((d3 > 0.0) != (d4 > 0.0))
}

/// True when two closed polygons overlap (edges cross or one contains the other).
pub fn polygons_overlap(p: &[Vec2], q: &[Vec2]) -> bool {
    for i in 0..p.len() {
        for j in 0..q.len() {
            if segments_intersect(p[i], p[(i + 1) % p.len()], q[j], q[(j + 1) % q.len()]) {
                return true;
            }
        }
    }
    point_in_polygon(&p[0], q) || point_in_polygon(&q[0], p)
}

/// The test binaries' `target/` folder (where the Python environment for the tests lives).
pub fn target_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(dir);
    }
    // target/<profile>/deps/<test binary>
    std::env::current_exe()
        .ok()
        .and_then(|exe| exe.ancestors().nth(3).map(Path::to_path_buf))
        .unwrap_or_else(|| root().join("target"))
}

/// A `python3` command that can import `packages` (PyPI names that are also module names):
/// a virtual environment under `target/test-python`, made and filled on first use (under a
/// file lock, so parallel tests and test binaries share one), falling back to a
/// `pip install --target` folder where the `venv` module is missing. `None`, with a message,
/// only when Python 3 itself is missing; a failed install fails the test with pip's output.
pub fn python_with(packages: &[&str]) -> Option<Command> {
    if Command::new("python3").arg("--version").output().is_err() {
        eprintln!("python3 is not installed: skipping the check that needs {packages:?}");
        return None;
    }
    let base = target_dir().join("test-python");
    std::fs::create_dir_all(&base).expect("create target/test-python");
    let lock = std::fs::File::create(base.join("lock")).expect("create the lock file");
    lock.lock().expect("lock target/test-python");
    let venv = base.join("venv");
    let venv_python = venv.join("bin/python3");
    let site = base.join("site");
    let run = |cmd: &mut Command, what: &str| {
        let out = cmd.output().expect("python3 runs");
        assert!(
            out.status.success(),
            "{what} failed:\n{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    };
    // Made aside and renamed into place, so a half-made environment (a Python without its
    // `venv` module leaves one) is never taken for a working one.
    let made_venv = venv_python.exists()
        || (!site.exists() && {
            let tmp = base.join("venv-new");
            let _ = std::fs::remove_dir_all(&tmp);
            let ok = Command::new("python3")
                .args(["-m", "venv"])
                .arg(&tmp)
                .output()
                .is_ok_and(|o| o.status.success());
            if ok {
                std::fs::rename(&tmp, &venv).expect("move the environment into place");
            } else {
                let _ = std::fs::remove_dir_all(&tmp);
            }
            ok && venv_python.exists()
        });
    let command = || {
        if made_venv {
            Command::new(&venv_python)
        } else {
            let mut c = Command::new("python3");
            c.env("PYTHONPATH", &site);
            c
        }
    };
    let missing: Vec<&str> = packages
        .iter()
        .copied()
        .filter(|p| {
            !command()
                .args(["-c", &format!("import {p}")])
                .output()
                .is_ok_and(|o| o.status.success())
        })
        .collect();
    if !missing.is_empty() {
        let mut pip = command();
        pip.args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ]);
        if !made_venv {
            pip.arg("--target").arg(&site);
        }
        pip.args(&missing);
        run(&mut pip, &format!("pip install {missing:?} for the tests"));
    }
    drop(lock);
    Some(command())
}

/// Reads a DXF file with ezdxf (a real DXF reader) and returns (audit errors, audit fixes,
/// DXF version); `None` only when Python 3 is missing.
pub fn ezdxf_audit(path: &Path) -> Option<(usize, usize, String)> {
    let script = "import ezdxf, sys\nd = ezdxf.readfile(sys.argv[1])\na = d.audit()\nprint(len(a.errors), len(a.fixes), d.dxfversion)\n";
    let out = python_with(&["ezdxf"])?
        .args(["-c", script])
        .arg(path)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "ezdxf could not read {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let mut it = text.split_whitespace();
    let errors = it.next().and_then(|t| t.parse().ok()).expect("error count");
    let fixes = it.next().and_then(|t| t.parse().ok()).expect("fix count");
    Some((errors, fixes, it.next().unwrap_or("").to_string()))
}

/// Edge lengths of a 3D face laid into its least-squares plane and inset by `d` on every edge
/// (each edge line moved inward by `d`, consecutive lines intersected): the cut outline a joint
/// gap of `2 d` must give, computed independently of the library's fabrication code.
pub fn inset_edge_lengths(pts: &[Vec3], d: f64) -> Vec<f64> {
    let (c, n) = panelize::quality::fit_plane(pts);
    let x = (pts[1] - pts[0]).normalize();
    let x = (x - n * x.dot(&n)).normalize();
    let y = n.cross(&x);
    let flat: Vec<Vec2> = pts
        .iter()
        .map(|p| Vec2::new((p - c).dot(&x), (p - c).dot(&y)))
        .collect();
    let k = flat.len();
    // Inward normal of a counter-clockwise edge a→b is the left normal.
    let lines: Vec<(Vec2, Vec2)> = (0..k)
        .map(|i| {
            let (a, b) = (flat[i], flat[(i + 1) % k]);
            let t = (b - a).normalize();
            (a + Vec2::new(-t.y, t.x) * d, t)
        })
        .collect();
    let corner = |i: usize| {
        let (p, t) = lines[(i + k - 1) % k];
        let (q, u) = lines[i];
        let s = (q - p).perp(&u) / t.perp(&u);
        p + t * s
    };
    let inset: Vec<Vec2> = (0..k).map(corner).collect();
    outline_edge_lengths(&inset)
}

/// The engraved pieces of a DXF file, INSERTs exploded by hand: one entry per ENGRAVE INSERT
/// (an ID block, at any depth of INSERTs) with its strokes, and one per ENGRAVE polyline that
/// lies in no such INSERT, as polylines in drawing coordinates.
pub fn read_dxf_engravings(path: &Path) -> Vec<Vec<Vec<Vec2>>> {
    let mut out: Vec<Vec<Vec<Vec2>>> = Vec::new();
    // The INSERT chain down to the ENGRAVE INSERT the last stroke came from.
    let mut current: Option<Vec<(String, String)>> = None;
    explode(path, &mut |e, chain| {
        let DxfEntity::Poly(p) = e else {
            return;
        };
        match chain.iter().position(|(layer, _)| layer == "ENGRAVE") {
            Some(k) => {
                let here = chain[..=k].to_vec();
                if current.as_ref() != Some(&here) {
                    out.push(Vec::new());
                }
                current = Some(here);
                out.last_mut().unwrap().push(p.points.clone());
            }
            None => {
                current = None;
                if p.layer == "ENGRAVE" {
                    out.push(vec![p.points.clone()]);
                }
            }
        }
    });
    out
}

/// Distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let e = b - a;
    let t = if e.norm_squared() > 0.0 {
        ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + e * t - p).norm()
}

/// Checks every engraved ID of a cut-sheet DXF against the CUT outlines, re-measured from the
/// file: each stroke (sampled densely along its segments) lies inside one CUT outline, at
/// least `clearance` from every one of its cut lines. Engravings are the ENGRAVE INSERTs (ID
/// blocks) and the loose ENGRAVE polylines (one piece each). Returns the number of engraved
/// pieces and the least distance found.
pub fn assert_engraving_clearance(path: &Path, clearance: f64, label: &str) -> (usize, f64) {
    let polylines = read_dxf_polylines(path);
    let cuts: Vec<&DxfPolyline> = polylines
        .iter()
        .filter(|p| p.layer == "CUT" && p.closed)
        .collect();
    let engravings = read_dxf_engravings(path);
    let mut least = f64::INFINITY;
    for strokes in &engravings {
        let first = strokes
            .iter()
            .flatten()
            .next()
            .copied()
            .expect("an engraved piece has strokes");
        let holder = cuts
            .iter()
            .find(|c| point_in_polygon(&first, &c.points))
            .unwrap_or_else(|| panic!("{label}: engraving at {first:?} lies in no CUT outline"));
        let cut = &holder.points;
        for s in strokes {
            for w in s.windows(2) {
                for k in 0..=8 {
                    let p = w[0] + (w[1] - w[0]) * (k as f64 / 8.0);
                    assert!(
                        point_in_polygon(&p, cut),
                        "{label}: an engraved stroke leaves its part at {p:?}"
                    );
                    for j in 0..cut.len() {
                        let d = point_segment_distance(p, cut[j], cut[(j + 1) % cut.len()]);
                        least = least.min(d);
                        assert!(
                            // The file's coordinates are rounded: 1e-3 mm of slack.
                            d >= clearance - 1e-3,
                            "{label}: an engraved stroke at {p:?} is {d:.3} mm from a cut line, less than the clearance {clearance}"
                        );
                    }
                }
            }
        }
    }
    (engravings.len(), least)
}

/// One finished run shared by the tests of a test binary: where it wrote, its exit code and
/// its messages (see [`shared_run`]).
pub struct SharedRun {
    pub out: PathBuf,
    pub code: i32,
    pub text: String,
}

/// Runs `panelize` with `args` (and `--out` a folder of its own) once per test binary and
/// `key`, however many tests ask: tests that read the same unchanged run's files share it. The
/// folders live under `target/test-runs/<binary>-<process id>`; a later process removes the
/// folders of processes that are gone.
pub fn shared_run(key: &str, args: &[&str]) -> &'static SharedRun {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static RUNS: OnceLock<Mutex<HashMap<String, &'static OnceLock<SharedRun>>>> = OnceLock::new();
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    let base = BASE.get_or_init(|| {
        let runs = target_dir().join("test-runs");
        let exe = std::env::current_exe().unwrap();
        let stem = exe.file_stem().unwrap().to_string_lossy().into_owned();
        let binary = stem.split('-').next().unwrap_or("test").to_string();
        // Folders of earlier processes of this binary that have ended.
        if let Ok(entries) = std::fs::read_dir(&runs) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                let pid = name
                    .strip_prefix(&format!("{binary}-"))
                    .and_then(|p| p.parse::<u32>().ok());
                let procfs = Path::new("/proc/self").exists();
                if procfs && pid.is_some_and(|p| !Path::new(&format!("/proc/{p}")).exists()) {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        let base = runs.join(format!("{binary}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        std::fs::create_dir_all(&base).unwrap();
        base
    });
    let cell: &'static OnceLock<SharedRun> = RUNS
        .get_or_init(Default::default)
        .lock()
        .unwrap()
        .entry(key.to_string())
        .or_insert_with(|| Box::leak(Box::new(OnceLock::new())));
    cell.get_or_init(|| {
        let dir = base.join(key);
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("out");
        let mut all: Vec<&str> = args.to_vec();
        all.extend(["--out", out.to_str().unwrap()]);
        let o = panelize(&dir, &all);
        SharedRun {
            out,
            code: code(&o),
            text: text(&o),
        }
    })
}

/// [`shared_run`] of `samples/<name>.toml`, quietly.
pub fn sample_run(name: &str) -> &'static SharedRun {
    let job = root().join(format!("samples/{name}.toml"));
    shared_run(name, &["run", job.to_str().unwrap(), "--quiet"])
}

/// Parsed CSV rows as maps from column to text; every row has the header's cell count.
pub fn read_csv(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), head.len(), "{}: {l}", path.display());
            head.iter()
                .cloned()
                .zip(cells.iter().map(|c| c.to_string()))
                .collect()
        })
        .collect()
}

/// The number in column `key` of a [`read_csv`] row.
pub fn csv_real(row: &std::collections::BTreeMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {:?}", row[key]))
}

/// An `n × n` x/y grid of `z(x, y)` over `[lo, hi]²` as OBJ, quads or split into triangles.
pub fn grid_obj(
    path: &Path,
    n: usize,
    (lo, hi): (f64, f64),
    z: fn(f64, f64) -> f64,
    triangles: bool,
) {
    use std::fmt::Write;
    let mut s = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (
                lo + (hi - lo) * i as f64 / n as f64,
                lo + (hi - lo) * j as f64 / n as f64,
            );
            writeln!(s, "v {x:.9} {y:.9} {:.9}", z(x, y)).unwrap();
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i + 1;
            let (b, c, d) = (a + 1, a + n + 2, a + n + 1);
            if triangles {
                writeln!(s, "f {a} {b} {c}\nf {a} {c} {d}").unwrap();
            } else {
                writeln!(s, "f {a} {b} {c} {d}").unwrap();
            }
        }
    }
    std::fs::write(path, s).unwrap();
}

/// Reads DXF files with ezdxf (one Python process for all): per file, in order, its audit
/// errors and fixes, version, `$INSUNITS`, `$MEASUREMENT`, layer names, and the layer, type
/// and text of every model-space entity. `None` only when Python 3 is missing.
pub fn ezdxf_read_all(paths: &[PathBuf]) -> Option<Vec<serde_json::Value>> {
    const SCRIPT: &str = r#"
import json, sys
import ezdxf
out = []
for path in sys.argv[1:]:
    doc = ezdxf.readfile(path)
    a = doc.audit()
    ents = [{"layer": e.dxf.layer, "type": e.dxftype(),
             "text": e.dxf.text if e.dxftype() == "TEXT" else None} for e in doc.modelspace()]
    out.append({"path": path, "errors": [str(e.message) for e in a.errors],
                "fixes": [str(e.message) for e in a.fixes], "version": doc.dxfversion,
                "insunits": doc.header.get("$INSUNITS", None),
                "measurement": doc.header.get("$MEASUREMENT", None),
                "layers": [l.dxf.name for l in doc.layers], "entities": ents})
print(json.dumps(out))
"#;
    if paths.is_empty() {
        return Some(Vec::new());
    }
    let out = python_with(&["ezdxf"])?
        .args(["-c", SCRIPT])
        .args(paths)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "ezdxf could not read {paths:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).expect("the ezdxf script prints JSON"))
}

/// The per-sheet cut files of a run in `out`, `sheets/<prefix>sheet-<n>.dxf` (prefix `""`
/// for panels, `"strip-"`, `"web-"`), in sheet order.
pub fn sheet_files(out: &Path, prefix: &str) -> Vec<PathBuf> {
    let mut found: Vec<(usize, PathBuf)> = std::fs::read_dir(out.join("sheets"))
        .map(|d| {
            d.flatten()
                .filter_map(|e| {
                    let name = e.file_name().to_string_lossy().to_string();
                    let n = name
                        .strip_prefix(&format!("{prefix}sheet-"))?
                        .strip_suffix(".dxf")?
                        .parse()
                        .ok()?;
                    Some((n, e.path()))
                })
                .collect()
        })
        .unwrap_or_default();
    found.sort();
    found.into_iter().map(|(_, p)| p).collect()
}

/// Every file under `dir` whose name ends with `.ext`, sorted.
pub fn files_with_ext(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| x == ext) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// A `node` command whose `require` finds `packages` (npm names): installed with npm under
/// `target/test-node` on first use (under a file lock, shared by the test binaries), run with
/// that folder as the working directory. `None`, with a message, when node or npm is missing.
pub fn node_with(packages: &[&str]) -> Option<Command> {
    for tool in ["node", "npm"] {
        if Command::new(tool).arg("--version").output().is_err() {
            eprintln!(
                "SKIPPED: {tool} is not installed, so the check that needs {packages:?} does not run"
            );
            return None;
        }
    }
    let base = target_dir().join("test-node");
    std::fs::create_dir_all(&base).expect("create target/test-node");
    let lock = std::fs::File::create(base.join("lock")).expect("create the lock file");
    lock.lock().expect("lock target/test-node");
    let missing: Vec<&str> = packages
        .iter()
        .copied()
        .filter(|p| {
            !base
                .join("node_modules")
                .join(p)
                .join("package.json")
                .is_file()
        })
        .collect();
    if !missing.is_empty() {
        let out = Command::new("npm")
            .args(["install", "--no-save", "--no-package-lock", "--prefix"])
            .arg(&base)
            .args(&missing)
            .output()
            .expect("npm runs");
        assert!(
            out.status.success(),
            "npm install {missing:?} for the tests failed:\n{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    drop(lock);
    let mut c = Command::new("node");
    c.current_dir(&base);
    Some(c)
}

/// Validates glTF files with the Khronos glTF validator (npm `gltf-validator`): per file, in
/// order, its report's issue counts and the error messages. `None` when node is missing.
pub fn gltf_validate(paths: &[PathBuf]) -> Option<Vec<serde_json::Value>> {
    const SCRIPT: &str = r#"
const validator = require("gltf-validator");
const fs = require("fs");
(async () => {
  const out = [];
  for (const path of process.argv.slice(1)) {
    const r = await validator.validateBytes(new Uint8Array(fs.readFileSync(path)));
    out.push({ path, errors: r.issues.numErrors, warnings: r.issues.numWarnings,
      messages: r.issues.messages.filter((m) => m.severity === 0)
        .map((m) => m.code + " " + m.message + " " + (m.pointer || "")) });
  }
  console.log(JSON.stringify(out));
})().catch((e) => { console.error(e); process.exit(1); });
"#;
    let out = node_with(&["gltf-validator"])?
        .args(["-e", SCRIPT])
        .args(paths)
        .output()
        .expect("node runs");
    assert!(
        out.status.success(),
        "the glTF validator failed on {paths:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).expect("the validator script prints JSON"))
}

/// A GLB file read back: its JSON chunk and its BIN chunk.
pub fn read_glb(path: &Path) -> (serde_json::Value, Vec<u8>) {
    let b = std::fs::read(path).unwrap();
    let u32_at = |at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap()) as usize;
    assert_eq!(&b[0..4], b"glTF", "{}: not a GLB", path.display());
    assert_eq!(u32_at(8), b.len(), "{}: header length", path.display());
    let json_len = u32_at(12);
    let json = serde_json::from_slice(&b[20..20 + json_len]).unwrap();
    let at = 20 + json_len;
    let bin = if at < b.len() {
        b[at + 8..at + 8 + u32_at(at)].to_vec()
    } else {
        Vec::new()
    };
    (json, bin)
}

/// The positions of every mesh of a GLB's default scene in the glTF frame, node transforms
/// applied (`matrix`, or translation, rotation and scale, down the node tree), as a glTF
/// viewer places them.
pub fn glb_world_positions(path: &Path) -> Vec<[f64; 3]> {
    let (json, bin) = read_glb(path);
    type M = [[f64; 4]; 4];
    let mul = |a: &M, b: &M| -> M {
        std::array::from_fn(|i| std::array::from_fn(|j| (0..4).map(|k| a[i][k] * b[k][j]).sum()))
    };
    let local = |node: &serde_json::Value| -> M {
        let num = |v: &serde_json::Value| v.as_f64().unwrap();
        if let Some(m) = node["matrix"].as_array() {
            // Column-major.
            return std::array::from_fn(|i| std::array::from_fn(|j| num(&m[4 * j + i])));
        }
        let t: Vec<f64> = node["translation"]
            .as_array()
            .map_or(vec![0.0; 3], |a| a.iter().map(num).collect());
        let q: Vec<f64> = node["rotation"]
            .as_array()
            .map_or(vec![0.0, 0.0, 0.0, 1.0], |a| a.iter().map(num).collect());
        let s: Vec<f64> = node["scale"]
            .as_array()
            .map_or(vec![1.0; 3], |a| a.iter().map(num).collect());
        let (x, y, z, w) = (q[0], q[1], q[2], q[3]);
        let r = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
            ],
            [
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
            ],
            [
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        std::array::from_fn(|i| {
            std::array::from_fn(|j| match (i, j) {
                (3, 3) => 1.0,
                (3, _) => 0.0,
                (_, 3) => t[i],
                _ => r[i][j] * s[j],
            })
        })
    };
    let floats = |a: usize| -> Vec<f32> {
        let acc = &json["accessors"][a];
        let view = &json["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
        let off = view["byteOffset"].as_u64().unwrap_or(0) as usize
            + acc["byteOffset"].as_u64().unwrap_or(0) as usize;
        let n = acc["count"].as_u64().unwrap() as usize * 3;
        bin[off..off + 4 * n]
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    let identity: M = std::array::from_fn(|i| std::array::from_fn(|j| f64::from(i == j)));
    let scene = json["scene"].as_u64().unwrap_or(0) as usize;
    let mut todo: Vec<(usize, M)> = json["scenes"][scene]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| (n.as_u64().unwrap() as usize, identity))
        .collect();
    let mut out = Vec::new();
    while let Some((k, parent)) = todo.pop() {
        let node = &json["nodes"][k];
        let world = mul(&parent, &local(node));
        for c in node["children"].as_array().into_iter().flatten() {
            todo.push((c.as_u64().unwrap() as usize, world));
        }
        let Some(mesh) = node["mesh"].as_u64() else {
            continue;
        };
        for prim in json["meshes"][mesh as usize]["primitives"]
            .as_array()
            .unwrap()
        {
            let p = floats(prim["attributes"]["POSITION"].as_u64().unwrap() as usize);
            for v in p.chunks(3) {
                let v = [f64::from(v[0]), f64::from(v[1]), f64::from(v[2]), 1.0];
                out.push(std::array::from_fn(|i| {
                    (0..4).map(|k| world[i][k] * v[k]).sum()
                }));
            }
        }
    }
    out
}
