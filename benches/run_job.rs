//! Whole-process benchmark: runs the real `panelize` binary on large jobs and prints faces,
//! iterations, final figures, wall time and peak memory (the child's, from its /proc status
//! polled while it runs). Run with `cargo bench --bench run_job`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Jobs timed, relative to the crate root.
const JOBS: [&str; 2] = ["benches/jobs/roof-40k.toml", "benches/jobs/torus-250k.toml"];
/// How often the child's peak memory is sampled.
const POLL: Duration = Duration::from_millis(5);

fn binary(root: &Path) -> PathBuf {
    let status = Command::new(env!("CARGO"))
        .args(["build", "--release", "--quiet", "--bin", "panelize"])
        .current_dir(root)
        .status()
        .expect("cargo runs");
    assert!(status.success(), "building the binary failed");
    root.join("target/release/panelize")
}

fn peak_kb(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let bin = binary(&root);
    let out_root = std::env::temp_dir().join("panelize-bench");
    for job in JOBS {
        let out = out_root.join(Path::new(job).file_stem().unwrap());
        let t = Instant::now();
        let mut child = Command::new(&bin)
            .args(["run", job, "--quiet", "--out"])
            .arg(&out)
            .current_dir(&root)
            .spawn()
            .expect("binary starts");
        let mut peak = 0;
        let status = loop {
            if let Some(kb) = peak_kb(child.id()) {
                peak = peak.max(kb);
            }
            if let Some(s) = child.try_wait().expect("wait") {
                break s;
            }
            std::thread::sleep(POLL);
        };
        let secs = t.elapsed().as_secs_f64();
        let report: serde_json::Value = match std::fs::read_to_string(out.join("report.json")) {
            Ok(text) => serde_json::from_str(&text).expect("report.json parses"),
            Err(e) => {
                println!("{job}: exit {:?}, no report ({e})", status.code());
                continue;
            }
        };
        let fig =
            |name: &str, stat: &str| report["figures"][name][stat].as_f64().unwrap_or(f64::NAN);
        let iterations: Vec<usize> = report["levels"]
            .as_array()
            .map(|l| {
                l.iter()
                    .map(|l| l["history"].as_array().map_or(0, |h| h.len()))
                    .collect()
            })
            .unwrap_or_default();
        println!(
            "{job}: faces {} iterations per level {:?} max planarity {:.2e} mean closeness {:.2e} max closeness {:.2e} sheets {} exit {:?} wall {:.2} s peak memory {:.0} MB",
            report["faces"],
            iterations,
            fig("planarity", "max"),
            fig("closeness", "mean"),
            fig("closeness", "max"),
            report["sheets"].as_array().map_or(0, |s| s.len()),
            status.code(),
            secs,
            peak as f64 / 1024.0
        );
        println!("  stage timings: {}", report["timings"]);
        // The output stage and the size of the cut sheets per panel (issue 13: under 3 s and
        // under 1 KB per panel on the 250,000-panel torus grid).
        let faces = report["faces"].as_f64().unwrap_or(f64::NAN);
        let dxf_bytes = std::fs::metadata(out.join("panels.dxf")).map_or(0, |m| m.len());
        println!(
            "  output stage {:.2} s, panels.dxf {:.1} MB = {:.0} bytes per panel",
            report["timings"]["output_s"].as_f64().unwrap_or(f64::NAN),
            dxf_bytes as f64 / 1e6,
            dxf_bytes as f64 / faces
        );
    }
}
