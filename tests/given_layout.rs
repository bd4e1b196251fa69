//! A given layout goes through one path: the designer's `model.init` and a quad design mesh
//! used as its own layout are optimised the same way, with defaults chosen by what the net is
//! (a rectangular grid or not), and give the same figures. `model.layout` is honoured on a
//! quad design mesh (a layout generated on its fit), and the report says which layout was used.
//!
//! The real roof is `samples/inspired-roof.off`: the `inspired_mesh_quads_Conjugate.off` of the
//! libigl tutorial data (`libigl/libigl-tutorial-data`, its quad-planarization example), 1,633
//! quads along a conjugate network of a freeform roof, in metres.

mod common;
use common::*;
use panelize::math::{Real, Vec3};
use panelize::mesh::PolyMesh;
use panelize::quality::{self, Stats};
use panelize::surfaces::MeshSurface;
use std::fmt::Write;
use std::path::Path;

/// The roof as given (metres).
fn roof_m() -> PolyMesh {
    let text = std::fs::read_to_string(root().join("samples/inspired-roof.off")).unwrap();
    let mut words = text.split_whitespace().skip(1);
    let mut next = || words.next().unwrap().parse::<Real>().unwrap();
    let (nv, nf) = (next() as usize, next() as usize);
    next();
    let vertices = (0..nv).map(|_| Vec3::new(next(), next(), next())).collect();
    let faces = (0..nf)
        .map(|_| (0..next() as usize).map(|_| next() as usize).collect())
        .collect();
    PolyMesh::new(vertices, faces)
}

fn write_off(path: &Path, m: &PolyMesh) {
    let mut s = format!("OFF\n{} {} 0\n", m.vertices.len(), m.faces.len());
    for v in &m.vertices {
        writeln!(s, "{:.9} {:.9} {:.9}", v.x, v.y, v.z).unwrap();
    }
    for f in &m.faces {
        let idx: Vec<String> = f.iter().map(|i| i.to_string()).collect();
        writeln!(s, "{} {}", f.len(), idx.join(" ")).unwrap();
    }
    std::fs::write(path, s).unwrap();
}

/// A deterministic generator in [-0.5, 0.5).
fn lcg(seed: &mut u64) -> Real {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as Real / (1u64 << 53) as Real - 0.5
}

/// What a run wrote, re-measured: the model (mm), its planarity, its closeness against the
/// given design mesh (mm), the folded-panel figure, and the report.
struct Run {
    code: i32,
    text: String,
    model: PolyMesh,
    planarity: Stats,
    closeness: Stats,
    defects: Stats,
    report: serde_json::Value,
}

fn run(dir: &Path, name: &str, job: &str, design_mm: &PolyMesh) -> Run {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, job).unwrap();
    let out = dir.join(format!("out-{name}"));
    // Not quiet: the summary with its `layout:` and `MISSED` lines is what a user reads.
    let o = panelize(
        dir,
        &[
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let model = read_obj(&out.join("model.obj"));
    let surface = MeshSurface::new(design_mm).unwrap();
    Run {
        code: code(&o),
        text: text(&o),
        planarity: Stats::of(&quality::planarity(&model)),
        closeness: Stats::of(&quality::closeness(&model, &surface)),
        defects: Stats::of(&quality::angle_defects(&model)),
        report: read_report(&out),
        model,
    }
}

fn mm(m: &PolyMesh) -> PolyMesh {
    let mut m = m.clone();
    m.vertices.iter_mut().for_each(|v| *v *= 1000.0);
    m
}

/// The bars of the issue on a written run: exit 0, max planarity ≤ 1e-5, mean closeness
/// ≤ 1e-3 and max ≤ 5e-3 of the bbox diagonal against the given mesh, no folded panel.
fn assert_bars(name: &str, r: &Run) {
    eprintln!(
        "{name}: exit {}, planarity max {:.3e} mean {:.3e}, closeness max {:.3e} mean {:.3e}, \
         iterations {}, solve {:.2} s",
        r.code,
        r.planarity.max,
        r.planarity.mean,
        r.closeness.max,
        r.closeness.mean,
        r.report["levels"].as_array().map_or(0, |l| l
            .iter()
            .map(|l| l["history"].as_array().unwrap().len())
            .sum()),
        r.report["timings"]["solve_s"].as_f64().unwrap_or(0.0)
    );
    assert_eq!(r.code, 0, "{name}: {}", r.text);
    assert!(r.planarity.max <= 1e-5, "{name}: {:?}", r.planarity);
    assert!(
        r.closeness.mean <= 1e-3 && r.closeness.max <= 5e-3,
        "{name}: {:?}",
        r.closeness
    );
    assert!(r.defects.max <= 1e-2, "{name}: folded {:?}", r.defects);
}

#[test]
fn the_roof_as_model_init_over_itself_gives_the_figures_of_the_roof_as_its_own_layout() {
    let dir = tempfile::tempdir().unwrap();
    let roof = roof_m();
    write_off(&dir.path().join("roof.off"), &roof);
    let design = mm(&roof);
    let own = run(
        dir.path(),
        "own",
        "[surface]\nmesh = \"roof.off\"\nunit = \"m\"\n",
        &design,
    );
    let init = run(
        dir.path(),
        "init",
        "[surface]\nmesh = \"roof.off\"\nunit = \"m\"\n[model]\ninit = \"roof.off\"\n",
        &design,
    );
    assert_bars("own layout", &own);
    assert_bars("model.init", &init);
    // One path: the same net, vertex by vertex, and so the same figures.
    assert_eq!(own.model.faces, init.model.faces);
    assert_eq!(own.model.faces.len(), roof.faces.len());
    let apart = own
        .model
        .vertices
        .iter()
        .zip(&init.model.vertices)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, Real::max);
    assert!(apart <= 1e-6, "the two nets differ by {apart} mm");
    for figure in ["planarity", "closeness"] {
        for stat in ["max", "mean"] {
            let (a, b) = (
                own.report["figures"][figure][stat].as_f64().unwrap(),
                init.report["figures"][figure][stat].as_f64().unwrap(),
            );
            assert!(
                (a - b).abs() <= 1e-9 * a.abs().max(1e-12),
                "{figure} {stat}: {a} vs {b}"
            );
        }
    }
    // The report says which layout and why, both in report.json and on the command line.
    let said = |r: &Run| r.report["layout"].as_str().unwrap_or_default().to_string();
    assert!(
        said(&own).contains("the design mesh's own quads (no model.layout given)"),
        "{}",
        said(&own)
    );
    assert!(said(&init).contains("model.init"), "{}", said(&init));
    for r in [&own, &init] {
        assert!(said(r).contains("no rectangular grid"), "{}", said(r));
        assert!(
            r.text.contains(&format!("layout: {}", said(r))),
            "{}",
            r.text
        );
    }
}

