//! Strip unrolling and cutting patterns against known answers, and `strips.dxf` / `strips.csv`
//! re-read from the written files (ezdxf audit, lengths, overlaps, labels).
//!
//! Known answers: strips on a cylinder, a cone and a tangent developable (of a helix) are sampled
//! from their analytic formulas so that every ruling of the polylines is an exact ruling of the
//! surface: then every quad between consecutive rulings is planar, so the flat triangle chain
//! is isometric (the distortion is rounding only), and the flat strip is the exact development
//! of the polyline approximation of the curves. Its lengths are compared with the analytic
//! development of that polyline (to 1e-9) and with the analytic development of the smooth
//! curves (within the chord error of the sampling, stated at each check).

use panelize::export::dxf::DxfOptions;
use panelize::export::strips::{
    STRIP_COLUMNS, write_strip_previews, write_strips_csv, write_strips_dxf,
};
use panelize::fabricate::geometry::{is_simple, point_in_polygon, segments_intersect, signed_area};
use panelize::fabricate::unroll::{
    MarkKind, Side, StripFabrication, StripInput, StripSettings, fabricate_strips,
    triangulate_outline,
};
use panelize::fabricate::{FabricationSettings, verify_layout};
use panelize::math::{Real, Vec2, Vec3};
use std::f64::consts::{PI, TAU};
use std::path::Path;

mod common;

/// Distortion bar for exact developables.
const EXACT: Real = 1e-9;

/// DXF coordinates are written rounded to 1e-4 mm (the cut sheets' precision): positions read
/// back are compared within that.
const FILE_ROUNDING: Real = 1e-4;

