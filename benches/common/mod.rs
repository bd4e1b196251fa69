//! Shared by the benchmarks.

/// Peak resident memory of this process so far (`VmHWM`), MB; NaN where `/proc` does not say.
#[allow(dead_code)] // not every bench measures itself
pub fn peak_memory_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?.to_string();
            line.split_whitespace().nth(1)?.parse::<f64>().ok()
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// Builds the release binary and returns its path: under `CARGO_TARGET_DIR` when it is set
/// (relative to the crate root, as cargo reads it), else under `target/`, so a bench runs the
/// binary cargo just built.
#[allow(dead_code)] // only the benches that run whole jobs need it
pub fn release_binary(root: &std::path::Path) -> std::path::PathBuf {
    let status = std::process::Command::new(env!("CARGO"))
        .args(["build", "--release", "--quiet", "--bin", "panelize"])
        .current_dir(root)
        .status()
        .expect("cargo runs");
    assert!(status.success(), "building the binary failed");
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(|d| root.join(d))
        .unwrap_or_else(|| root.join("target"));
    target.join("release/panelize")
}
