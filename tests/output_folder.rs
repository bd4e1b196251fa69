//! The output folder holds exactly one run's complete set of files, always: re-runs, runs that
//! miss a tolerance, kills at random moments, concurrent runs, symbolic links and inputs inside
//! the folder. Every check reads what is on disk, as a user would find it.

mod common;

use common::*;
use std::collections::BTreeSet;
#[cfg(unix)]
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A conical roof with beams and one NC1 file per beam; `panel_size` sets how many. On the
/// default wave its net leaves pockets a conical model does not fill, so its coverage bar is
/// relaxed: this test is about folders. `conical_tol` is its conical-defect tolerance: the
/// solver reaches about 1e-11, so 1e-15 is missed.
fn conical_job(dir: &Path, name: &str, panel_size: f64, conical_tol: f64) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "name = \"{name}\"\n[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"conical\"\n\
             panel_size = {panel_size}\nlevels = 1\noffset = 150.0\n[beams]\nh = 160.0\nw = 80.0\n\
             clearance = 20.0\n[nc1]\norder = \"T\"\n[tolerances]\nconical_defect = {conical_tol:e}\n\
             coverage = 0.3\n"
        ),
    )
    .unwrap();
    path
}

/// A panels-only job on the wave canopy (no beams): slower than the conical roof, so a second
/// run or a kill finds it mid-way. Its coverage bar is relaxed: this test is about folders.
fn panels_job(dir: &Path, name: &str, panel_size: f64) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "name = \"{name}\"\n[surface]\nbuiltin = \"wave\"\n[model]\nkind = \"pq\"\n\
             panel_size = {panel_size}\nlevels = 1\n[tolerances]\ncoverage = 0.9\n\
             [fabrication]\njoint_gap = 0.0\n"
        ),
    )
    .unwrap();
    path
}

/// Every file below `dir`, relative, with `/` separators.
fn files_below(dir: &Path) -> BTreeSet<String> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeSet<String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let e = e.unwrap();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                walk(base, &e.path(), out);
            } else {
                let rel = e.path().strip_prefix(base).unwrap().to_path_buf();
                out.insert(rel.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(dir, dir, &mut out);
    out
}

/// Data rows of a CSV file: lines after the header, without `#` notes (NOT FOR FABRICATION).
fn csv_rows(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .count()
}

/// Checks that `dir` holds one run's complete set and returns that run's job name: exactly the
/// files its report lists, and files that agree with each other (faces of `model.obj`, rows of
/// `panels.csv`, the report's face count; one NC1 file per row of `beams.csv`).
fn assert_one_complete_run(dir: &Path) -> String {
    let report = read_report(dir);
    let listed: BTreeSet<String> = report["files"]
        .as_array()
        .expect("report lists its files")
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    assert_eq!(files_below(dir), listed, "{}: files on disk", dir.display());
    let faces = report["faces"].as_u64().unwrap() as usize;
    assert_eq!(read_obj(&dir.join("model.obj")).faces.len(), faces);
    assert_eq!(csv_rows(&dir.join("panels.csv")), faces);
    // Every sheet's cut file is complete.
    let sheets = report["sheets"].as_array().map_or(0, |s| s.len());
    for n in 1..=sheets {
        let name = format!("sheets/sheet-{n}.dxf");
        let dxf = std::fs::read_to_string(dir.join(&name)).unwrap();
        assert!(dxf.trim_end().ends_with("EOF"), "{name} is complete");
    }
    if listed.contains("beams.csv") {
        let nc1 = listed.iter().filter(|f| f.starts_with("nc1/")).count();
        assert_eq!(
            nc1,
            csv_rows(&dir.join("beams.csv")),
            "one NC1 file per beam"
        );
    }
    report["job"].as_str().unwrap().to_string()
}

/// Entries beside the output folder other than the folder and its lock: staging leftovers.
fn leftovers_beside(out: &Path) -> Vec<String> {
    let name = out.file_name().unwrap().to_string_lossy().into_owned();
    std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&format!(".{name}.")) && !n.ends_with("lock"))
        .collect()
}