fn polyline_length(p: &[Vec3]) -> Real {
    p.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// Cylinder of radius `r` about z: rulings at angles `t0 + k·dt`, between heights z0 and z1.
fn cylinder(id: &str, r: Real, t0: Real, sweep: Real, n: usize, z0: Real, z1: Real) -> StripInput {
    let at = |k: usize, z: Real| {
        let t = t0 + sweep * k as Real / n as Real;
        Vec3::new(r * t.cos(), r * t.sin(), z)
    };
    StripInput {
        id: id.into(),
        a: (0..=n).map(|k| at(k, z0)).collect(),
        b: (0..=n).map(|k| at(k, z1)).collect(),
        marks: None,
    }
}

/// Cone with apex at the origin, axis -z, half-angle `alpha`; curves at slant distances
/// `rho_a < rho_b`, angles `k·sweep/n`.
fn cone(id: &str, alpha: Real, rho_a: Real, rho_b: Real, sweep: Real, n: usize) -> StripInput {
    let g = |k: usize| {
        let t = sweep * k as Real / n as Real;
        Vec3::new(alpha.sin() * t.cos(), alpha.sin() * t.sin(), -alpha.cos())
    };
    StripInput {
        id: id.into(),
        a: (0..=n).map(|k| g(k) * rho_a).collect(),
        b: (0..=n).map(|k| g(k) * rho_b).collect(),
        marks: None,
    }
}

#[test]
fn cylinder_unrolls_to_its_rectangle() {
    // R = 2 m, 90°, 600 mm high, 20,001 rulings: chord error of the sampling
    // (dt²/24 relative) is 1.5e-10.
    let (r, sweep, h, n) = (2000.0, 0.5 * PI, 600.0, 20_000);
    let s = cylinder("S-0", r, 0.3, sweep, n, 100.0, 100.0 + h);
    let settings = StripSettings {
        sheet: FabricationSettings {
            sheet_width: 4000.0,
            sheet_height: 1500.0,
            ..StripSettings::default().sheet
        },
        ..Default::default()
    };
    let f = fabricate_strips(std::slice::from_ref(&s), &settings).unwrap();
    let u = &f.strips[0];
    assert!(
        u.unroll_distortion_max <= EXACT,
        "{}",
        u.unroll_distortion_max
    );
    assert!(u.development_mismatch < 1e-6, "{}", u.development_mismatch);
    assert!(u.developability_max_deg < 1e-9);
    // The polyline's exact development: a rectangle n·2R·sin(dt/2) by h.
    let dt = sweep / n as Real;
    let chord_len = n as Real * 2.0 * r * (0.5 * dt).sin();
    let (a_end, b_end, b0) = (u.flat_a[n], u.flat_b[n], u.flat_b[0]);
    assert!(
        (a_end - Vec2::new(chord_len, 0.0)).norm() < 1e-9 * chord_len,
        "{a_end}"
    );
    assert!(
        (b_end - Vec2::new(chord_len, h)).norm() < 1e-9 * chord_len,
        "{b_end}"
    );
    assert!((b0 - Vec2::new(0.0, h)).norm() < 1e-9 * h);
    // The smooth cylinder: developed length R·θ, within the chord error.
    let chord_error = dt * dt / 24.0;
    assert!((u.length_a / (r * sweep) - 1.0).abs() < chord_error + 1e-12);
    assert!((u.area / (r * sweep * h) - 1.0).abs() < chord_error + 1e-9);
    assert!((u.width_min - h).abs() < 1e-9 && (u.width_max - h).abs() < 1e-9);
    // π R / 2 = 3.14 m fits the 4 m sheet in one piece.
    assert_eq!(u.pieces.len(), 1);
}

#[test]
fn cone_unrolls_to_its_annular_sector() {
    // Half-angle 30°, slant 1000..1400 mm, 120° around the axis, 12,001 rulings.
    let (alpha, ra, rb, sweep, n) = (PI / 6.0, 1000.0, 1400.0, TAU / 3.0, 12_000);
    let s = cone("S-0", alpha, ra, rb, sweep, n);
    let f = fabricate_strips(std::slice::from_ref(&s), &StripSettings::default()).unwrap();
    let u = &f.strips[0];
    assert!(
        u.unroll_distortion_max <= EXACT,
        "{}",
        u.unroll_distortion_max
    );
    assert!(u.development_mismatch < 1e-6);
    assert!(u.developability_max_deg < 1e-9);
    // Flat apex: where the first and last rulings meet.
    let meet = |p0: Vec2, q0: Vec2, p1: Vec2, q1: Vec2| {
        let (d0, d1) = (q0 - p0, q1 - p1);
        let t = (p1 - p0).perp(&d1) / d0.perp(&d1);
        p0 + d0 * t
    };
    let apex = meet(u.flat_a[0], u.flat_b[0], u.flat_a[n], u.flat_b[n]);
    // Polyline development: every a end at radius ra, b end at rb, angle step
    // 2·asin(sin α · sin(dt/2)).
    for k in 0..=n {
        assert!(((u.flat_a[k] - apex).norm() - ra).abs() < 1e-9 * ra);
        assert!(((u.flat_b[k] - apex).norm() - rb).abs() < 1e-9 * rb);
    }
    let dt = sweep / n as Real;
    let step = 2.0 * (alpha.sin() * (0.5 * dt).sin()).asin();
    let (v0, v1) = (u.flat_a[0] - apex, u.flat_a[n] - apex);
    // Clockwise: curve a leaves along +x with the apex below it.
    let flat_angle = -v0.perp(&v1).atan2(v0.dot(&v1));
    assert!((flat_angle - n as Real * step).abs() < 1e-9, "{flat_angle}");
    // Smooth cone: sector angle θ·sin α (2π/3 · 1/2 = π/3), within the chord error dt²/24.
    assert!((flat_angle - sweep * alpha.sin()).abs() < 1e-9 * sweep);
    // Lengths: chord against arc, relative error dt²/24 at most (1.3e-9 here); area: the
    // polygon against the sector, at most a few times that.
    let arc = |rho: Real| rho * sweep * alpha.sin();
    let chord_error = dt * dt / 24.0;
    assert!((u.length_a / arc(ra) - 1.0).abs() < chord_error + 1e-12);
    assert!((u.length_b / arc(rb) - 1.0).abs() < chord_error + 1e-12);
    let sector = 0.5 * (rb * rb - ra * ra) * sweep * alpha.sin();
    assert!(
        (u.area / sector - 1.0).abs() < 4.0 * chord_error + 1e-9,
        "{} vs {sector}",
        u.area
    );
}

#[test]
fn tangent_developable_unrolls_to_tangents_of_a_circle() {
    // Cuspidal edge: the helix c(t) = (r cos t, r sin t, p t), sampled at t_k = k·dt. The
    // discrete tangent developable's ruling k is the line of the edge c_k c_{k+1}; its ends lie
    // at distances sa and sb beyond c_{k+1}. Consecutive rulings meet at c_{k+1}, so each quad
    // is planar. Flat, the helix polygon becomes a regular polygon (same edge ℓ, same turning
    // angle φ), circumradius ℓ / (2 sin(φ/2)); a point at distance s beyond a vertex along the
    // edge line lies at sqrt(ρ² + (ℓ/2 + s)²) from its centre, ρ = ℓ/(2 tan(φ/2)).
    let (r, p, dt, n) = (800.0, 300.0, 2e-3, 3000);
    let (sa, sb) = (150.0, 450.0);
    let c = |k: usize| {
        let t = k as Real * dt;
        Vec3::new(r * t.cos(), r * t.sin(), p * t)
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for k in 0..=n {
        let e = (c(k + 1) - c(k)).normalize();
        a.push(c(k + 1) + e * sa);
        b.push(c(k + 1) + e * sb);
    }
    let s = StripInput {
        id: "S-0".into(),
        a,
        b,
        marks: None,
    };
    let settings = StripSettings {
        sheet: FabricationSettings {
            sheet_width: 8000.0,
            sheet_height: 8000.0,
            ..StripSettings::default().sheet
        },
        ..Default::default()
    };
    let f = fabricate_strips(std::slice::from_ref(&s), &settings).unwrap();
    let u = &f.strips[0];
    assert!(
        u.unroll_distortion_max <= EXACT,
        "{}",
        u.unroll_distortion_max
    );
    assert!(u.development_mismatch < 1e-6);
    assert!(
        u.developability_max_deg < 1e-9,
        "{}",
        u.developability_max_deg
    );
    let ell = (c(1) - c(0)).norm();
    let (e0, e1) = ((c(1) - c(0)).normalize(), (c(2) - c(1)).normalize());
    let phi = e0.cross(&e1).norm().atan2(e0.dot(&e1));
    let apothem = ell / (2.0 * (0.5 * phi).tan());
    let radius = |s: Real| (apothem * apothem + (0.5 * ell + s) * (0.5 * ell + s)).sqrt();
    // Flat centre: the circumcentre of three flat a ends.
    let circumcentre = |p: Vec2, q: Vec2, w: Vec2| {
        let d = 2.0 * (p.x * (q.y - w.y) + q.x * (w.y - p.y) + w.x * (p.y - q.y));
        let (pp, qq, ww) = (p.norm_squared(), q.norm_squared(), w.norm_squared());
        Vec2::new(
            (pp * (q.y - w.y) + qq * (w.y - p.y) + ww * (p.y - q.y)) / d,
            (pp * (w.x - q.x) + qq * (p.x - w.x) + ww * (q.x - p.x)) / d,
        )
    };
    let o = circumcentre(u.flat_a[0], u.flat_a[n / 2], u.flat_a[n]);
    for k in (0..=n).step_by(7) {
        assert!(((u.flat_a[k] - o).norm() - radius(sa)).abs() < 1e-7 * radius(sa));
        assert!(((u.flat_b[k] - o).norm() - radius(sb)).abs() < 1e-7 * radius(sb));
    }
    // Flat angle between consecutive a ends is the 3D turning angle φ (clockwise, as above).
    let (v0, v1) = (u.flat_a[0] - o, u.flat_a[1] - o);
    assert!((-v0.perp(&v1).atan2(v0.dot(&v1)) - phi).abs() < 1e-9);
    // Smooth limit: the helix's curvature radius (r² + p²)/r, within the sampling error O(dt²).
    let rho_smooth = (r * r + p * p) / r;
    assert!((ell / (2.0 * (0.5 * phi).sin()) - rho_smooth).abs() < 1e-5 * rho_smooth);
}

#[test]
fn cone_beyond_a_full_turn_is_split_minimally() {
    // Half-angle 60° (sin = 0.866): 3 turns around the axis develop to 2.6 full turns, so the
    // fewest pieces without self-overlap are 3 (each below one flat turn). The sheet is large
    // enough that its size never decides.
    let (alpha, ra, rb, n) = (PI / 3.0, 600.0, 800.0, 900);
    let s = cone("S-7", alpha, ra, rb, 3.0 * TAU, n);
    let settings = StripSettings {
        sheet: FabricationSettings {
            sheet_width: 10_000.0,
            sheet_height: 10_000.0,
            ..StripSettings::default().sheet
        },
        ..Default::default()
    };
    let f = fabricate_strips(std::slice::from_ref(&s), &settings).unwrap();
    let flat_turns = 3.0 * alpha.sin();
    assert_eq!(f.pieces.len(), flat_turns.ceil() as usize);
    let u = &f.strips[0];
    assert!(u.unroll_distortion_max <= EXACT);
    for (k, &pi) in u.pieces.iter().enumerate() {
        let piece = &f.pieces[pi];
        assert_eq!(piece.id, format!("S-7-{}", k + 1));
        let outline = u.outline(piece.start, piece.end);
        assert!(is_simple(&outline), "{} overlaps itself", piece.id);
        // Greedy: one more ruling would overlap (the piece spans almost a full flat turn).
        if piece.end < n {
            assert!(triangulate_outline(&u.outline(piece.start, piece.end + 1)).is_none());
            assert!(!is_simple(&u.outline(piece.start, piece.end + 1)));
        }
    }
    // The whole development overlaps itself.
    assert!(triangulate_outline(&u.outline(0, n)).is_none());
    verify_layout(&f.layout).unwrap();
}

/// A stack of strips sharing curves: three cylinder strips one above the other (S-0..S-2, the
/// b curve of one is the a curve of the next), a long one split to fit the sheet (S-3) and two
/// cone strips sharing a curve (S-4, S-5).
fn stack() -> Vec<StripInput> {
    let mut v: Vec<StripInput> = (0..3)
        .map(|k| {
            cylinder(
                &format!("S-{k}"),
                2500.0,
                0.0,
                1.1,
                220,
                k as Real * 350.0,
                (k + 1) as Real * 350.0,
            )
        })
        .collect();
    v.push(cylinder("S-3", 4000.0, 0.0, 2.3, 300, 0.0, 420.0));
    v.push(cone("S-4", 0.9, 2000.0, 2300.0, 1.6, 160));
    v.push(cone("S-5", 0.9, 2300.0, 2650.0, 1.6, 160));
    v
}

const SCRIPT: &str = r#"
import json, sys
import ezdxf
from ezdxf.disassemble import recursive_decompose
doc = ezdxf.readfile(sys.argv[1])
a = doc.audit()
out = {"errors": [str(e.message) for e in a.errors], "fixes": [str(e.message) for e in a.fixes],
       "linetypes": [l.dxf.name for l in doc.linetypes], "entities": []}
# Every part is a block: its entities exploded into place, as CAM reads them.
for e in recursive_decompose(doc.modelspace()):
    d = {"type": e.dxftype(), "layer": e.dxf.layer, "linetype": e.dxf.get("linetype", "BYLAYER")}
    if e.dxftype() == "LWPOLYLINE":
        d["points"] = [list(p) for p in e.get_points("xy")]
        d["closed"] = bool(e.closed)
    elif e.dxftype() == "POLYLINE":
        d["points"] = [[v.dxf.location.x, v.dxf.location.y] for v in e.vertices]
        d["closed"] = bool(e.is_closed)
    elif e.dxftype() == "TEXT":
        d["text"] = e.dxf.text
        d["at"] = [e.dxf.insert.x, e.dxf.insert.y]
        d["height"] = e.dxf.height
        d["rotation"] = e.dxf.get("rotation", 0.0)
    out["entities"].append(d)
print(json.dumps(out))
"#;

fn ezdxf(path: &Path) -> Option<serde_json::Value> {
    let out = common::python_with(&["ezdxf"])?
        .arg("-c")
        .arg(SCRIPT)
        .arg(path)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "ezdxf: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).unwrap())
}

fn pts(v: &serde_json::Value) -> Vec<Vec2> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| Vec2::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

fn path_length(p: &[Vec2]) -> Real {
    p.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// Polylines and texts of one layer.
fn layer<'a>(r: &'a serde_json::Value, name: &str) -> Vec<&'a serde_json::Value> {
    r["entities"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["layer"] == name)
        .collect()
}

fn check_written(f: &StripFabrication, inputs: &[StripInput], seam: Real, dir: &Path) {
    let path = dir.join("strips.dxf");
    write_strips_dxf(f, &DxfOptions::default(), &path).unwrap();
    let Some(r) = ezdxf(&path) else {
        return;
    };
    assert_eq!(r["errors"].as_array().unwrap().len(), 0, "{}", r["errors"]);
    assert_eq!(r["fixes"].as_array().unwrap().len(), 0, "{}", r["fixes"]);
    assert!(
        r["linetypes"]
            .as_array()
            .unwrap()
            .iter()
            .any(|l| l == "DASHED")
    );

    let cuts: Vec<Vec<Vec2>> = layer(&r, "CUT")
        .iter()
        .map(|e| {
            assert!(e["closed"].as_bool().unwrap());
            pts(&e["points"])
        })
        .collect();
    assert_eq!(cuts.len(), f.pieces.len());
    let sheets: Vec<(Vec2, Vec2)> = layer(&r, "SHEET")
        .iter()
        .filter(|e| e["type"] == "LWPOLYLINE" && e["closed"].as_bool().unwrap())
        .map(|e| {
            let p = pts(&e["points"]);
            (p[0], p[2])
        })
        .collect();
    assert_eq!(sheets.len(), f.layout.sheets.len());
    let margin = f.settings.sheet.margin;
    // Each CUT outline: simple (no self-overlap), inside one sheet's margin.
    let mut sheet_of = Vec::new();
    for c in &cuts {
        assert!(is_simple(c), "a CUT outline overlaps itself");
        assert!(signed_area(c) > 0.0);
        let k = sheets
            .iter()
            .position(|(lo, hi)| {
                c.iter().all(|p| {
                    p.x >= lo.x + margin - FILE_ROUNDING
                        && p.y >= lo.y + margin - FILE_ROUNDING
                        && p.x <= hi.x - margin + FILE_ROUNDING
                        && p.y <= hi.y - margin + FILE_ROUNDING
                })
            })
            .expect("every part lies inside a sheet's margin");
        sheet_of.push(k);
    }
    // No two parts overlap: no edge crossings, no containment.
    for i in 0..cuts.len() {
        for j in (i + 1)..cuts.len() {
            if sheet_of[i] != sheet_of[j] {
                continue;
            }
            let (p, q) = (&cuts[i], &cuts[j]);
            for a in 0..p.len() {
                for b in 0..q.len() {
                    assert!(
                        !segments_intersect(
                            &p[a],
                            &p[(a + 1) % p.len()],
                            &q[b],
                            &q[(b + 1) % q.len()]
                        ),
                        "parts {i} and {j} overlap"
                    );
                }
            }
            assert!(!point_in_polygon(&p[0], q) && !point_in_polygon(&q[0], p));
        }
    }
    // Outline lengths re-measured from the file against the 3D boundary lengths: the outline
    // is curve a (first rulings+1 corners), then curve b backwards. With a seam allowance
    // the nominal outline is on MARK as a closed polyline; the CUT outline is measured then.
    let nominal: Vec<Vec<Vec2>> = if seam > 0.0 {
        layer(&r, "MARK")
            .iter()
            .filter(|e| e["closed"].as_bool() == Some(true))
            .map(|e| pts(&e["points"]))
            .collect()
    } else {
        cuts.clone()
    };
    assert_eq!(nominal.len(), f.pieces.len());
    let mut per_strip = vec![(0.0, 0.0); inputs.len()];
    let mut labels_seen = 0;
    let texts = layer(&r, "LABEL");
    let engraved = layer(&r, "ENGRAVE");
    for o in &nominal {
        let placed = f
            .layout
            .placements
            .iter()
            .find(|pl| {
                (pl.apply(&f.layout.panels[pl.panel].outline[0]) - o[0]).norm() < FILE_ROUNDING
            })
            .expect("an outline matches a placed piece");
        let piece = &f.pieces[placed.panel];
        let m = piece.end - piece.start + 1;
        assert_eq!(o.len(), 2 * m);
        let (la, lb) = (path_length(&o[..m]), path_length(&o[m..]));
        let input = &inputs[piece.strip];
        let (wa, wb) = (
            polyline_length(&input.a[piece.start..=piece.end]),
            polyline_length(&input.b[piece.start..=piece.end]),
        );
        assert!((la - wa).abs() <= 1e-4 * wa, "{}: a {la} vs {wa}", piece.id);
        assert!((lb - wb).abs() <= 1e-4 * wb, "{}: b {lb} vs {wb}", piece.id);
        per_strip[piece.strip].0 += la;
        per_strip[piece.strip].1 += lb;
        // Its ID: the TEXT and every engraved stroke inside this outline, crossing no CUT line.
        let text = texts
            .iter()
            .find(|t| t["text"] == piece.id.as_str())
            .unwrap_or_else(|| panic!("{} has a label", piece.id));
        let at = pts(&serde_json::json!([text["at"]]))[0];
        assert!(point_in_polygon(&at, o), "{}: label outside", piece.id);
        labels_seen += 1;
    }
    assert_eq!(labels_seen, f.pieces.len());
    for (k, input) in inputs.iter().enumerate() {
        let (wa, wb) = (polyline_length(&input.a), polyline_length(&input.b));
        assert!((per_strip[k].0 - wa).abs() <= 1e-4 * wa);
        assert!((per_strip[k].1 - wb).abs() <= 1e-4 * wb);
    }
    // Engraved strokes lie inside exactly one nominal outline and cross no CUT line.
    assert!(!engraved.is_empty());
    for e in &engraved {
        let s = pts(&e["points"]);
        let holder = nominal
            .iter()
            .filter(|o| s.iter().all(|p| point_in_polygon(p, o)))
            .count();
        assert_eq!(holder, 1, "an engraved stroke outside its part");
        for c in &cuts {
            for w in s.windows(2) {
                for k in 0..c.len() {
                    assert!(!segments_intersect(
                        &w[0],
                        &w[1],
                        &c[k],
                        &c[(k + 1) % c.len()]
                    ));
                }
            }
        }
    }
    // Bend lines: DASHED on BEND, one per ruling mark, and no other kind of line there.
    assert!(
        layer(&r, "BEND").iter().all(|e| e["linetype"] == "DASHED"),
        "only bend lines on BEND"
    );
    assert!(
        layer(&r, "MARK").iter().all(|e| e["linetype"] != "DASHED"),
        "no bend line left on MARK"
    );
    let dashed = layer(&r, "BEND")
        .iter()
        .filter(|e| e["linetype"] == "DASHED")
        .count();
    let ruling_marks: usize = f
        .pieces
        .iter()
        .map(|p| {
            p.marks
                .iter()
                .filter(|m| matches!(m.kind, MarkKind::Ruling { .. }))
                .count()
        })
        .sum();
    assert!(ruling_marks > 0);
    assert_eq!(dashed, ruling_marks);
}

#[test]
fn strips_dxf_and_csv_read_back() {
    let inputs = stack();
    let settings = StripSettings::default();
    let f = fabricate_strips(&inputs, &settings).unwrap();
    verify_layout(&f.layout).unwrap();
    // S-3 is 9.2 m long on a 4 m sheet: split into 3.
    assert_eq!(f.strips[3].pieces.len(), 3);
    for s in &f.strips {
        assert!(s.unroll_distortion_max <= EXACT, "{}", s.id);
    }
    let dir = tempfile::tempdir().unwrap();
    check_written(&f, &inputs, 0.0, dir.path());

    // Match marks: the same arc lengths and 3D points on both sides of every shared curve, at
    // both ends and at most 500 mm apart.
    for (lower, upper) in [(0, 1), (1, 2), (4, 5)] {
        let marks = |k: usize, side: Side| {
            let mut v: Vec<(Real, Vec3)> = f.strips[k]
                .pieces
                .iter()
                .flat_map(|&p| f.pieces[p].marks.iter())
                .filter_map(|m| match m.kind {
                    MarkKind::Match {
                        side: s,
                        arc_mm,
                        at,
                    } if s == side => Some((arc_mm, at)),
                    _ => None,
                })
                .collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-9);
            v
        };
        let (below, above) = (marks(lower, Side::B), marks(upper, Side::A));
        assert_eq!(below.len(), above.len());
        for (p, q) in below.iter().zip(&above) {
            assert!((p.0 - q.0).abs() < 1e-9 && (p.1 - q.1).norm() < 1e-9);
        }
        let total = polyline_length(&inputs[upper].a);
        assert!(below[0].0.abs() < 1e-9 && (below.last().unwrap().0 - total).abs() < 1e-6);
        assert!(below.windows(2).all(|w| w[1].0 - w[0].0 <= 500.0 + 1e-9));
    }

    // strips.csv: header, one row per strip, figures as computed at shop precision (0.01 mm,
    // 0.01 mm², 0.001°).
    let csv_path = dir.path().join("strips.csv");
    write_strips_csv(&f, true, &csv_path).unwrap();
    let mut rd = csv::Reader::from_path(&csv_path).unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header, STRIP_COLUMNS);
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), inputs.len());
    for (row, s) in rows.iter().zip(&f.strips) {
        assert_eq!(&row[0], s.id.as_str());
        let num = |k: usize| row[k].parse::<Real>().unwrap();
        let want_len = 0.5 * (s.length_a + s.length_b);
        assert!((num(1) - want_len).abs() <= 0.005 + 1e-9 * want_len);
        assert!((num(2) - s.area).abs() <= 0.005 + 1e-9 * s.area);
        assert!(num(3) == 0.0 && num(4) <= EXACT && num(5) == 0.0);
        for (k, v) in [(1, want_len), (8, s.length_a), (9, s.length_b)] {
            assert_eq!(row[k].to_string(), format!("{v:.2}"), "column {k}");
        }
        assert_eq!(row[6].parse::<usize>().unwrap(), s.pieces.len());
        assert_eq!(row[7].split(';').count(), s.pieces.len());
        let bends: Vec<&str> = row[16].split(';').collect();
        assert_eq!(row[15].split(';').count(), bends.len());
    }
    // A bend line of a cylinder strip carries the folds of the 10 rulings nearest to it:
    // 10 · 1.1 / 220 rad (positive: a ridge seen from outside).
    let bend = rows[0][16]
        .split(';')
        .nth(1)
        .unwrap()
        .parse::<Real>()
        .unwrap();
    assert!(
        (bend - (10.0 * 1.1 / 220.0 as Real).to_degrees()).abs() <= 0.0005 + 1e-9,
        "{bend}"
    );

    // Previews: one per sheet.
    let written = write_strip_previews(&f, 800, dir.path()).unwrap();
    assert_eq!(written.len(), f.layout.sheets.len());
    assert!(std::fs::read(&written[0]).unwrap().starts_with(b"\x89PNG"));
}

