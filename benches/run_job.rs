//! Whole-process benchmark: runs the real `panelize` binary on large jobs and prints faces,
//! iterations, final figures, wall time and peak memory (the child's, from its /proc status
//! polled while it runs), and the child's CPU time (user + system), so that a figure taken on
//! a loaded machine can be judged. Run with `cargo bench --bench run_job`.

#[path = "common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Jobs timed, relative to the crate root.
const JOBS: [&str; 2] = ["benches/jobs/roof-40k.toml", "benches/jobs/torus-250k.toml"];
/// How often the child's peak memory is sampled.
const POLL: Duration = Duration::from_millis(5);

fn peak_kb(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// User + system CPU seconds of the waited-for children so far.
fn children_cpu_s() -> f64 {
    let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: getrusage writes a complete `rusage` into the pointer it is given.
    if unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, usage.as_mut_ptr()) } != 0 {
        return f64::NAN;
    }
    // SAFETY: initialised by the successful call above.
    let u = unsafe { usage.assume_init() };
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(u.ru_utime) + secs(u.ru_stime)
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let bin = common::release_binary(&root);
    let out_root = std::env::temp_dir().join("panelize-bench");
    for job in JOBS {
        let out = out_root.join(Path::new(job).file_stem().unwrap());
        let cpu_before = children_cpu_s();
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
        let cpu = children_cpu_s() - cpu_before;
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
            "{job}: faces {} iterations per level {:?} max planarity {:.2e} mean closeness {:.2e} max closeness {:.2e} sheets {} exit {:?} wall {:.2} s cpu {:.2} s peak memory {:.0} MB",
            report["faces"],
            iterations,
            fig("planarity", "max"),
            fig("closeness", "mean"),
            fig("closeness", "max"),
            report["sheets"].as_array().map_or(0, |s| s.len()),
            status.code(),
            secs,
            cpu,
            peak as f64 / 1024.0
        );
        println!("  stage timings: {}", report["timings"]);
        // The output stage and the size of the cut sheets per panel (issue 13: under 3 s and
        // under 1 KB per panel on the 250,000-panel torus grid).
        let faces = report["faces"].as_f64().unwrap_or(f64::NAN);
        // The panel sheets, one file each (sheets/sheet-<n>.dxf).
        let dxf_bytes: u64 = std::fs::read_dir(out.join("sheets"))
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with("sheet-"))
            .filter_map(|e| e.metadata().ok())
            .map(|m| m.len())
            .sum();
        let within = &report["timings"]["within"];
        let get = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
        println!(
            "  output stage {:.2} s wall, {:.2} s cpu (user + system, all threads), sheets/sheet-*.dxf {:.1} MB = {:.0} bytes per panel",
            get(&report["timings"]["output_s"]),
            get(&within["output_cpu_s"]),
            dxf_bytes as f64 / 1e6,
            dxf_bytes as f64 / faces
        );
        // Each output's formatting (wall seconds on its thread), longest first.
        let mut parts: Vec<(String, f64)> = within
            .as_object()
            .map(|m| {
                m.iter()
                    .filter(|(k, _)| k.starts_with("output_") && k.as_str() != "output_cpu_s")
                    .map(|(k, v)| (k.clone(), get(v)))
                    .collect()
            })
            .unwrap_or_default();
        parts.sort_by(|a, b| b.1.total_cmp(&a.1));
        let parts: Vec<String> = parts.iter().map(|(k, v)| format!("{k} {v:.2}")).collect();
        println!("  output parts (s): {}", parts.join(", "));
    }
}