#[test]
fn rerun_with_fewer_beams_or_a_missed_tolerance_leaves_no_earlier_file() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let many = conical_job(d.path(), "many", 1500.0, 1e-5);
    let few = conical_job(d.path(), "few", 1800.0, 1e-5);
    let missed = conical_job(d.path(), "missed", 1800.0, 1e-15);

    let o = run_job(d.path(), &many, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_eq!(assert_one_complete_run(&out), "many");
    let beams_before = csv_rows(&out.join("beams.csv"));

    let o = run_job(d.path(), &few, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_eq!(assert_one_complete_run(&out), "few");
    let beams_after = csv_rows(&out.join("beams.csv"));
    assert!(
        beams_after < beams_before,
        "{beams_after} beams after {beams_before}"
    );

    // A run that misses a tolerance replaces the folder too: nothing unmarked survives.
    let o = run_job(d.path(), &missed, &out);
    assert_eq!(code(&o), 1, "{}", text(&o));
    assert_eq!(assert_one_complete_run(&out), "missed");
    assert_eq!(read_report(&out)["ok"], false);
    assert!(leftovers_beside(&out).is_empty());
}

/// Runs `a` and `b` in turn into one folder, killing each at a random moment, and checks after
/// every kill that the folder holds one complete run.
fn kill_at_random_moments(jobs: [&Path; 2], kills: usize, seed: u64) {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    // Complete runs of both first, timed, so kills fall anywhere from start to finish.
    let mut full = [0.0; 2];
    for k in [1, 0] {
        let t = Instant::now();
        let o = run_job(d.path(), jobs[k], &out);
        assert_eq!(code(&o), 0, "{}", text(&o));
        full[k] = t.elapsed().as_secs_f64();
    }
    let mut state = seed;
    let mut seen = BTreeSet::new();
    let (mut finished, mut killed) = (0, 0);
    for k in 0.. {
        if killed == kills {
            break;
        }
        assert!(
            k < 3 * kills,
            "only {killed} of {k} runs could be killed mid-way"
        );
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        // Up to a quarter past the job's full run, so some kills fall around the swap and some
        // runs finish, replacing the set the later kills must keep.
        let job = (k + 1) % 2;
        let at = (state >> 11) as f64 / (1u64 << 53) as f64 * full[job] * 1.25;
        let mut child = Command::new(env!("CARGO_BIN_EXE_panelize"))
            .current_dir(d.path())
            .arg("run")
            .arg(jobs[job])
            .arg("--out")
            .arg(&out)
            .arg("--quiet")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs_f64(at));
        if child.try_wait().unwrap().is_some() {
            finished += 1;
        } else {
            child.kill().unwrap();
            killed += 1;
        }
        child.wait().unwrap();
        seen.insert(assert_one_complete_run(&out));
    }
    eprintln!(
        "{killed} runs killed, {finished} finished; sets seen: {seen:?}; full runs {full:.2?} s"
    );
    // The next run cleans what killed runs left beside the folder.
    let o = run_job(d.path(), jobs[0], &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_one_complete_run(&out);
    assert!(
        leftovers_beside(&out).is_empty(),
        "{:?}",
        leftovers_beside(&out)
    );
}

#[test]
fn kills_at_random_moments_leave_one_complete_run() {
    let d = tempfile::tempdir().unwrap();
    // One job with an NC1 file per beam, one without beams: a mix of the two cannot hide.
    // The conical roof at 1.8 m panels (98 faces, 223 beams and NC1 files) takes a few
    // seconds, long enough for most kills to fall mid-way.
    let a = conical_job(d.path(), "a", 1800.0, 1e-5);
    let b = panels_job(d.path(), "b", 450.0);
    kill_at_random_moments([&a, &b], 24, 7);
}

/// The bar at full size: 40 kills of a 40,000-panel run (about 3 minutes; run with
/// `cargo test --release --test output_folder -- --ignored`).
#[test]
#[ignore = "large: 40 kills of a 40,000-panel run"]
fn forty_kills_of_a_40k_panel_run() {
    let jobs = root().join("benches/jobs");
    let d = tempfile::tempdir().unwrap();
    let other = d.path().join("roof-36k.toml");
    let text = std::fs::read_to_string(jobs.join("roof-40k.toml"))
        .unwrap()
        .replace("panel_size = 102.0", "panel_size = 108.0")
        .replace("../../samples/roof.obj", "__ROOF__");
    let roof = root().join("samples/roof.obj");
    std::fs::write(&other, text.replace("__ROOF__", roof.to_str().unwrap())).unwrap();
    kill_at_random_moments([&jobs.join("roof-40k.toml"), &other], 40, 11);
}

#[test]
fn a_second_run_into_a_folder_in_use_exits_2() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let job = panels_job(d.path(), "first", 400.0);
    let first = Command::new(env!("CARGO_BIN_EXE_panelize"))
        .current_dir(d.path())
        .arg("run")
        .arg(&job)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the first run holds the folder: its lock file names it.
    let lock = d.path().join(".out.panelize-lock");
    let pid = first.id().to_string();
    let t = Instant::now();
    while std::fs::read_to_string(&lock).ok().as_deref() != Some(pid.as_str()) {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "first run never took the lock"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    let other = conical_job(d.path(), "second", 1800.0, 1e-5);
    let o = run_job(d.path(), &other, &out);
    let first = first.wait_with_output().unwrap();
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(
        text(&o).contains("in use by another panelize run") && text(&o).contains(&pid),
        "{}",
        text(&o)
    );
    assert_eq!(code(&first), 0, "{}", text(&first));
    assert_eq!(assert_one_complete_run(&out), "first");
}

#[test]
fn out_may_not_hold_the_inputs_nor_replace_a_folder_of_other_files() {
    let d = tempfile::tempdir().unwrap();
    let project = d.path().join("project");
    std::fs::create_dir_all(&project).unwrap();
    std::fs::copy(
        root().join("samples/gridshell.obj"),
        project.join("shell.obj"),
    )
    .unwrap();
    let job = project.join("job.toml");
    std::fs::write(
        &job,
        "[surface]\nmesh = \"shell.obj\"\n[model]\nkind = \"gridshell\"\n",
    )
    .unwrap();
    let before = files_below(&project);
    for out in [project.clone(), d.path().to_path_buf(), project.join(".")] {
        let o = run_job(d.path(), &job, &out);
        assert_eq!(code(&o), 2, "{}", text(&o));
        assert!(
            text(&o).contains("contains the job's input"),
            "{}",
            text(&o)
        );
    }
    // A folder of someone's files that is not an earlier output is not replaced.
    let notes = d.path().join("notes");
    std::fs::create_dir_all(&notes).unwrap();
    std::fs::write(notes.join("todo.txt"), "keep").unwrap();
    let o = run_job(d.path(), &job, &notes);
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(text(&o).contains("holds no report.json"), "{}", text(&o));
    assert_eq!(
        files_below(&notes),
        BTreeSet::from(["todo.txt".to_string()])
    );
    assert_eq!(files_below(&project), before);
}

#[cfg(unix)]
#[test]
fn symbolic_links_inside_the_output_folder_are_not_followed() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let job = conical_job(d.path(), "links", 1800.0, 1e-5);
    assert_eq!(code(&run_job(d.path(), &job, &out)), 0);
    let elsewhere = d.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::fs::remove_dir_all(out.join("nc1")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, out.join("nc1")).unwrap();
    std::fs::remove_dir_all(out.join("previews")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, out.join("previews")).unwrap();
    let o = run_job(d.path(), &job, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert!(
        files_below(&elsewhere).is_empty(),
        "nothing written through links"
    );
    assert_one_complete_run(&out);
}

#[cfg(unix)]
#[test]
fn check_json_writes_only_regular_files() {
    let d = tempfile::tempdir().unwrap();
    let mesh = root().join("samples/gridshell.obj");
    let fifo = d.path().join("fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let folder = d.path().join("folder");
    std::fs::create_dir_all(&folder).unwrap();
    let target = d.path().join("target.json");
    std::fs::write(&target, "mine").unwrap();
    let link = d.path().join("link.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    for bad in [&fifo, &folder, &link] {
        let o = panelize(
            d.path(),
            &[
                "check",
                mesh.to_str().unwrap(),
                "--json",
                bad.to_str().unwrap(),
            ],
        );
        assert_eq!(code(&o), 2, "{}", text(&o));
        assert!(text(&o).contains("not a regular file"), "{}", text(&o));
    }
    assert!(fifo.symlink_metadata().unwrap().file_type().is_fifo());
    assert!(link.symlink_metadata().unwrap().is_symlink());
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "mine");
    let good = d.path().join("figures.json");
    let o = panelize(
        d.path(),
        &[
            "check",
            mesh.to_str().unwrap(),
            "--json",
            good.to_str().unwrap(),
        ],
    );
    assert_eq!(code(&o), 0, "{}", text(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    assert!(v["figures"]["planarity"]["max"].is_number());
}

/// A closed or full standard output changes neither the exit code nor the outputs.
#[cfg(unix)]
#[test]
fn a_closed_or_full_stdout_keeps_the_exit_code() {
    let d = tempfile::tempdir().unwrap();
    let ok = conical_job(d.path(), "ok", 1800.0, 1e-5);
    let missed = conical_job(d.path(), "missed", 1800.0, 1e-15);
    let bin = env!("CARGO_BIN_EXE_panelize");
    for (job, expect) in [(&ok, 0), (&missed, 1)] {
        for redirect in [">&-", ">/dev/full", "| true"] {
            let out = d.path().join(format!("out-{expect}"));
            let script = format!(
                "'{bin}' run '{}' --out '{}' {redirect}; echo \"exit=$?\" >&2",
                job.display(),
                out.display()
            );
            let o = Command::new("sh").arg("-c").arg(&script).output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            let piped = redirect.starts_with('|');
            // Through a pipe, `$?` is the pipe's; the run's own code shows in the folder.
            if !piped {
                assert!(err.contains(&format!("exit={expect}")), "{redirect}: {err}");
            }
            assert!(!err.contains("panicked"), "{redirect}: {err}");
            assert_one_complete_run(&out);
        }
    }
}

/// The smallest run: one quad panel on a one-quad design mesh, a fraction of a second.
fn one_quad_job(dir: &Path, name: &str) -> PathBuf {
    let mesh = dir.join("quad.obj");
    std::fs::write(
        &mesh,
        "v 0 0 0\nv 1000 0 0\nv 1000 1000 0\nv 0 1000 0\nf 1 2 3 4\n",
    )
    .unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "name = \"{name}\"\n[surface]\nmesh = \"quad.obj\"\n[model]\ninit = \"quad.obj\"\n"
        ),
    )
    .unwrap();
    path
}

/// A folder whose name begins like another folder's staging names (`x.panelize-2` beside `x`)
/// is its own: runs into `x`, one after another while a run with over a hundred NC1 files goes
/// into `x.panelize-2`, never remove a file of that live run, and every run that exits 0 or 1
/// holds every file its report lists. Twenty rounds; each lasts one run of the larger job. The
/// test counts the runs into `x` that started while the other run's staging folder was there
/// and requires some, so it cannot pass without the race it is about.
#[test]
fn runs_into_a_sibling_folder_never_remove_a_live_runs_files() {
    let d = tempfile::tempdir().unwrap();
    let o = d.path().join("o");
    std::fs::create_dir_all(&o).unwrap();
    let long = conical_job(d.path(), "long", 2500.0, 1e-5);
    let short = one_quad_job(d.path(), "short");
    let (x, sibling) = (o.join("x"), o.join("x.panelize-2"));
    let (mut shorts, mut during_staging) = (0, 0);
    let staging_of_sibling = || {
        std::fs::read_dir(&o).unwrap().any(|e| {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            n.starts_with(".x.panelize-2.panelize-new-")
        })
    };
    for round in 0..20 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_panelize"))
            .current_dir(d.path())
            .arg("run")
            .arg(&long)
            .arg("--out")
            .arg(&sibling)
            .arg("--quiet")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Short runs into `x` for as long as the long run lives (at least one per round).
        loop {
            during_staging += usize::from(staging_of_sibling());
            let o = run_job(d.path(), &short, &x);
            assert_eq!(code(&o), 0, "round {round}: {}", text(&o));
            assert_eq!(assert_one_complete_run(&x), "short");
            shorts += 1;
            if child.try_wait().unwrap().is_some() {
                break;
            }
        }
        let done = child.wait_with_output().unwrap();
        let c = done.status.code().unwrap_or(-1);
        assert!(
            c == 0 || c == 1,
            "round {round}: exit {c}: {}",
            String::from_utf8_lossy(&done.stderr)
        );
        assert_eq!(assert_one_complete_run(&sibling), "long", "round {round}");
    }
    eprintln!(
        "{shorts} runs into x beside 20 runs into x.panelize-2, {during_staging} of them started \
         while its staging folder was there"
    );
    assert!(
        during_staging >= 3,
        "only {during_staging} of {shorts} runs into x met the other run's staging folder"
    );
    assert!(
        leftovers_beside(&x).is_empty(),
        "{:?}",
        leftovers_beside(&x)
    );
    assert!(
        leftovers_beside(&sibling).is_empty(),
        "{:?}",
        leftovers_beside(&sibling)
    );
}

