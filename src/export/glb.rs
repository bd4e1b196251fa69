//! `model.glb`: binary glTF 2.0 of a model as a plain list of parts, each a set of triangles
//! with an ID and one value per figure, for the report's 3D viewer and any glTF viewer.
//!
//! Format only: the parts come triangulated, in millimetres. The file holds one mesh with one
//! triangle primitive; every triangle has its own three vertices (flat shading), with the
//! attributes `POSITION` (metres, as glTF expects), `NORMAL` (the part's unit normal) and
//! `_PART` (the 0-based part index, as a float). The part list and the figures are in the
//! file's top-level `extras.panelize`:
//!
//! ```json
//! {"unit": "m", "figures": [{"name": "planarity", "unit": "", "min": .., "max": ..}],
//!  "parts": [{"id": "P-0-0", "first_index": 0, "index_count": 6, "figures": [1.2e-9]}]}
//! ```
//!
//! `figures` of a part are in the order of the figure list, `null` where the part has no
//! value. The same input gives the same bytes.
//!
//! The positions keep the model's axes (z up); the scene's one node turns them into glTF's
//! own frame, +Y up, with the matrix [`Z_UP_TO_Y_UP`]: a model point `(x, y, z)` is shown at
//! `(x, z, −y)`, so the roof stands on the ground of any glTF viewer, seen from the front
//! (model −y) with x to the right. A model that is not for fabrication says so in
//! `asset.extras` (`{"for_fabrication": false, "warning": ..}`) and in the node's name.

use crate::export::marking::{self, Marking};
use crate::math::{Real, Vec3};
use serde::Serialize;

/// The node matrix (column-major, as glTF stores it) that turns the model's z-up coordinates
/// into glTF's y-up frame: x stays, z becomes +Y and y becomes −Z (a quarter turn about x).
pub const Z_UP_TO_Y_UP: [f32; 16] = [
    1.0, 0.0, 0.0, 0.0, //
    0.0, 0.0, -1.0, 0.0, //
    0.0, 1.0, 0.0, 0.0, //
    0.0, 0.0, 0.0, 1.0,
];

/// `glTF` in little-endian: the file's magic number.
pub const MAGIC: u32 = 0x4654_6C67;
/// Chunk type of the JSON chunk (`JSON`).
pub const CHUNK_JSON: u32 = 0x4E4F_534A;
/// Chunk type of the binary chunk (`BIN\0`).
pub const CHUNK_BIN: u32 = 0x004E_4942;

/// A figure the parts carry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Figure {
    /// Figure name, as in `report.json` (e.g. `planarity`, `beam_twist_deg`).
    pub name: String,
    /// Unit for people (`mm`, `°`, `rad`, empty for ratios).
    pub unit: String,
}

/// One part of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// Part ID as in the schedules (`P-3-4`, `S-2`, ...).
    pub id: String,
    /// The part's surface as triangles, model coordinates in mm.
    pub triangles: Vec<[Vec3; 3]>,
    /// One value per [`Model::figures`] entry; non-finite values are written as `null`.
    pub figures: Vec<Real>,
}

/// A model as the viewer reads it: figures and parts.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Model {
    pub figures: Vec<Figure>,
    pub parts: Vec<Part>,
    /// Whether the run's files are for fabrication (written into `asset.extras` when not).
    pub marking: Marking,
}

#[derive(Serialize)]
struct FigureInfo<'a> {
    name: &'a str,
    unit: &'a str,
    min: Option<Real>,
    max: Option<Real>,
}

#[derive(Serialize)]
struct PartInfo<'a> {
    id: &'a str,
    first_index: usize,
    index_count: usize,
    figures: Vec<Option<Real>>,
}

#[derive(Serialize)]
struct Extras<'a> {
    unit: &'static str,
    figures: Vec<FigureInfo<'a>>,
    parts: Vec<PartInfo<'a>>,
}

/// Unit normal of a triangle fan's area, `None` when it has no area.
fn normal_of(triangles: &[[Vec3; 3]]) -> Option<Vec3> {
    let n: Vec3 = triangles
        .iter()
        .map(|[a, b, c]| (b - a).cross(&(c - a)))
        .fold(Vec3::zeros(), |s, v| s + v);
    let len = n.norm();
    (len > 0.0 && len.is_finite()).then(|| n / len)
}

