//! Panel cut sheets read back by independent DXF readers: ezdxf (audit must be clean, with no
//! fixes) and the `dxf` crate. Cut outlines must keep the mesh faces' edge lengths.

use panelize::export::dxf::{DxfOptions, DxfVersion, LAYERS, write_panels_dxf};
use panelize::fabricate::{FabricationSettings, PanelLayout, layout_panels, verify_layout};
use panelize::math::{Real, Vec3};
use panelize::mesh::{Grid, PolyMesh};
use panelize::quality::fit_plane;
use std::path::Path;

mod common;

/// Edge lengths must agree to this (mm).
const LENGTH_TOL: Real = 0.01;

/// A translational surface `a(i) + b(j)`: its quads are exact parallelograms, so planar, but
/// every face has its own plane and shape.
fn mesh() -> PolyMesh {
    let (rows, cols) = (3, 4);
    let a = |i: usize| Vec3::new(i as Real * 800.0, 0.0, 120.0 * (i as Real * 0.9).sin());
    let b = |j: usize| Vec3::new(60.0 * j as Real, j as Real * 650.0, 25.0 * (j * j) as Real);
    let mut v = Vec::new();
    for j in 0..=rows {
        for i in 0..=cols {
            v.push(a(i) + b(j));
        }
    }
    let id = |r: usize, c: usize| r * (cols + 1) + c;
    let mut f = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            f.push(vec![id(r, c), id(r, c + 1), id(r + 1, c + 1), id(r + 1, c)]);
        }
    }
    PolyMesh {
        vertices: v,
        faces: f,
        grid: Some(Grid { rows, cols }),
    }
}

/// Expected cut outline edge lengths of a face, computed in 3D: corners projected into the
/// best-fit plane; with a gap, each corner moved along its angle bisector by
/// `(g/2) / sin(α/2)` (α the interior angle of the convex corner).
fn expected_lengths(m: &PolyMesh, face: usize, gap: Real) -> Vec<Real> {
    let pts = m.face_points(face);
    let (c, n) = fit_plane(&pts);
    let p: Vec<Vec3> = pts.iter().map(|q| q - n * (q - c).dot(&n)).collect();
    let k = p.len();
    let inset: Vec<Vec3> = (0..k)
        .map(|i| {
            let u_next = (p[(i + 1) % k] - p[i]).normalize();
            let u_prev = (p[(i + k - 1) % k] - p[i]).normalize();
            let alpha = u_next.dot(&u_prev).clamp(-1.0, 1.0).acos();
            let bis = (u_next + u_prev).normalize();
            p[i] + bis * (0.5 * gap / (0.5 * alpha).sin())
        })
        .collect();
    (0..k)
        .map(|i| (inset[(i + 1) % k] - inset[i]).norm())
        .collect()
}

const AUDIT_SCRIPT: &str = r#"
import json, sys
import ezdxf
doc = ezdxf.readfile(sys.argv[1])
a = doc.audit()
out = {"errors": [str(e.message) for e in a.errors], "fixes": [str(e.message) for e in a.fixes],
       "version": doc.dxfversion,
       "insunits": doc.header.get("$INSUNITS", None), "measurement": doc.header.get("$MEASUREMENT", None),
       "layers": {l.dxf.name: l.dxf.color for l in doc.layers}, "entities": []}
def flat(space):
    # Every part is a block on layer 0: its entities moved into place (the engraved ID
    # blocks inside stay INSERTs).
    for e in space:
        if e.dxftype() == "INSERT" and e.dxf.layer == "0":
            yield from e.virtual_entities()
        else:
            yield e
