//! Cut files as shops take them, read back with ezdxf: one DXF per sheet at the origin, every
//! part on exactly one of them once, as one block named by its ID, a sheet title on its own
//! layer, and for laser and plasma a tool path outside the part by half the kerf and a
//! lead-in from the scrap. Every file must pass ezdxf's audit with no error and no fix.

mod common;
use common::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Per file: audit, version, TITLE texts, entities of model space outside the parts, and per
/// part INSERT its block name and what the block holds, moved into place by ezdxf itself.
const SCRIPT: &str = r#"
import json, sys
import ezdxf
out = []
def pts(e):
    if e.dxftype() == "LWPOLYLINE":
        return [list(p) for p in e.get_points("xy")]
    return [[v.dxf.location.x, v.dxf.location.y] for v in e.vertices]
for path in sys.argv[1:]:
    doc = ezdxf.readfile(path)
    a = doc.audit()
    f = {"path": path, "errors": [str(e.message) for e in a.errors],
         "fixes": [str(e.message) for e in a.fixes], "version": doc.dxfversion,
         "titles": [], "loose": [], "parts": [],
         "blocks": [b.name for b in doc.blocks if not b.name.startswith("*") and not b.name.startswith("$")]}
    for e in doc.modelspace():
        if e.dxftype() == "TEXT" and e.dxf.layer == "TITLE":
            f["titles"].append(e.dxf.text)
        elif e.dxftype() == "INSERT" and e.dxf.layer == "0":
            p = {"name": e.dxf.name, "layers": [], "cut": [], "kerf": [], "lead": [], "labels": [], "bend": 0}
            for v in e.virtual_entities():
                p["layers"].append(v.dxf.layer)
                t = v.dxftype()
                if t in ("LWPOLYLINE", "POLYLINE"):
                    if v.dxf.layer == "CUT":
                        p["cut"].append(pts(v))
                    elif v.dxf.layer == "KERF":
                        p["kerf"].append(pts(v))
                    elif v.dxf.layer == "LEAD":
                        p["lead"].append(pts(v))
                    elif v.dxf.layer == "BEND":
                        p["bend"] += 1
                elif t == "TEXT" and v.dxf.layer == "LABEL":
                    p["labels"].append(v.dxf.text)
            f["parts"].append(p)
        else:
            f["loose"].append(e.dxf.layer)
    out.append(f)
print(json.dumps(out))
"#;

/// ezdxf's reading of `files`; `None` only without Python 3.
fn read(files: &[PathBuf]) -> Option<Vec<serde_json::Value>> {
    let out = python_with(&["ezdxf"])?
        .arg("-c")
        .arg(SCRIPT)
        .args(files)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "ezdxf: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).expect("JSON"))
}

type Pt = [f64; 2];

fn points(v: &serde_json::Value) -> Vec<Pt> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