fn push_f32(bin: &mut Vec<u8>, v: Real) {
    bin.extend_from_slice(&(v as f32).to_le_bytes());
}

fn pad(bytes: &mut Vec<u8>, with: u8) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(with);
    }
}

/// The model as a binary glTF 2.0 file.
pub fn glb(model: &Model) -> Vec<u8> {
    let tris: usize = model.parts.iter().map(|p| p.triangles.len()).sum();
    let n_vertices = 3 * tris;
    let mut positions = Vec::with_capacity(12 * n_vertices);
    let mut normals = Vec::with_capacity(12 * n_vertices);
    let mut part_ids = Vec::with_capacity(4 * n_vertices);
    let mut indices = Vec::with_capacity(4 * n_vertices);
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    let mut parts = Vec::with_capacity(model.parts.len());
    let mut vertex = 0u32;
    for (k, part) in model.parts.iter().enumerate() {
        let n = normal_of(&part.triangles).unwrap_or_else(Vec3::z);
        let first_index = vertex as usize;
        for t in &part.triangles {
            for p in t {
                let m = [p.x / 1000.0, p.y / 1000.0, p.z / 1000.0];
                for (c, v) in m.iter().enumerate() {
                    // Bounds of the values as stored (f32), so a reader's check is exact.
                    let f = if v.is_finite() { *v as f32 } else { 0.0 };
                    lo[c] = lo[c].min(f);
                    hi[c] = hi[c].max(f);
                    positions.extend_from_slice(&f.to_le_bytes());
                    push_f32(&mut normals, n[c]);
                }
                push_f32(&mut part_ids, k as Real);
                indices.extend_from_slice(&vertex.to_le_bytes());
                vertex += 1;
            }
        }
        parts.push(PartInfo {
            id: &part.id,
            first_index,
            index_count: vertex as usize - first_index,
            figures: (0..model.figures.len())
                .map(|f| part.figures.get(f).copied().filter(|v| v.is_finite()))
                .collect(),
        });
    }
    if n_vertices == 0 {
        lo = [0.0; 3];
        hi = [0.0; 3];
    }
    let figures = model
        .figures
        .iter()
        .enumerate()
        .map(|(f, fig)| {
            let values = parts.iter().filter_map(|p| p.figures[f]);
            FigureInfo {
                name: &fig.name,
                unit: &fig.unit,
                min: values.clone().reduce(Real::min),
                max: values.reduce(Real::max),
            }
        })
        .collect();
    let extras = Extras {
        unit: "m",
        figures,
        parts,
    };

    // One buffer: positions, normals, part indices, triangle indices, each 4-byte aligned.
    let views = [
        (positions.len(), Some(34962)),
        (normals.len(), Some(34962)),
        (part_ids.len(), Some(34962)),
        (indices.len(), Some(34963)),
    ];
    let mut offset = 0;
    let mut buffer_views = Vec::new();
    for (len, target) in views {
        let mut v = serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": len});
        if let Some(t) = target {
            v["target"] = t.into();
        }
        buffer_views.push(v);
        offset += len;
    }
    let bin_len = offset;
    // The part list is serialised straight from its structs: through a `serde_json::Value`
    // it cost a map per part, most of the file's time on large models.
    #[derive(Serialize)]
    struct PanelizeExtras<'a> {
        panelize: &'a Extras<'a>,
    }
    #[derive(Serialize)]
    struct Gltf<'a> {
        asset: serde_json::Value,
        scene: usize,
        scenes: serde_json::Value,
        nodes: serde_json::Value,
        extras: PanelizeExtras<'a>,
        #[serde(flatten)]
        geometry: serde_json::Map<String, serde_json::Value>,
    }
    let name = match model.marking {
        Marking::ForFabrication => "model".to_string(),
        Marking::NotForFabrication => format!("model {}", marking::NOT_FOR_FABRICATION),
    };
    let mut nodes = serde_json::json!([{"name": name, "matrix": Z_UP_TO_Y_UP}]);
    let mut asset = serde_json::json!({
        "version": "2.0",
        "generator": concat!("panelize ", env!("CARGO_PKG_VERSION"))
    });
    if !model.marking.for_fabrication() {
        asset["extras"] = serde_json::json!({
            "for_fabrication": false,
            "warning": marking::WARNING,
        });
    }
    let mut geometry = serde_json::Map::new();
    // glTF forbids empty primitives and accessors: an empty model is a node without a mesh.
    if n_vertices > 0 {
        nodes[0]["mesh"] = 0.into();
        geometry.insert(
            "meshes".into(),
            serde_json::json!([{"name": "parts", "primitives": [{
                "attributes": {"POSITION": 0, "NORMAL": 1, "_PART": 2},
                "indices": 3,
                "mode": 4
            }]}]),
        );
        geometry.insert(
            "buffers".into(),
            serde_json::json!([{"byteLength": bin_len}]),
        );
        geometry.insert("bufferViews".into(), buffer_views.into());
        geometry.insert(
            "accessors".into(),
            serde_json::json!([
                {"bufferView": 0, "componentType": 5126, "count": n_vertices, "type": "VEC3",
                 "min": lo, "max": hi},
                {"bufferView": 1, "componentType": 5126, "count": n_vertices, "type": "VEC3"},
                {"bufferView": 2, "componentType": 5126, "count": n_vertices, "type": "SCALAR",
                 "min": [0.0], "max": [(model.parts.len().max(1) - 1) as f32]},
                {"bufferView": 3, "componentType": 5125, "count": n_vertices, "type": "SCALAR",
                 "min": [0], "max": [n_vertices - 1]},
            ]),
        );
    }
    let json = Gltf {
        asset,
        scene: 0,
        scenes: serde_json::json!([{"nodes": [0]}]),
        nodes,
        extras: PanelizeExtras { panelize: &extras },
        geometry,
    };
    let mut json = serde_json::to_vec(&json).expect("glTF JSON serialises");
    pad(&mut json, b' ');
    // The binary chunk is copied straight into the file (every view is 4-byte aligned).
    let padded_bin = bin_len.next_multiple_of(4);
    let total = 12 + 8 + json.len() + if bin_len == 0 { 0 } else { 8 + padded_bin };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&MAGIC.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&json);
    if bin_len > 0 {
        out.extend_from_slice(&(padded_bin as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        for view in [&positions, &normals, &part_ids, &indices] {
            out.extend_from_slice(view);
        }
        pad(&mut out, 0);
    }
    out
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    let mut out = Vec::with_capacity(bytes.len().div_ceil(3) * 4);
    base64_into(bytes, &mut out);
    String::from_utf8(out).expect("base64 is ASCII")
}

/// Appends the base64 of `bytes` to `out`: four bytes per three whole input bytes at once,
/// the padded tail last (a model's GLB is tens of megabytes).
fn base64_into(bytes: &[u8], out: &mut Vec<u8>) {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let sextet = |n: u32, k: u32| ABC[((n >> (18 - 6 * k)) & 63) as usize];
    let whole = bytes.chunks_exact(3);
    let tail = whole.remainder();
    for c in whole {
        let n = (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2]);
        out.extend_from_slice(&[sextet(n, 0), sextet(n, 1), sextet(n, 2), sextet(n, 3)]);
    }
    if !tail.is_empty() {
        let b1 = tail.get(1).copied().unwrap_or(0);
        let n = (u32::from(tail[0]) << 16) | (u32::from(b1) << 8);
        for k in 0..4 {
            out.push(if k as usize <= tail.len() {
                sextet(n, k)
            } else {
                b'='
            });
        }
    }
}

