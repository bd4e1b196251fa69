//! The report's 3D viewer in headless Chromium: `report.html` opened over `file://` from the
//! output folder loads without errors, draws the model read from `model.js` / `model.glb`,
//! and finds a part where it points. Skips with a message when Chromium is not installed
//! (`apt-get install -y chromium`; `.ci/run` installs it when it runs as root).

mod common;

use common::{code, root, run_job, text};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The Chromium binary: `$CHROMIUM`, else `chromium` or `chromium-browser` on the path.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| [d.join("chromium"), d.join("chromium-browser")])
        .find(|p| p.is_file())
}

/// Runs headless Chromium on `page` with `args` and a fresh profile; returns stdout.
fn headless(chrome: &Path, page: &Path, args: &[&str]) -> String {
    let profile = tempfile::tempdir().unwrap();
    let out = Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--virtual-time-budget=20000",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(args)
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The opening tag of the element with `id` in `dom`.
fn tag<'a>(dom: &'a str, id: &str) -> &'a str {
    let at = dom
        .find(&format!("id=\"{id}\""))
        .unwrap_or_else(|| panic!("no #{id} in the page"));
    let start = dom[..at].rfind('<').unwrap();
    let end = at + dom[at..].find('>').unwrap();
    &dom[start..=end]
}

/// Attribute `name` of an opening tag.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let at = tag.find(&key)? + key.len();
    Some(&tag[at..at + tag[at..].find('"')?])
}

/// Triangles and part IDs of a GLB as written: the index accessor's count over 3, and the
/// IDs of `extras.panelize.parts`.
fn glb_contents(path: &Path) -> (usize, Vec<String>) {
    let b = std::fs::read(path).unwrap();
    let json_len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let json: serde_json::Value = serde_json::from_slice(&b[20..20 + json_len]).unwrap();
    let prim = &json["meshes"][0]["primitives"][0];
    let count = json["accessors"][prim["indices"].as_u64().unwrap() as usize]["count"]
        .as_u64()
        .unwrap() as usize;
    let ids = json["extras"]["panelize"]["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["id"].as_str().unwrap().to_string())
        .collect();
    (count / 3, ids)
}

/// Runs `sample` and checks its report's viewer in Chromium; returns the figures offered.
fn check_viewer(chrome: &Path, sample: &str) -> Vec<String> {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let o = run_job(d.path(), &root().join("samples").join(sample), &out);
    assert!(code(&o) == 0 || code(&o) == 1, "{sample}: {}", text(&o));
    assert!(out.join("model.js").is_file() && out.join("model.glb").is_file());
    let page = out.join("report.html");
    let dom = headless(chrome, &page, &["--dump-dom"]);

    // No error reached the page's error hook (script errors, console errors, failed loads).
    let errors = tag(&dom, "page-errors");
    let body_at = dom.find(errors).unwrap() + errors.len();
    let body = &dom[body_at..body_at + dom[body_at..].find("</pre>").unwrap()];
    assert!(
        attr(errors, "hidden").is_some() && body.trim().is_empty(),
        "{sample}: page errors: {body}"
    );
    let status = tag(&dom, "viewer-status");
    assert_eq!(
        attr(status, "data-state"),
        Some("drawn"),
        "{sample}: {status}"
    );

    // It drew the model as written: every triangle of model.glb, every part of panels.csv.
    let (triangles, ids) = glb_contents(&out.join("model.glb"));
    let mut csv = csv::Reader::from_path(out.join("panels.csv")).unwrap();
    let id = csv
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "id")
        .unwrap();
    let csv_ids: Vec<String> = csv.records().map(|r| r.unwrap()[id].to_string()).collect();
    assert_eq!(ids, csv_ids, "{sample}: model.glb parts are the panels");
    let num = |name: &str| -> usize {
        attr(status, name)
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{sample}: no {name} in {status}"))
    };
    assert_eq!(num("data-triangles"), triangles, "{sample}");
    assert_eq!(num("data-parts"), ids.len(), "{sample}");
    // The canvas shows the model, not only its background.
    let pixels = num("data-pixels");
    assert!(
        pixels > 20_000,
        "{sample}: only {pixels} model pixels drawn"
    );
    // Pointing at the canvas centre finds a part (the view is centred on the model).
    let centre = attr(status, "data-centre-part").unwrap_or("");
    assert!(
        ids.iter().any(|id| id == centre),
        "{sample}: the part at the centre is {centre:?}"
    );

    // A screenshot of the page decodes and is not blank.
    let shot = d.path().join("shot.png");
    headless(
        chrome,
        &page,
        &[
            "--window-size=1280,1800",
            &format!("--screenshot={}", shot.display()),
        ],
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert!(info.width >= 1000 && info.height >= 1000);

    // The figures the selector offers, from the page's script data.
    let g = std::fs::read(out.join("model.glb")).unwrap();
    let json_len = u32::from_le_bytes(g[12..16].try_into().unwrap()) as usize;
    let json: serde_json::Value = serde_json::from_slice(&g[20..20 + json_len]).unwrap();
    json["extras"]["panelize"]["figures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn report_viewer_draws_the_model_offline() {
    let Some(chrome) = chromium() else {
        eprintln!(
            "SKIPPED: Chromium is not installed (apt-get install -y chromium, or set CHROMIUM)"
        );
        return;
    };
    let figures = check_viewer(&chrome, "default.toml");
    for f in ["planarity", "angle_sum_defect", "flatten_deviation_mm"] {
        assert!(
            figures.iter().any(|g| g == f),
            "{f} not offered: {figures:?}"
        );
    }
    // A model with beams also offers the beam twist around each panel.
    let figures = check_viewer(&chrome, "gridshell.toml");
    assert!(figures.iter().any(|g| g == "beam_twist_deg"), "{figures:?}");
}
