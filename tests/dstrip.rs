//! D-strip samples reach the strip bars, re-measured from the files: closeness of `model.obj`
//! against `surface.obj`, one `g S-<k>` group per strip, strip developability in the report;
//! and the run says plainly that strips are not unrolled yet (no cut files, not for
//! fabrication). Bad `[model.dstrip]` keys are exit 2 naming the key.

mod common;
use common::*;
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
    assert_eq!(report["model"], "dstrip");
    assert_eq!(
        report["ok"],
        serde_json::Value::Bool(true),
        "{}",
        report["misses"]
    );
    assert_eq!(report["for_fabrication"], serde_json::Value::Bool(false));
    assert!(
        report["notes"][0]
            .as_str()
            .unwrap()
            .contains("NOT FOR FABRICATION")
    );
    let dev = &report["figures"]["strip_developability_deg"];
    assert!(dev["max"].as_f64().unwrap() <= 0.01, "{name}: {dev}");
    let model = read_obj(&out.join("model.obj"));
    let surface = read_obj(&out.join("surface.obj"));
    let closeness = Stats::of(&quality::closeness(
        &model,
        &MeshSurface::new(&surface).unwrap(),
    ));
    assert!(
        closeness.mean <= 1e-3,
        "{name}: mean closeness {closeness:?}"
    );
    let reported = report["figures"]["closeness"]["mean"].as_f64().unwrap();
    assert!(
        reported <= 1e-3,
        "{name}: reported mean closeness {reported}"
    );
    // One group per strip, in order.
    let obj = std::fs::read_to_string(out.join("model.obj")).unwrap();
    let groups: Vec<&str> = obj.lines().filter_map(|l| l.strip_prefix("g ")).collect();
    assert!(groups.len() >= 2, "{name}: {} groups", groups.len());
    for (k, g) in groups.iter().enumerate() {
        assert_eq!(*g, format!("S-{k}"));
    }
    assert_eq!(model.faces.len() % groups.len(), 0);
    assert!(!out.join("strips.dxf").exists() && !out.join("panels.dxf").exists());
    assert!(out.join("previews/developability.png").is_file());
    assert!(out.join("report.html").is_file());
}

#[test]
fn facade_from_floor_slab_sections_meets_the_bars() {
    check_sample("facade-strips");
}

#[test]
fn roof_from_its_own_pq_mesh_meets_the_bars() {
    check_sample("roof-strips");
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
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n[tolerances]\nconical_defect = 1e-6\n",
            "tolerances.conical_defect",
        ),
        (
            "[surface]\nbuiltin = \"revolution\"\n[model]\nkind = \"dstrip\"\n[model.dstrip]\nheights = [100.0, 90000.0]\n",
            "90000",
        ),
    ] {
        let job = dir.path().join("j.toml");
        std::fs::write(&job, body).unwrap();
        let o = run_job(dir.path(), &job, &dir.path().join("out"));
        assert_eq!(code(&o), 2, "{body}: {}", text(&o));
        assert!(text(&o).contains(key), "{body}: {}", text(&o));
    }
}