for e in flat(doc.modelspace()):
    d = {"type": e.dxftype(), "layer": e.dxf.layer, "color": e.dxf.get("color", 256)}
    if e.dxftype() == "LWPOLYLINE":
        d["points"] = [list(p) for p in e.get_points("xy")]
        d["closed"] = bool(e.closed)
    elif e.dxftype() == "POLYLINE":
        d["points"] = [[v.dxf.location.x, v.dxf.location.y] for v in e.vertices]
        d["closed"] = bool(e.is_closed)
    elif e.dxftype() == "TEXT":
        d["text"] = e.dxf.text
        d["at"] = [e.dxf.insert.x, e.dxf.insert.y]
    elif e.dxftype() == "INSERT":
        d["block"] = e.dxf.name
        d["at"] = [e.dxf.insert.x, e.dxf.insert.y]
        strokes = []
        for v in e.virtual_entities():
            if v.dxftype() == "LWPOLYLINE":
                strokes.append([list(p) for p in v.get_points("xy")])
            elif v.dxftype() == "POLYLINE":
                strokes.append([[q.dxf.location.x, q.dxf.location.y] for q in v.vertices])
            d.setdefault("layers", []).append(v.dxf.layer)
        d["strokes"] = strokes
    out["entities"].append(d)
print(json.dumps(out))
"#;

/// Runs ezdxf on the file (set up by the tests themselves); `None` only without Python 3.
fn ezdxf_read(path: &Path) -> Option<serde_json::Value> {
    let out = common::python_with(&["ezdxf"])?
        .arg("-c")
        .arg(AUDIT_SCRIPT)
        .arg(path)
        .output()
        .expect("python3 runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "ezdxf failed to read {}: {stderr}",
        path.display()
    );
    Some(serde_json::from_slice(&out.stdout).expect("ezdxf script prints JSON"))
}

fn points(v: &serde_json::Value) -> Vec<[Real; 2]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

fn lengths(p: &[[Real; 2]]) -> Vec<Real> {
    (0..p.len())
        .map(|k| (p[(k + 1) % p.len()][0] - p[k][0]).hypot(p[(k + 1) % p.len()][1] - p[k][1]))
        .collect()
}

/// The face whose placed outline starts at `first`.
fn face_of(layout: &PanelLayout, first: [Real; 2]) -> usize {
    let pl = layout
        .placements
        .iter()
        .find(|p| (p.outline[0].x - first[0]).hypot(p.outline[0].y - first[1]) < 1e-4)
        .expect("a CUT outline matches a placed panel");
    layout.panels[pl.panel].face
}

fn check_cut_lengths(layout: &PanelLayout, m: &PolyMesh, gap: Real, cuts: &[Vec<[Real; 2]>]) {
    assert_eq!(cuts.len(), m.faces.len(), "one CUT outline per face");
    let mut seen = vec![false; m.faces.len()];
    for c in cuts {
        let face = face_of(layout, c[0]);
        assert!(!seen[face], "face {face} cut twice");
        seen[face] = true;
        let got = lengths(c);
        let want = expected_lengths(m, face, gap);
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(&want) {
            assert!(
                (g - w).abs() < LENGTH_TOL,
                "face {face}: edge {g} vs expected {w}"
            );
        }
    }
}