#[test]
fn seam_allowance_offsets_the_cut() {
    let inputs = vec![
        cylinder("S-0", 2500.0, 0.0, 0.8, 80, 0.0, 400.0),
        cone("S-1", 0.9, 2000.0, 2300.0, 1.0, 80),
    ];
    let settings = StripSettings {
        seam_allowance: 12.0,
        ..Default::default()
    };
    let f = fabricate_strips(&inputs, &settings).unwrap();
    let (w, h) = (f.strips[0].length_a, 400.0);
    let rect = &f.layout.panels[0];
    assert!((rect.area - (w + 24.0) * (h + 24.0)).abs() < 1e-6 * rect.area);
    for (panel, s) in f.layout.panels.iter().zip(&f.strips) {
        // Offset by d: area grows by about perimeter · d (plus the corners).
        let nominal = signed_area(&panel.outline);
        assert!((nominal - s.area).abs() < 1e-6 * s.area);
        let grow = panel.area - nominal;
        let perimeter = panelize::fabricate::geometry::perimeter(&panel.outline);
        assert!((grow / (perimeter * 12.0) - 1.0).abs() < 0.02, "{grow}");
    }
    let dir = tempfile::tempdir().unwrap();
    check_written(&f, &inputs, 12.0, dir.path());
}

#[test]
fn bad_strips_are_named() {
    let mut s = cylinder("S-4", 1000.0, 0.0, 0.5, 10, 0.0, 200.0);
    s.b[7] = Vec3::new(Real::NAN, 0.0, 0.0);
    let e = fabricate_strips(&[s], &StripSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("strip S-4, ruling 7"), "{e}");
    let mut s = cylinder("S-9", 1000.0, 0.0, 0.5, 10, 0.0, 200.0);
    s.a.push(Vec3::zeros());
    let e = fabricate_strips(&[s], &StripSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("strip S-9") && e.contains("12 points"), "{e}");
    // A single quad wider than the sheet.
    let s = cylinder("S-2", 1000.0, 0.0, 0.5, 10, 0.0, 5000.0);
    let e = fabricate_strips(&[s], &StripSettings::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("strip S-2") && e.contains("rulings 0 and 1"),
        "{e}"
    );
}