/// The sheet files of one kind of part are clean and hold `ids` (ID → sheet number) each
/// exactly once, as one block named by the ID holding one closed CUT outline and the ID's
/// LABEL, on the sheet the schedule names; each file's title says its sheet, its count of
/// sheets and of parts (singular for one) and the revision, on layer TITLE. Returns the
/// files as read.
fn check_sheets(
    out: &Path,
    prefix: &str,
    what: &str,
    ids: &BTreeMap<String, usize>,
    label: &str,
) -> Vec<serde_json::Value> {
    let files = sheet_files(out, prefix);
    assert!(
        !files.is_empty(),
        "{label}: no sheets/{prefix}sheet-<n>.dxf"
    );
    let Some(read) = read(&files) else {
        return Vec::new();
    };
    let n = files.len();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for (k, f) in read.iter().enumerate() {
        let sheet = k + 1;
        let file = f["path"].as_str().unwrap();
        assert!(
            f["errors"].as_array().unwrap().is_empty() && f["fixes"].as_array().unwrap().is_empty(),
            "{label}: ezdxf audit of {file}: errors {} fixes {}",
            f["errors"],
            f["fixes"]
        );
        let loose: Vec<&str> = f["loose"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| l.as_str().unwrap())
            .collect();
        assert!(
            loose
                .iter()
                .all(|l| *l == "SHEET" || *l == panelize::export::marking::DXF_LAYER.0),
            "{label}: {file}: model space holds only the sheet, its title and the parts: {loose:?}"
        );
        let parts = f["parts"].as_array().unwrap();
        let titles: Vec<&str> = f["titles"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_str().unwrap())
            .collect();
        let title = titles.join(" | ");
        let count = if parts.len() == 1 {
            " 1 PART ".to_string()
        } else {
            format!(" {} PARTS ", parts.len())
        };
        assert!(
            title.contains(&format!("{what}  SHEET {sheet} OF {n}"))
                && title.contains(&count)
                && title.contains("REV ")
                && title.contains(" MM  ")
                && title.contains("PROCESS "),
            "{label}: {file}: title {title:?}"
        );
        let blocks: Vec<&str> = f["blocks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b.as_str().unwrap())
            .collect();
        for p in parts {
            let name = p["name"].as_str().unwrap().to_string();
            assert!(blocks.contains(&name.as_str()));
            assert_eq!(
                p["cut"].as_array().unwrap().len(),
                1,
                "{label}: {name}: one CUT outline in its block"
            );
            let layers = p["layers"].to_string();
            assert!(
                !layers.contains("TITLE") && !layers.contains("SHEET"),
                "{label}: {name}: {layers}"
            );
            // The part's label, when it has room for one, is its own ID.
            for l in p["labels"].as_array().unwrap() {
                assert_eq!(
                    l,
                    &serde_json::json!(name),
                    "{label}: label in block {name}"
                );
            }
            assert_eq!(
                ids.get(&name),
                Some(&sheet),
                "{label}: block {name} on sheet {sheet}, not the schedule's"
            );
            *seen.entry(name).or_default() += 1;
        }
    }
    for id in ids.keys() {
        assert_eq!(
            seen.get(id),
            Some(&1),
            "{label}: {id} on the sheet files {:?} times",
            seen.get(id)
        );
    }
    assert_eq!(seen.len(), ids.len(), "{label}: blocks that are no part");
    eprintln!(
        "{label}: {} parts on {n} sheet files, each once as a block named by its ID, audited clean",
        ids.len()
    );
    read
}

/// ID → sheet from a schedule's `id` and `sheet` columns.
fn schedule(path: &Path) -> BTreeMap<String, usize> {
    read_csv(path)
        .iter()
        .map(|r| (r["id"].clone(), r["sheet"].parse().unwrap()))
        .collect()
}

#[test]
fn default_sample_one_file_per_sheet_every_panel_once_as_its_block() {
    let run = sample_run("default");
    assert_eq!(run.code, 0, "{}", run.text);
    let ids = schedule(&run.out.join("panels.csv"));
    let read = check_sheets(&run.out, "", "PANELS", &ids, "default");
    assert!(
        !run.out.join("panels.dxf").exists(),
        "combined file only on request"
    );
    for f in &read {
        let title = f["titles"].to_string();
        assert!(
            title.contains("default  REV A")
                && title.contains("GLASS  THICKNESS NOT GIVEN  SHEET 6000 X 3210 MM")
                && title.contains("PROCESS NOMINAL"),
            "{title}"
        );
        // Glass is cut on the nominal outline: no tool path, no lead-in.
        for p in f["parts"].as_array().unwrap() {
            assert!(p["kerf"].as_array().unwrap().is_empty());
            assert!(p["lead"].as_array().unwrap().is_empty());
        }
    }
}

#[test]
fn strip_sample_one_file_per_sheet_every_piece_once_as_its_block() {
    let run = sample_run("roof-strips");
    assert!(run.code <= 1, "{}", run.text);
    let mut ids = BTreeMap::new();
    for row in read_csv(&run.out.join("strips.csv")) {
        let sheets: Vec<usize> = row["sheet"]
            .split(';')
            .map(|s| s.parse().unwrap())
            .collect();
        for (id, sheet) in row["piece_ids"].split(';').zip(sheets) {
            ids.insert(id.to_string(), sheet);
        }
    }
    let read = check_sheets(&run.out, "strip-", "STRIPS", &ids, "roof-strips");
    // Bend lines stay on their layer inside the pieces' blocks.
    let bends: u64 = read
        .iter()
        .flat_map(|f| f["parts"].as_array().unwrap())
        .map(|p| p["bend"].as_u64().unwrap())
        .sum();
    assert!(bends > 0, "no BEND line in any piece's block");
    assert!(!run.out.join("strips.dxf").exists());
}

#[test]
fn conical_sample_panels_and_web_plates_each_on_their_own_sheet_files() {
    let run = sample_run("conical-roof");
    assert!(run.code <= 1, "{}", run.text);
    let panels = schedule(&run.out.join("panels.csv"));
    check_sheets(&run.out, "", "PANELS", &panels, "conical-roof panels");
    // Web plates: one per beam, named by the beam; their sheet from their position among
    // the web sheets (beams.csv has no sheet column), so taken from the files themselves,
    // then checked to be each once.
    let beams: Vec<String> = read_csv(&run.out.join("beams.csv"))
        .iter()
        .map(|r| r["id"].clone())
        .collect();
    let files = sheet_files(&run.out, "web-");
    let Some(read) = read(&files) else {
        return;
    };
    let mut webs = BTreeMap::new();
    for (k, f) in read.iter().enumerate() {
        for p in f["parts"].as_array().unwrap() {
            let name = p["name"].as_str().unwrap().to_string();
            assert!(
                webs.insert(name.clone(), k + 1).is_none(),
                "web {name} twice"
            );
        }
    }
    assert_eq!(
        webs.keys().cloned().collect::<Vec<_>>(),
        {
            let mut b = beams.clone();
            b.sort();
            b
        },
        "one web plate per beam"
    );
    let read = check_sheets(&run.out, "web-", "WEB PLATES", &webs, "conical-roof webs");
    let title = read[0]["titles"].to_string();
    assert!(
        title.contains("S355  10 MM THICK  SHEET 6000 X 2000 MM"),
        "{title}"
    );
    // Panel and web sheet files never share a name.
    assert!(
        sheet_files(&run.out, "").len() + files.len() == {
            std::fs::read_dir(run.out.join("sheets")).unwrap().count()
        }
    );
}

/// The distance from `p` to the closed polyline `poly`.
fn distance_to(p: Pt, poly: &[Pt]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|k| {
            let (a, b) = (poly[k], poly[(k + 1) % n]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l2 = dx * dx + dy * dy;
            let t = if l2 > 0.0 {
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
        })
        .fold(f64::INFINITY, f64::min)
}

fn inside(p: Pt, poly: &[Pt]) -> bool {
    let mut c = false;
    let n = poly.len();
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
        {
            c = !c;
        }
    }
    c
}

/// Laser and plasma: every part's tool path (KERF) runs outside its CUT outline by half the
/// kerf, every edge's middle exactly that far; one lead-in (LEAD) per part, as long as asked,
/// from a pierce point off the part and off the tool path to the tool path's start. The
/// sheet title states process, kerf and lead-in; R12 and R2000 both audit clean; the files
/// are byte-identical on a rerun; the combined file holds every part once too.
#[test]
fn laser_and_plasma_cut_paths_lie_half_a_kerf_outside_with_lead_ins_off_the_part() {
    let dir = tempfile::tempdir().unwrap();
    for (process, kerf, lead, version) in
        [("laser", 0.3, 4.0, "r2000"), ("plasma", 1.5, 6.0, "r12")]
    {
        let job = dir.path().join(format!("{process}.toml"));
        std::fs::write(
            &job,
            format!(
                "name = \"facade {process}\"\n[surface]\nbuiltin = \"hypar\"\n[model]\nkind = \"pq\"\n\
                 [fabrication]\nmaterial = \"metal\"\nprocess = \"{process}\"\nkerf = {kerf}\n\
                 lead_in = {lead}\nthickness = 3\n[output]\ndxf_version = \"{version}\"\n\
                 dxf_combined = true\nrevision = \"C\"\n"
            ),
        )
        .unwrap();
        let out = dir.path().join(format!("out-{process}"));
        let o = run_job(dir.path(), &job, &out);
        assert_eq!(code(&o), 0, "{}", text(&o));
        let ids = schedule(&out.join("panels.csv"));
        let read = check_sheets(&out, "", "PANELS", &ids, process);
        let mut worst: f64 = 0.0;
        for f in &read {
            assert_eq!(
                f["version"],
                if version == "r12" { "AC1009" } else { "AC1015" }
            );
            let title = f["titles"].to_string();
            assert!(
                title.contains(&format!("facade {process}  REV C  PANELS"))
                    && title.contains("METAL  3 MM THICK")
                    && title.contains(&format!(
                        "PROCESS {}: KERF {kerf} MM, TOOL PATH {} MM OUTSIDE ON LAYER KERF, LEAD-IN {lead} MM ON LAYER LEAD",
                        process.to_uppercase(),
                        kerf / 2.0
                    )),
                "{title}"
            );
            for p in f["parts"].as_array().unwrap() {
                let name = p["name"].as_str().unwrap();
                let cut = points(&p["cut"][0]);
                let kerfs = p["kerf"].as_array().unwrap();
                let leads = p["lead"].as_array().unwrap();
                assert_eq!((kerfs.len(), leads.len()), (1, 1), "{name}");
                let path = points(&kerfs[0]);
                let n = cut.len();
                for k in 0..n {
                    let (a, b) = (cut[k], cut[(k + 1) % n]);
                    let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
                    let d = distance_to(mid, &path);
                    worst = worst.max((d - 0.5 * kerf).abs());
                    assert!(
                        inside(mid, &path),
                        "{name}: the tool path runs inside the part"
                    );
                    let da = distance_to(a, &path);
                    assert!(
                        da >= 0.5 * kerf - 1e-3,
                        "{name}: corner {a:?} {da} from the tool path {path:?} cut {cut:?}"
                    );
                }
                let lead_pts = points(&leads[0]);
                let (pierce, start) = (lead_pts[0], lead_pts[lead_pts.len() - 1]);
                let length = (pierce[0] - start[0]).hypot(pierce[1] - start[1]);
                assert!((length - lead).abs() <= 1e-3, "{name}: lead-in {length}");
                assert!(
                    (start[0] - path[0][0]).hypot(start[1] - path[0][1]) <= 1e-3,
                    "{name}: the tool path starts where the lead-in ends"
                );
                assert!(
                    !inside(pierce, &path) && !inside(pierce, &cut),
                    "{name}: pierce point on the part"
                );
                assert!(
                    distance_to(pierce, &cut) >= lead + 0.5 * kerf - 1e-3,
                    "{name}"
                );
            }
        }
        eprintln!("{process}: tool path half a kerf outside every edge within {worst:.2e} mm");
        assert!(worst <= 2e-3, "{process}: {worst}");
        // The combined file: every part once, and it audits clean.
        let combined = read_dxf_parts(&out.join("panels.dxf"));
        let mut names: Vec<&str> = combined.iter().map(|(n, _)| n.as_str()).collect();
        names.sort();
        assert_eq!(names, ids.keys().map(String::as_str).collect::<Vec<_>>());
        if let Some((errors, fixes, _)) = ezdxf_audit(&out.join("panels.dxf")) {
            assert_eq!((errors, fixes), (0, 0), "{process}: panels.dxf");
        }
        // Byte-identical on a rerun.
        let again = dir.path().join(format!("again-{process}"));
        let o = run_job(dir.path(), &job, &again);
        assert_eq!(code(&o), 0, "{}", text(&o));
        for f in files_with_ext(&out, "dxf") {
            let rel = f.strip_prefix(&out).unwrap();
            assert!(
                std::fs::read(&f).unwrap() == std::fs::read(again.join(rel)).unwrap(),
                "{process}: {} differs on a rerun",
                rel.display()
            );
        }
    }
}

/// Settings that make no sense are bad input: exit 2, one message naming the key and a value
/// that works, nothing written.
#[test]
fn cut_settings_that_make_no_sense_are_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (extra, key, hint) in [
        (
            "[fabrication]\nkerf = 0.2\n",
            "fabrication.kerf",
            "\"laser\"",
        ),
        (
            "[fabrication]\nlead_in = 3\n",
            "fabrication.lead_in",
            "\"plasma\"",
        ),
        (
            "[fabrication]\nprocess = \"plasma\"\nkerf = 20\nspacing = 15\n",
            "fabrication.kerf",
            "below 15",
        ),
        (
            "[fabrication]\nprocess = \"laser\"\nlead_in = 30\n",
            "fabrication.lead_in",
            "longest lead-in is 19.8 mm",
        ),
        (
            "[fabrication]\nprocess = \"waterjet\"\n",
            "job.toml:6",
            "`nominal`, `laser`, `plasma`",
        ),
        (
            "[output]\nrevision = \"a revision far too long\"\n",
            "output.revision",
            "\"B\"",
        ),
        ("[output]\nrevision = \"\"\n", "output.revision", "1 to 16"),
        (
            "[output]\nrevision = \"A\\nB\"\n",
            "output.revision",
            "one line",
        ),
        (
            "[output]\ndxf_per_sheet = false\n",
            "output.dxf_per_sheet",
            "dxf_combined = true",
        ),
        (
            "[fabrication]\nthickness = 0\n",
            "fabrication.thickness",
            "0.1",
        ),
    ] {
        let job = dir.path().join("job.toml");
        std::fs::write(
            &job,
            format!("[surface]\nbuiltin = \"hypar\"\n[model]\nkind = \"pq\"\n{extra}"),
        )
        .unwrap();
        let out = dir.path().join("out");
        let o = run_job(dir.path(), &job, &out);
        let t = text(&o);
        assert_eq!(code(&o), 2, "{extra}: {t}");
        assert!(t.contains(key) && t.contains(hint), "{extra}: {t}");
        assert!(!t.contains("panicked"), "{t}");
        assert!(!out.exists(), "{extra}: an output folder was written");
    }
}