fn check_ezdxf(version: DxfVersion, gap: Real, for_fabrication: bool) {
    let m = mesh();
    let settings = FabricationSettings {
        joint_gap: Some(gap),
        ..Default::default()
    };
    let layout = layout_panels(&m, &settings).expect("layout");
    verify_layout(&layout).expect("valid layout");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("panels.dxf");
    let opts = DxfOptions {
        version,
        for_fabrication,
        ..Default::default()
    };
    write_panels_dxf(&layout, &opts, &path).unwrap();
    let Some(r) = ezdxf_read(&path) else {
        return;
    };
    let (errors, fixes) = (
        r["errors"].as_array().unwrap(),
        r["fixes"].as_array().unwrap(),
    );
    assert!(
        errors.is_empty() && fixes.is_empty(),
        "{version:?}: ezdxf audit errors {errors:?} fixes {fixes:?}"
    );
    // Units in both versions (R12 defines no unit variable; readers that know one take it).
    assert_eq!(r["insunits"], 4, "{version:?}");
    assert_eq!(r["measurement"], 1, "{version:?}");
    if version == DxfVersion::R2000 {
        assert_eq!(r["version"], "AC1015");
    } else {
        assert_eq!(r["version"], "AC1009");
    }
    // The warning has a layer of its own, only when the run is not for fabrication.
    let (mark, mark_colour) = panelize::export::marking::DXF_LAYER;
    assert_eq!(
        r["layers"].get(mark).and_then(|c| c.as_i64()),
        (!for_fabrication).then_some(i64::from(mark_colour)),
        "{version:?}: layer {mark}"
    );
    for (name, colour) in [
        ("CUT", 1),
        ("MARK", 5),
        ("ENGRAVE", 3),
        ("LABEL", 6),
        ("SHEET", 8),
    ] {
        assert!(LAYERS.contains(&(name, colour)));
    }
    for (name, colour) in LAYERS {
        assert_eq!(r["layers"][name], colour as i64, "layer {name} colour");
    }
    let ents = r["entities"].as_array().unwrap();
    let poly = if version == DxfVersion::R2000 {
        "LWPOLYLINE"
    } else {
        "POLYLINE"
    };
    for e in ents {
        assert_eq!(e["color"], 256, "entity not BYLAYER: {e}");
        let t = e["type"].as_str().unwrap();
        assert!(
            t == poly || t == "TEXT" || t == "INSERT",
            "unexpected entity type {t}"
        );
    }
    let cuts: Vec<Vec<[Real; 2]>> = ents
        .iter()
        .filter(|e| e["layer"] == "CUT")
        .map(|e| {
            assert_eq!(e["closed"], true, "CUT outlines are closed");
            points(&e["points"])
        })
        .collect();
    check_cut_lengths(&layout, &m, gap, &cuts);
    let labels: Vec<&str> = ents
        .iter()
        .filter(|e| e["layer"] == "LABEL")
        .map(|e| e["text"].as_str().unwrap())
        .collect();
    for p in &layout.panels {
        assert!(labels.contains(&p.id.as_str()), "label {} missing", p.id);
    }
    check_engraving(ents, &cuts, settings.engrave_clearance);
    let warned = ents
        .iter()
        .any(|e| e["text"] == "NOT FOR FABRICATION" && e["layer"] == mark);
    assert_eq!(warned, !for_fabrication);
    assert!(
        ents.iter()
            .filter(|e| e["text"]
                .as_str()
                .is_some_and(|t| t.contains("NOT FOR FABRICATION")))
            .all(|e| e["layer"] == mark),
        "the warning lies on its own layer only"
    );
}