#[test]
fn r12_and_not_for_fabrication_read_clean() {
    use panelize::export::dxf::{DxfVersion, NOT_FOR_FABRICATION};
    let inputs = stack();
    let f = fabricate_strips(&inputs, &StripSettings::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for (name, version, for_fabrication) in [
        ("r12.dxf", DxfVersion::R12, true),
        ("marked.dxf", DxfVersion::R2000, false),
    ] {
        let path = dir.path().join(name);
        let options = DxfOptions {
            version,
            for_fabrication,
            ..Default::default()
        };
        write_strips_dxf(&f, &options, &path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.contains(NOT_FOR_FABRICATION), !for_fabrication);
        let Some(r) = ezdxf(&path) else {
            return;
        };
        assert_eq!(
            r["errors"].as_array().unwrap().len(),
            0,
            "{name}: {}",
            r["errors"]
        );
        assert_eq!(
            r["fixes"].as_array().unwrap().len(),
            0,
            "{name}: {}",
            r["fixes"]
        );
        let cuts = layer(&r, "CUT").len();
        assert_eq!(cuts, f.pieces.len(), "{name}");
        let dashed = layer(&r, "BEND")
            .iter()
            .filter(|e| e["linetype"] == "DASHED")
            .count();
        assert!(dashed > 0, "{name}");
    }
}

/// Engraved strip IDs keep `fabrication.engrave_clearance` from every cut line, re-measured from
/// the written DXF; a strip too narrow for its ID at that clearance is cut without one, and
/// `unlabelled_pieces` names it (the run's report warns with those names).
#[test]
fn strip_ids_keep_the_engraving_clearance_or_are_named() {
    // 2 m long cylinder strips, 300 mm and 35 mm high (35 < 2 × 15 mm + the 5 mm letters).
    let inputs = vec![
        cylinder("S-0", 3000.0, 0.0, 2000.0 / 3000.0, 200, 0.0, 300.0),
        cylinder("S-1", 3000.0, 0.0, 2000.0 / 3000.0, 200, 400.0, 435.0),
    ];
    let settings = StripSettings::default();
    let clearance = settings.sheet.engrave_clearance;
    assert_eq!(clearance, 15.0);
    let f = fabricate_strips(&inputs, &settings).unwrap();
    assert_eq!(
        panelize::export::strips::unlabelled_pieces(&f),
        vec!["S-1".to_string()]
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("strips.dxf");
    write_strips_dxf(&f, &DxfOptions::default(), &path).unwrap();
    let (engraved, least) = common::assert_engraving_clearance(&path, clearance, "strips");
    assert!(
        engraved > 0 && least >= clearance - 1e-3,
        "{engraved} {least}"
    );
    let labels = common::read_dxf_texts(&path, "LABEL");
    assert!(labels.iter().any(|(t, _)| t == "S-0"));
    assert!(labels.iter().all(|(t, _)| t != "S-1"));
}
