//! Whole-run benchmark of a designer's grid: a plain x/y grid of 200 × 200 quads over a
//! spherical cap, in metres, given as `model.init` with the cap as a triangle design mesh (the
//! 40 × 40 case is `tests/designer_grid.rs`). Runs the real `panelize` binary and prints size,
//! levels, iterations and final figures per level, the figures re-measured from `model.obj`
//! against the given mesh, time per stage, wall and CPU time and peak memory. Run with
//! `cargo bench --bench designer_cap` (optionally followed by the grid size, e.g. `-- 100`).

// The grid writer of the integration tests (`tests/designer_grid.rs` builds the same cap).
#[path = "../tests/common/mod.rs"]
mod common;

use panelize::mesh::PolyMesh;
use panelize::quality::{self, Stats};
use panelize::surfaces::MeshSurface;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Sphere radius and half the plan width, metres (as in `tests/designer_grid.rs`).
const RADIUS: f64 = 18.0;
const HALF: f64 = 12.0;
/// Faces per side of the designer's grid, unless given on the command line.
const GRID: usize = 200;
/// Cells per side of the triangle design mesh (two triangles a cell).
const DESIGN_CELLS: usize = 300;
/// How often the child's peak memory is sampled.
const POLL: Duration = Duration::from_millis(5);
/// The bars of the issue: max planarity, largest angle-sum defect (rad), mean and max
/// closeness (fraction of the bbox diagonal), whole-run wall time (s).
const PLANARITY_BAR: f64 = 1e-5;
const FOLD_BAR: f64 = 1e-2;
const CLOSENESS_MEAN_BAR: f64 = 1e-3;
const CLOSENESS_MAX_BAR: f64 = 5e-3;
const WALL_BAR: f64 = 5.0;

fn cap_z(x: f64, y: f64) -> f64 {
    (RADIUS * RADIUS - x * x - y * y).sqrt() - (RADIUS * RADIUS - 2.0 * HALF * HALF).sqrt()
}

/// An `n × n` x/y grid on the cap as OBJ, quads or split into triangles.
fn cap_obj(path: &Path, n: usize, triangles: bool) {
    common::grid_obj(path, n, (-HALF, HALF), cap_z, triangles);
}

fn read_obj(path: &Path, quads: bool) -> PolyMesh {
    panelize::input::read_mesh(path, 1.0, quads).expect("the OBJ reads back")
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

/// CPU time (user, system) the process `pid` has used so far, seconds (Linux clock ticks of
/// 1/100 s): the machine may be shared, so wall time alone says little.
fn cpu_s(pid: u32) -> Option<(f64, f64)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name (which may hold spaces): state is field 3, utime 14.
    let mut f = s.rsplit_once(')')?.1.split_whitespace().skip(11);
    let tick = |v: Option<&str>| v?.parse::<f64>().ok().map(|t| t / 100.0);
    Some((tick(f.next())?, tick(f.next())?))
}

fn main() {
    let n: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(GRID);
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_panelize"));
    let dir = std::env::temp_dir().join("panelize-bench-designer-cap");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    cap_obj(&dir.join("cap.obj"), DESIGN_CELLS, true);
    cap_obj(&dir.join("grid.obj"), n, false);
    let job = dir.join("cap.toml");
    std::fs::write(
        &job,
        "[surface]\nmesh = \"cap.obj\"\nunit = \"m\"\n[model]\nkind = \"pq\"\ninit = \"grid.obj\"\n",
    )
    .unwrap();
    let out = dir.join("out");
    let t = Instant::now();
    let mut child = Command::new(&bin)
        .args(["run"])
        .arg(&job)
        .args(["--quiet", "--out"])
        .arg(&out)
        .current_dir(&dir)
        .spawn()
        .expect("binary starts");
    let mut peak = 0;
    let mut cpu = (f64::NAN, f64::NAN);
    let status = loop {
        if let Some(kb) = peak_kb(child.id()) {
            peak = peak.max(kb);
        }
        if let Some(c) = cpu_s(child.id()) {
            cpu = c;
        }
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        std::thread::sleep(POLL);
    };
    let wall = t.elapsed().as_secs_f64();
    let report: serde_json::Value = match std::fs::read_to_string(out.join("report.json")) {
        Ok(text) => serde_json::from_str(&text).expect("report.json parses"),
        Err(e) => {
            println!("cap {n} × {n}: exit {:?}, no report ({e})", status.code());
            return;
        }
    };
    println!(
        "cap {n} × {n} quads (design mesh {} triangles): exit {:?}, wall {wall:.2} s, \
         CPU {:.2} s (user {:.2} s + system {:.2} s, to the last {} ms sample), peak memory {:.0} MB",
        2 * DESIGN_CELLS * DESIGN_CELLS,
        status.code(),
        cpu.0 + cpu.1,
        cpu.0,
        cpu.1,
        POLL.as_millis(),
        peak as f64 / 1024.0
    );
    for (k, level) in report["levels"]
        .as_array()
        .into_iter()
        .flatten()
        .enumerate()
    {
        let history = level["history"].as_array().cloned().unwrap_or_default();
        let last = history.last();
        let first = history.first();
        let get = |r: Option<&serde_json::Value>, key: &str| {
            r.and_then(|r| r[key].as_f64()).unwrap_or(f64::NAN)
        };
        println!(
            "  level {k}: faces {} iterations {} planarity {:.2e} → {:.2e} ({})",
            level["faces"],
            history.len(),
            get(first, "max_planarity"),
            get(last, "max_planarity"),
            level["termination"].as_str().unwrap_or("?"),
        );
    }
    println!("  stage timings: {}", report["timings"]);
    // Re-measured from the written model against the given design mesh (mm).
    let model = read_obj(&out.join("model.obj"), true);
    let mut given = read_obj(&dir.join("cap.obj"), false);
    given.vertices.iter_mut().for_each(|v| *v *= 1000.0);
    let planarity = Stats::of(&quality::planarity(&model));
    let closeness = Stats::of(&quality::closeness(
        &model,
        &MeshSurface::new(&given).unwrap(),
    ));
    let folds = Stats::of(&quality::angle_defects(&model));
    let mark = |ok: bool| if ok { "ok" } else { "MISSED" };
    println!(
        "  re-measured: faces {}, max planarity {:.2e} ({}), max angle-sum defect {:.2e} ({}), \
         closeness mean {:.2e} ({}) max {:.2e} ({}), wall {wall:.2} s ({} under {WALL_BAR} s)",
        model.faces.len(),
        planarity.max,
        mark(planarity.max <= PLANARITY_BAR),
        folds.max,
        mark(folds.max <= FOLD_BAR),
        closeness.mean,
        mark(closeness.mean <= CLOSENESS_MEAN_BAR),
        closeness.max,
        mark(closeness.max <= CLOSENESS_MAX_BAR),
        mark(wall < WALL_BAR),
    );
}