fn point_in(p: [Real; 2], poly: &[[Real; 2]]) -> bool {
    let mut inside = false;
    let n = poly.len();
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

fn point_segment(p: [Real; 2], a: [Real; 2], b: [Real; 2]) -> Real {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// Every part's ID is engraved once (its INSERTs, read in x order, spell the LABEL inside the
/// same outline), on layer ENGRAVE, and every engraved stroke lies inside its part at least
/// `clearance` from every cut line (sampled along each stroke segment).
fn check_engraving(ents: &[serde_json::Value], cuts: &[Vec<[Real; 2]>], clearance: Real) {
    let mut spelled: Vec<Vec<(Real, String)>> = vec![Vec::new(); cuts.len()];
    let mut closest = Real::INFINITY;
    for e in ents.iter().filter(|e| e["type"] == "INSERT") {
        assert_eq!(e["layer"], "ENGRAVE");
        let strokes: Vec<Vec<[Real; 2]>> = e["strokes"]
            .as_array()
            .unwrap()
            .iter()
            .map(points)
            .collect();
        for l in e["layers"].as_array().into_iter().flatten() {
            assert_eq!(l, "ENGRAVE", "block strokes on layer ENGRAVE");
        }
        let first = strokes
            .iter()
            .flatten()
            .next()
            .copied()
            .unwrap_or(points(&serde_json::json!([e["at"]]))[0]);
        let holder = cuts
            .iter()
            .position(|c| point_in(first, c))
            .expect("an engraved ID lies inside a CUT outline");
        let cut = &cuts[holder];
        for s in &strokes {
            for w in s.windows(2) {
                for k in 0..=8 {
                    let t = k as Real / 8.0;
                    let p = [
                        w[0][0] + t * (w[1][0] - w[0][0]),
                        w[0][1] + t * (w[1][1] - w[0][1]),
                    ];
                    assert!(point_in(p, cut), "engraved stroke leaves its part");
                    for i in 0..cut.len() {
                        let d = point_segment(p, cut[i], cut[(i + 1) % cut.len()]);
                        closest = closest.min(d);
                    }
                }
            }
        }
        let name = e["block"].as_str().unwrap();
        let token = name
            .strip_prefix("ID_")
            .expect("ID blocks are named ID_<piece>");
        spelled[holder].push((e["at"][0].as_f64().unwrap(), token.to_string()));
    }
    assert!(
        closest >= clearance - 1e-3,
        "an engraved stroke is {closest:.4} from a cut line, less than {clearance}"
    );
    for (k, cut) in cuts.iter().enumerate() {
        let mut pieces = spelled[k].clone();
        pieces.sort_by(|a, b| a.0.total_cmp(&b.0));
        let id: String = pieces.into_iter().map(|p| p.1).collect();
        let labels: Vec<&str> = ents
            .iter()
            .filter(|e| {
                e["layer"] == "LABEL" && point_in(points(&serde_json::json!([e["at"]]))[0], cut)
            })
            .map(|e| e["text"].as_str().unwrap())
            .collect();
        assert_eq!(
            labels,
            vec![id.as_str()],
            "outline {k}: engraved ID and LABEL"
        );
    }
}

#[test]
fn r2000_reads_clean_in_ezdxf() {
    check_ezdxf(DxfVersion::R2000, 0.0, true);
}

#[test]
fn r12_reads_clean_in_ezdxf() {
    check_ezdxf(DxfVersion::R12, 0.0, true);
}

#[test]
fn joint_gap_insets_read_back() {
    check_ezdxf(DxfVersion::R2000, 12.0, false);
    check_ezdxf(DxfVersion::R12, 12.0, false);
}

#[test]
fn dxf_crate_reads_same_lengths() {
    let m = mesh();
    let gap = 6.0;
    let layout = layout_panels(
        &m,
        &FabricationSettings {
            joint_gap: Some(gap),
            ..Default::default()
        },
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    for version in [DxfVersion::R2000, DxfVersion::R12] {
        let path = dir.path().join("p.dxf");
        write_panels_dxf(
            &layout,
            &DxfOptions {
                version,
                ..Default::default()
            },
            &path,
        )
        .unwrap();
        let first = std::fs::read(&path).unwrap();
        write_panels_dxf(
            &layout,
            &DxfOptions {
                version,
                ..Default::default()
            },
            &path,
        )
        .unwrap();
        assert_eq!(
            first,
            std::fs::read(&path).unwrap(),
            "byte-identical output"
        );
        let d = dxf::Drawing::load_file(&path).expect("dxf crate reads the file");
        let mut cuts = Vec::new();
        // Each outline lies in its part's block, which an INSERT places on the sheet.
        for e in d.entities() {
            let dxf::entities::EntityType::Insert(ins) = &e.specific else {
                continue;
            };
            let block = d
                .blocks()
                .find(|b| b.name == ins.name)
                .unwrap_or_else(|| panic!("INSERT of undefined block {}", ins.name));
            let (s, c) = ins.rotation.to_radians().sin_cos();
            let place = |x: Real, y: Real| {
                [
                    ins.location.x + c * x - s * y,
                    ins.location.y + s * x + c * y,
                ]
            };
            for e in block.entities.iter().filter(|e| e.common.layer == "CUT") {
                match &e.specific {
                    dxf::entities::EntityType::LwPolyline(p) => {
                        cuts.push(p.vertices.iter().map(|v| place(v.x, v.y)).collect())
                    }
                    dxf::entities::EntityType::Polyline(p) => cuts.push(
                        p.vertices()
                            .map(|v| place(v.location.x, v.location.y))
                            .collect(),
                    ),
                    other => panic!("unexpected CUT entity {other:?}"),
                }
            }
        }
        check_cut_lengths(&layout, &m, gap, &cuts);
    }
}