/// Everything below `dir`, hidden entries too: files with their bytes, links with their
/// targets, folders as such; the lock files only by name (they hold the last run's process ID).
#[cfg(unix)]
fn tree(dir: &Path) -> std::collections::BTreeMap<String, String> {
    fn walk(base: &Path, dir: &Path, out: &mut std::collections::BTreeMap<String, String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(base).unwrap().to_string_lossy().into_owned();
            let meta = p.symlink_metadata().unwrap();
            let what = if meta.is_symlink() {
                format!("link to {}", std::fs::read_link(&p).unwrap().display())
            } else if meta.is_dir() {
                walk(base, &p, out);
                "folder".to_string()
            } else if rel.ends_with(".panelize-lock") {
                "lock".to_string()
            } else {
                String::from_utf8_lossy(&std::fs::read(&p).unwrap()).into_owned()
            };
            out.insert(rel, what);
        }
    }
    let mut out = std::collections::BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Checks a refused run: exit 2, one line on stderr that names `path` and says what to do,
/// no panic.
fn assert_refused(o: &std::process::Output, path: &Path, case: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(code(o), 2, "{case}: {}", text(o));
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{case}: one message: {err}"
    );
    assert!(
        err.contains(&path.display().to_string()),
        "{case}: names {}: {err}",
        path.display()
    );
    assert!(err.contains("choose another --out"), "{case}: {err}");
}