/// The roof as another office would hand its layout over: vertices in another order, quads
/// starting at another corner, 1 mm of noise on every vertex, as `model.init` over the roof as
/// given. Still no rectangular grid, so the same defaults, and the same bars.
#[test]
fn a_shuffled_noisy_copy_of_the_roof_as_model_init_meets_the_bars() {
    let dir = tempfile::tempdir().unwrap();
    let roof = roof_m();
    write_off(&dir.path().join("roof.off"), &roof);
    let n = roof.vertices.len();
    let mut seed = 11u64;
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = ((lcg(&mut seed) + 0.5) * (i + 1) as Real) as usize;
        order.swap(i, j.min(i));
    }
    // New index of old vertex `order[k]` is `k`.
    let mut new_of = vec![0; n];
    for (k, &v) in order.iter().enumerate() {
        new_of[v] = k;
    }
    let vertices = order
        .iter()
        .map(|&v| {
            roof.vertices[v] + Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 2e-3
        })
        .collect();
    let faces = roof
        .faces
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let m = f.len();
            (0..m).map(|i| new_of[f[(i + k) % m]]).collect()
        })
        .collect();
    write_off(
        &dir.path().join("copy.off"),
        &PolyMesh::new(vertices, faces),
    );
    let r = run(
        dir.path(),
        "copy",
        "[surface]\nmesh = \"roof.off\"\nunit = \"m\"\n[model]\ninit = \"copy.off\"\n",
        &mm(&roof),
    );
    assert_bars("shuffled noisy copy", &r);
    assert_eq!(r.model.faces.len(), roof.faces.len());
}

/// A quad design mesh: a 16 × 16 grid over an elliptic paraboloid, 12 m across (metres; two
/// curvatures at its middle, so principal lines from there are no umbilic's).
fn paraboloid(dir: &Path) {
    grid_obj(
        &dir.join("dish.obj"),
        16,
        (-6.0, 6.0),
        |x, y| 0.02 * x * x + 0.01 * y * y,
        false,
    );
}

#[test]
fn a_quad_design_mesh_is_its_own_layout_unless_model_layout_asks_for_one() {
    let dir = tempfile::tempdir().unwrap();
    paraboloid(dir.path());
    let given = read_obj(&dir.path().join("dish.obj"));
    let design = mm(&given);
    let head = "[surface]\nmesh = \"dish.obj\"\nunit = \"m\"\n";
    let own = run(dir.path(), "own", head, &design);
    assert_eq!(own.code, 0, "{}", own.text);
    assert_eq!(own.model.faces.len(), 256, "{}", own.text);
    let said = own.report["layout"].as_str().unwrap();
    assert!(
        said.contains("the design mesh's own quads (no model.layout given)")
            && said.contains("a rectangular grid: closeness held"),
        "{said}"
    );
    for layout in ["parameter", "principal"] {
        let job = format!("{head}[model]\nlayout = \"{layout}\"\npanel_size = 2000.0\n");
        let r = run(dir.path(), layout, &job, &design);
        let said = r.report["layout"].as_str().unwrap();
        assert!(
            said.contains("a generated layout") && said.contains("model.layout given"),
            "{layout}: {said}"
        );
        // Laid out at the panel size on the fit, not the given 750 mm quads.
        assert_ne!(r.model.faces.len(), 256, "{layout}: {}", r.text);
        let edge = r.model.mean_edge_length();
        assert!(
            (1000.0..3000.0).contains(&edge),
            "{layout}: mean edge {edge} mm"
        );
        assert!(matches!(r.code, 0 | 1), "{layout}: {}", r.text);
        if r.code == 0 {
            assert!(r.planarity.max <= 1e-5, "{layout}: {:?}", r.planarity);
            assert!(r.closeness.max <= 5e-3, "{layout}: {:?}", r.closeness);
        } else {
            assert!(r.text.contains("MISSED"), "{layout}: {}", r.text);
        }
    }
}

#[test]
fn model_layout_beside_model_init_is_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    paraboloid(dir.path());
    let job = dir.path().join("j.toml");
    std::fs::write(
        &job,
        "[surface]\nmesh = \"dish.obj\"\nunit = \"m\"\n[model]\ninit = \"dish.obj\"\nlayout = \"principal\"\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = run_job(dir.path(), &job, &out);
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(
        text(&o).contains("model.layout") && text(&o).contains("j.toml"),
        "{}",
        text(&o)
    );
    assert!(!out.exists());
}