/// `model.js`: the GLB as a base64 string in `window.PANELIZE_MODEL_GLB`, which the report's
/// viewer loads with a `<script>` tag (a page opened over `file://` may not `fetch` a file
/// beside it, but may run a script beside it).
pub fn model_js(glb: &[u8]) -> String {
    const HEAD: &str = "window.PANELIZE_MODEL_GLB = \"";
    const TAIL: &str = "\";\n";
    let mut s = Vec::with_capacity(glb.len().div_ceil(3) * 4 + HEAD.len() + TAIL.len());
    s.extend_from_slice(HEAD.as_bytes());
    base64_into(glb, &mut s);
    s.extend_from_slice(TAIL.as_bytes());
    String::from_utf8(s).expect("model.js is ASCII")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A GLB read back: header fields, the JSON chunk parsed, the BIN chunk.
    struct Read {
        version: u32,
        length: u32,
        json: serde_json::Value,
        bin: Vec<u8>,
    }

    fn u32_at(b: &[u8], at: usize) -> u32 {
        u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
    }

    fn read(b: &[u8]) -> Read {
        assert!(b.len() >= 20, "GLB shorter than its header");
        assert_eq!(u32_at(b, 0), MAGIC);
        let length = u32_at(b, 8);
        assert_eq!(length as usize, b.len(), "header length is the file length");
        let json_len = u32_at(b, 12) as usize;
        assert_eq!(u32_at(b, 16), CHUNK_JSON, "first chunk is JSON");
        assert_eq!(json_len % 4, 0, "JSON chunk padded to 4 bytes");
        let json: serde_json::Value = serde_json::from_slice(&b[20..20 + json_len]).unwrap();
        let mut bin = Vec::new();
        let at = 20 + json_len;
        if at < b.len() {
            let bin_len = u32_at(b, at) as usize;
            assert_eq!(u32_at(b, at + 4), CHUNK_BIN, "second chunk is BIN");
            assert_eq!(bin_len % 4, 0);
            assert_eq!(at + 8 + bin_len, b.len(), "BIN chunk ends the file");
            bin = b[at + 8..].to_vec();
        }
        Read {
            version: u32_at(b, 4),
            length,
            json,
            bin,
        }
    }

    /// The f32 values of accessor `a`.
    fn floats(r: &Read, a: usize) -> Vec<f32> {
        let acc = &r.json["accessors"][a];
        let view = &r.json["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
        let off = view["byteOffset"].as_u64().unwrap() as usize;
        let len = view["byteLength"].as_u64().unwrap() as usize;
        assert!(off + len <= r.bin.len(), "buffer view inside the BIN chunk");
        assert_eq!(off % 4, 0, "buffer view aligned");
        r.bin[off..off + len]
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn u32s(r: &Read, a: usize) -> Vec<u32> {
        floats(r, a).into_iter().map(f32::to_bits).collect()
    }

    fn sample() -> Model {
        let v = |x, y, z| Vec3::new(x, y, z);
        let quad = |x0: Real| {
            vec![
                [
                    v(x0, 0.0, 0.0),
                    v(x0 + 1000.0, 0.0, 0.0),
                    v(x0 + 1000.0, 1000.0, 0.0),
                ],
                [
                    v(x0, 0.0, 0.0),
                    v(x0 + 1000.0, 1000.0, 0.0),
                    v(x0, 1000.0, 500.0),
                ],
            ]
        };
        Model {
            figures: vec![
                Figure {
                    name: "planarity".into(),
                    unit: String::new(),
                },
                Figure {
                    name: "beam_twist_deg".into(),
                    unit: "°".into(),
                },
            ],
            parts: vec![
                Part {
                    id: "P-0-0".into(),
                    triangles: quad(0.0),
                    figures: vec![1e-3, Real::NAN],
                },
                Part {
                    id: "P-0-1".into(),
                    triangles: quad(1000.0),
                    figures: vec![2e-3, 0.5],
                },
                Part {
                    id: "T-2".into(),
                    triangles: vec![[v(0.0, 0.0, 0.0), v(0.0, -500.0, 0.0), v(300.0, -200.0, 0.0)]],
                    figures: vec![0.0],
                },
            ],
            ..Model::default()
        }
    }

    #[test]
    fn structure_reads_back() {
        let m = sample();
        let bytes = glb(&m);
        let r = read(&bytes);
        assert_eq!(r.version, 2);
        assert_eq!(r.length as usize, bytes.len());
        assert_eq!(r.json["asset"]["version"], "2.0");
        let buf_len = r.json["buffers"][0]["byteLength"].as_u64().unwrap() as usize;
        assert!(buf_len <= r.bin.len() && r.bin.len() < buf_len + 4);
        let prim = &r.json["meshes"][0]["primitives"][0];
        assert_eq!(prim["mode"], 4);
        let tris = 5;
        for a in 0..4 {
            assert_eq!(
                r.json["accessors"][a]["count"].as_u64().unwrap() as usize,
                3 * tris,
                "accessor {a} count"
            );
        }
        // Positions in metres, inside the accessor's min/max, which are their exact bounds.
        let pos = floats(
            &r,
            prim["attributes"]["POSITION"].as_u64().unwrap() as usize,
        );
        let acc = &r.json["accessors"][0];
        for c in 0..3 {
            let vals: Vec<f32> = pos.iter().skip(c).step_by(3).copied().collect();
            let lo = vals.iter().copied().fold(f32::INFINITY, f32::min);
            let hi = vals.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            assert_eq!(acc["min"][c].as_f64().unwrap() as f32, lo);
            assert_eq!(acc["max"][c].as_f64().unwrap() as f32, hi);
        }
        assert_eq!(&pos[3..6], &[1.0, 0.0, 0.0]);
        // Normals are unit vectors.
        let nrm = floats(&r, 1);
        for n in nrm.chunks(3) {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-6, "{n:?}");
        }
        // Every vertex names its part; the part ranges cover the indices in order.
        let part_of = floats(&r, 2);
        let idx = u32s(&r, 3);
        assert_eq!(idx, (0..15).collect::<Vec<u32>>());
        let extras = &r.json["extras"]["panelize"];
        let parts = extras["parts"].as_array().unwrap();
        assert_eq!(parts.len(), 3);
        let mut next = 0;
        for (k, p) in parts.iter().enumerate() {
            let first = p["first_index"].as_u64().unwrap() as usize;
            let count = p["index_count"].as_u64().unwrap() as usize;
            assert_eq!(first, next);
            next += count;
            for &i in &idx[first..first + count] {
                assert_eq!(part_of[i as usize], k as f32);
            }
        }
        assert_eq!(next, idx.len());
        assert_eq!(parts[0]["id"], "P-0-0");
        assert_eq!(parts[2]["id"], "T-2");
        // Missing and non-finite figures are null; figure ranges over the known values.
        assert!(parts[0]["figures"][1].is_null());
        assert!(parts[2]["figures"][1].is_null());
        assert_eq!(parts[1]["figures"][1], 0.5);
        assert_eq!(extras["figures"][0]["name"], "planarity");
        assert_eq!(extras["figures"][0]["max"], 2e-3);
        assert_eq!(extras["figures"][1]["min"], 0.5);
        // Deterministic.
        assert_eq!(bytes, glb(&m));
    }

    #[test]
    fn node_turns_the_model_y_up_and_marks_it() {
        let mut m = sample();
        let r = read(&glb(&m));
        let node = &r.json["nodes"][0];
        assert_eq!(node["name"], "model");
        assert!(r.json["asset"].get("extras").is_none());
        let mat: Vec<f64> = node["matrix"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        // Column-major: the image of model z (third column) is glTF +Y, of model y is −Z.
        let apply = |p: [f64; 3]| -> [f64; 3] {
            std::array::from_fn(|row| (0..3).map(|c| mat[4 * c + row] * p[c]).sum::<f64>())
        };
        assert_eq!(apply([0.0, 0.0, 1.0]), [0.0, 1.0, 0.0]);
        assert_eq!(apply([0.0, 1.0, 0.0]), [0.0, 0.0, -1.0]);
        assert_eq!(apply([1.0, 0.0, 0.0]), [1.0, 0.0, 0.0]);
        m.marking = Marking::NotForFabrication;
        let r = read(&glb(&m));
        assert_eq!(r.json["asset"]["extras"]["for_fabrication"], false);
        assert_eq!(r.json["asset"]["extras"]["warning"], marking::WARNING);
        assert!(
            r.json["nodes"][0]["name"]
                .as_str()
                .unwrap()
                .contains(marking::NOT_FOR_FABRICATION)
        );
    }

    #[test]
    fn empty_model_is_valid() {
        let r = read(&glb(&Model::default()));
        assert!(r.bin.is_empty());
        assert!(r.json.get("accessors").is_none());
        assert!(r.json.get("meshes").is_none());
        assert_eq!(
            r.json["extras"]["panelize"]["parts"]
                .as_array()
                .unwrap()
                .len(),
            0
        );
    }

    #[test]
    fn base64_matches_rfc4648() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc);
        }
        assert!(model_js(b"foo").contains("\"Zm9v\""));
        assert_eq!(
            model_js(b"foob"),
            "window.PANELIZE_MODEL_GLB = \"Zm9vYg==\";\n"
        );
    }
}