/// An output folder whose parent is a file, a path through a file or a loop of symbolic links
/// is refused before any work, for every user (root included).
#[cfg(unix)]
#[test]
fn an_output_parent_that_is_no_folder_is_exit_2_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let job = one_quad_job(d.path(), "quad");
    let o = run_job(d.path(), &job, &d.path().join("out"));
    assert_eq!(code(&o), 0, "{}", text(&o));
    let file = d.path().join("file");
    std::fs::write(&file, "mine").unwrap();
    let looped = d.path().join("loop");
    std::os::unix::fs::symlink(&looped, &looped).unwrap();
    let before = tree(d.path());
    for (out, named) in [
        (file.join("out"), &file),
        (file.join("sub/out"), &file),
        (looped.join("out"), &looped),
    ] {
        let o = run_job(d.path(), &job, &out);
        assert_refused(&o, named, &out.display().to_string());
        assert_eq!(tree(d.path()), before, "{}: nothing written", out.display());
    }
}

/// Runs `chattr` on `path`; false when the attribute cannot be set here.
#[cfg(unix)]
fn chattr(flag: &str, path: &Path) -> bool {
    Command::new("chattr")
        .arg(flag)
        .arg(path)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Takes the immutable attribute off again, also when a check fails.
#[cfg(unix)]
struct Immutable(PathBuf);

#[cfg(unix)]
impl Drop for Immutable {
    fn drop(&mut self) {
        chattr("-i", &self.0);
    }
}

/// A parent folder or earlier outputs nobody may change (the immutable attribute, which binds
/// root too): exit 2 before any work, the earlier folder as it was.
#[cfg(unix)]
#[test]
fn an_immutable_parent_or_earlier_set_is_exit_2_and_left_as_it_was() {
    let d = tempfile::tempdir().unwrap();
    let job = one_quad_job(d.path(), "quad");
    let p = d.path().join("p");
    let out = p.join("out");
    let o = run_job(d.path(), &job, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    if !chattr("+i", &p) {
        eprintln!("skipped: the immutable attribute cannot be set here (chattr +i failed)");
        return;
    }
    chattr("-i", &p);
    for frozen in [p.clone(), out.clone(), out.join("previews")] {
        let before = tree(&p);
        let guard = Immutable(frozen.clone());
        assert!(chattr("+i", &frozen));
        let o = run_job(d.path(), &job, &out);
        drop(guard);
        assert_refused(&o, &frozen, &frozen.display().to_string());
        assert_eq!(tree(&p), before, "{}: nothing written", frozen.display());
    }
    let o = run_job(d.path(), &job, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_one_complete_run(&out);
}

/// How to run the binary as a user the file permissions bind (program and its first
/// arguments): this user when it is not root, else `nobody` through `setpriv` (the uid it runs
/// as is returned, to hand it the test's folder). Err with the reason when neither is possible.
#[cfg(unix)]
fn unprivileged() -> Result<(Vec<String>, Option<u32>), String> {
    let bin = env!("CARGO_BIN_EXE_panelize").to_string();
    let uid = Command::new("id")
        .arg("-u")
        .output()
        .map_err(|e| format!("id -u: {e}"))?;
    if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
        return Ok((vec![bin], None));
    }
    let ids = ["--reuid=65534", "--regid=65534", "--clear-groups"];
    let works = Command::new("setpriv")
        .args(ids)
        .arg("true")
        .status()
        .is_ok_and(|s| s.success());
    if !works {
        return Err("running as root and `setpriv` cannot switch to nobody".into());
    }
    let mut argv = vec!["setpriv".to_string()];
    argv.extend(ids.map(String::from));
    argv.push(bin);
    Ok((argv, Some(65534)))
}

/// The case: a parent, an earlier output folder or a folder inside it that the user
/// cannot write is exit 2 before any work, and the earlier folder stays as it was (it used to
/// be swapped out, then left as `.out.panelize-new-<pid>` when it could not be removed).
#[cfg(unix)]
#[test]
fn a_parent_or_earlier_set_the_user_cannot_write_is_exit_2_and_left_as_it_was() {
    use std::os::unix::fs::PermissionsExt;
    let d = tempfile::tempdir().unwrap();
    let job = one_quad_job(d.path(), "quad");
    let p = d.path().join("p");
    let out = p.join("out");
    std::fs::create_dir_all(&p).unwrap();
    let as_user = |argv: &[String]| {
        Command::new(&argv[0])
            .args(&argv[1..])
            .current_dir(d.path())
            .arg("run")
            .arg(&job)
            .arg("--out")
            .arg(&out)
            .arg("--quiet")
            .output()
            .unwrap()
    };
    let argv = match unprivileged() {
        Ok((argv, uid)) => {
            if let Some(uid) = uid {
                // The test's folder becomes that user's, as an earlier run of theirs left it.
                std::fs::set_permissions(d.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
                for e in [d.path(), &p, &job, &d.path().join("quad.obj")] {
                    std::os::unix::fs::chown(e, Some(uid), Some(uid)).unwrap();
                }
            }
            argv
        }
        Err(reason) => {
            eprintln!("skipped: {reason}");
            return;
        }
    };
    let o = as_user(&argv);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let mode = |path: &Path, m: u32| {
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(m)).unwrap()
    };
    for locked in [p.clone(), out.clone(), out.join("previews")] {
        let before = tree(&p);
        mode(&locked, 0o555);
        let o = as_user(&argv);
        mode(&locked, 0o755);
        assert_refused(&o, &locked, &locked.display().to_string());
        assert_eq!(tree(&p), before, "{}: nothing written", locked.display());
    }
    let o = as_user(&argv);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_one_complete_run(&out);
}

/// The sticky-folder case: a shared folder with the sticky bit (mode 1777, like /tmp)
/// holding an earlier output folder of another user, open to everyone (mode 777, so the
/// earlier set could be emptied): only its owner may rename it there, so the swap at the end
/// would fail. The run is refused before any work, naming the folder, and nothing is written
/// (not even the lock file); once the folder is this user's the same run goes through. Runs
/// the binary as `nobody` when the tests run as root (root passes the sticky rule), else as
/// this user; skipped with the reason when neither can meet the rule.
#[cfg(unix)]
#[test]
fn an_earlier_folder_of_another_user_in_a_sticky_folder_is_exit_2_before_any_work() {
    use std::os::unix::fs::PermissionsExt;
    let d = tempfile::tempdir().unwrap();
    let job = one_quad_job(d.path(), "quad");
    let shared = d.path().join("shared");
    let out = shared.join("out");
    std::fs::create_dir_all(&shared).unwrap();
    let (argv, uid) = match unprivileged() {
        Ok(found) => found,
        Err(reason) => {
            eprintln!("skipped: {reason}");
            return;
        }
    };
    let Some(uid) = uid else {
        eprintln!("skipped: not root, so no folder of another user can be made for the test");
        return;
    };
    let mode = |path: &Path, m: u32| {
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(m)).unwrap()
    };
    mode(d.path(), 0o755);
    mode(&shared, 0o1777);
    // The earlier set is root's (another user for `nobody`), every folder and the lock open.
    let o = run_job(d.path(), &job, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    fn open_all(dir: &Path) {
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o777)).unwrap();
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                open_all(&p);
            }
        }
    }
    open_all(&out);
    let lock = shared.join(".out.panelize-lock");
    std::fs::remove_file(&lock).unwrap();
    let as_user = || {
        Command::new(&argv[0])
            .args(&argv[1..])
            .current_dir(d.path())
            .arg("run")
            .arg(&job)
            .arg("--out")
            .arg(&out)
            .arg("--quiet")
            .output()
            .unwrap()
    };
    let before = tree(&shared);
    let o = as_user();
    assert_refused(&o, &out, "another user's folder in a sticky folder");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("sticky bit") && err.contains("belongs to user 0"),
        "{err}"
    );
    assert_eq!(tree(&shared), before, "nothing written");
    // The same folder given to this user: the sticky rule no longer binds, the run replaces it.
    fn give(path: &Path, uid: u32) {
        std::os::unix::fs::chown(path, Some(uid), Some(uid)).unwrap();
        if path.is_dir() {
            for e in std::fs::read_dir(path).unwrap() {
                give(&e.unwrap().path(), uid);
            }
        }
    }
    give(&out, uid);
    let o = as_user();
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_one_complete_run(&out);
}
