//! All-or-nothing output folders.
//!
//! A run claims its output folder before any work ([`OutputLock::acquire`]): an exclusive lock
//! on a small lock file beside the folder, so a second run into the same folder exits at once
//! instead of mixing its files with the first. The run's files are written into a fresh staging
//! folder beside the output folder ([`Staging`]) and swapped in whole by one atomic rename
//! (`RENAME_EXCHANGE` on Linux), so the folder always holds exactly one run's complete set:
//! a kill at any moment leaves the old set or the new one, never a mix, and files of earlier
//! runs never linger. Staging folders left by killed runs are removed by the next run.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Marks the names of a folder's staging and lock files: `.<folder>.panelize-…`.
const SIDE_INFIX: &str = ".panelize-";

/// Why an output folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Another run holds the folder.
    #[error(
        "{dir}: the output folder is in use by another panelize run{holder}; wait for it to finish or choose another --out"
    )]
    InUse {
        /// The output folder.
        dir: PathBuf,
        /// ` (process N)` when the lock file names its holder.
        holder: String,
    },
    /// The path exists but is not a folder.
    #[error("{dir}: exists and is not a folder; give a folder for the outputs (--out)")]
    NotAFolder {
        /// The output path.
        dir: PathBuf,
    },
    /// The folder has files but none of an earlier run: replacing it would delete them.
    #[error(
        "{dir}: the folder is not empty and holds no report.json of an earlier panelize run; \
         the output folder is replaced as a whole, so give an empty or new folder (--out)"
    )]
    NotAnOutputFolder {
        /// The output folder.
        dir: PathBuf,
    },
    /// An input of the job lies inside the output folder, which the run replaces.
    #[error(
        "{dir}: the output folder contains the job's input {input}, and a run replaces the \
         folder as a whole; choose an output folder that holds no inputs (--out)"
    )]
    ContainsInput {
        /// The output folder.
        dir: PathBuf,
        /// The input inside it.
        input: PathBuf,
    },
    /// A file-system operation failed.
    #[error("{path}: {source}")]
    Io {
        /// File or folder concerned.
        path: PathBuf,
        /// Underlying error.
        source: io::Error,
    },
}

fn io_at(path: &Path) -> impl FnOnce(io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The output folder, claimed for one run.
#[derive(Debug)]
pub struct OutputLock {
    /// The output folder (symbolic links to it resolved).
    dir: PathBuf,
    /// Its parent, where the lock and staging folders live.
    parent: PathBuf,
    /// Its file name.
    name: String,
    /// Held open: the exclusive lock lasts as long as the file handle.
    _lock: File,
}

impl OutputLock {
    /// Claims `out_dir` for one run: checks that replacing it loses nothing (`inputs` are the
    /// job's input files), takes the folder's lock and removes staging folders of killed runs.
    /// Creates nothing but the output folder's parent and its lock file.
    pub fn acquire(out_dir: &Path, inputs: &[PathBuf]) -> Result<OutputLock, OutputError> {
        let dir = resolve_out_dir(out_dir)?;
        let parent = dir.parent().map(Path::to_path_buf).unwrap_or_default();
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| OutputError::NotAFolder {
                dir: out_dir.to_path_buf(),
            })?;
        for input in inputs {
            if let Ok(input) = fs::canonicalize(input)
                && input.starts_with(&dir)
            {
                return Err(OutputError::ContainsInput {
                    dir: out_dir.to_path_buf(),
                    input,
                });
            }
        }
        fs::create_dir_all(&parent).map_err(io_at(&parent))?;
        let lock_path = parent.join(format!(".{name}{SIDE_INFIX}lock"));
        let mut lock = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(io_at(&lock_path))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let holder = fs::read_to_string(&lock_path)
                    .ok()
                    .and_then(|t| t.trim().parse::<u32>().ok())
                    .map(|pid| format!(" (process {pid})"))
                    .unwrap_or_default();
                return Err(OutputError::InUse {
                    dir: out_dir.to_path_buf(),
                    holder,
                });
            }
            Err(fs::TryLockError::Error(e)) => return Err(io_at(&lock_path)(e)),
        }
        lock.set_len(0).map_err(io_at(&lock_path))?;
        write!(lock, "{}", std::process::id()).map_err(io_at(&lock_path))?;
        let claimed = OutputLock {
            dir,
            parent,
            name,
            _lock: lock,
        };
        claimed.clean_leftovers()?;
        claimed.check_replaceable(out_dir)?;
        Ok(claimed)
    }

    /// The output folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Staging folders of runs that were killed (with the lock held, no other run has one).
    /// A run killed between the swap and the removal of the old set left that set in a staging
    /// folder; one killed mid-swap on a system without an atomic exchange left the old set
    /// there and no output folder, so it is put back first.
    fn clean_leftovers(&self) -> Result<(), OutputError> {
        let prefix = format!(".{}{SIDE_INFIX}", self.name);
        let Ok(entries) = fs::read_dir(&self.parent) else {
            return Ok(());
        };
        let mut leftovers: Vec<PathBuf> = entries
            .filter_map(Result::ok)
            .filter(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                n.starts_with(&prefix) && !n.ends_with("lock")
            })
            .map(|e| e.path())
            .collect();
        leftovers.sort();
        if !self.dir.exists()
            && let Some(pos) = leftovers.iter().position(|p| {
                p.to_string_lossy().contains(&format!("{SIDE_INFIX}old-"))
                    && p.join("report.json").is_file()
            })
        {
            let old = leftovers.remove(pos);
            fs::rename(&old, &self.dir).map_err(io_at(&self.dir))?;
        }
        for p in leftovers {
            if p.symlink_metadata().is_ok_and(|m| m.is_dir()) {
                fs::remove_dir_all(&p).map_err(io_at(&p))?;
            } else {
                fs::remove_file(&p).map_err(io_at(&p))?;
            }
        }
        Ok(())
    }

    /// The folder may be replaced whole only when it is new, empty or an earlier run's.
    fn check_replaceable(&self, given: &Path) -> Result<(), OutputError> {
        let Ok(meta) = self.dir.symlink_metadata() else {
            return Ok(());
        };
        if !meta.is_dir() {
            return Err(OutputError::NotAFolder {
                dir: given.to_path_buf(),
            });
        }
        let empty = fs::read_dir(&self.dir)
            .map_err(io_at(&self.dir))?
            .next()
            .is_none();
        if empty || self.dir.join("report.json").is_file() {
            Ok(())
        } else {
            Err(OutputError::NotAnOutputFolder {
                dir: given.to_path_buf(),
            })
        }
    }

    /// Starts the staging folder of this run, beside the output folder.
    pub fn stage(self) -> Result<Staging, OutputError> {
        let tmp_dir = self.side_path("new");
        fs::create_dir(&tmp_dir).map_err(io_at(&tmp_dir))?;
        Ok(Staging {
            lock: self,
            tmp_dir,
            files: Vec::new(),
            committed: false,
        })
    }

    fn side_path(&self, what: &str) -> PathBuf {
        self.parent.join(format!(
            ".{}{SIDE_INFIX}{what}-{}",
            self.name,
            std::process::id()
        ))
    }
}

/// The output folder as an absolute path with symbolic links resolved, so the swap replaces
/// the real folder and a link to it stays a link.
fn resolve_out_dir(out_dir: &Path) -> Result<PathBuf, OutputError> {
    if let Ok(real) = fs::canonicalize(out_dir) {
        return Ok(real);
    }
    let absolute = std::path::absolute(out_dir).map_err(io_at(out_dir))?;
    // Resolve the deepest existing ancestor; the rest does not exist yet.
    let mut existing = absolute.clone();
    let mut rest = Vec::new();
    while !existing.exists() {
        match (existing.file_name(), existing.parent()) {
            (Some(n), Some(p)) => {
                rest.push(n.to_os_string());
                existing = p.to_path_buf();
            }
            _ => break,
        }
    }
    let mut real = fs::canonicalize(&existing).unwrap_or(existing);
    for n in rest.into_iter().rev() {
        if n == ".." {
            real.pop();
        } else if n != "." {
            real.push(n);
        }
    }
    Ok(real)
}

/// A run's output files being prepared in a staging folder; the output folder's lock is held
/// until the staging folder is swapped in or dropped.
pub struct Staging {
    lock: OutputLock,
    tmp_dir: PathBuf,
    files: Vec<String>,
    committed: bool,
}

/// Writes whole files into a staging folder from any thread (see [`Staging::writer`]).
#[derive(Debug, Clone)]
pub struct StagedWriter {
    tmp_dir: PathBuf,
}

impl StagedWriter {
    /// Writes `rel` (e.g. `previews/model.png`, parents created) into the staging folder.
    pub fn write(&self, rel: &str, bytes: &[u8]) -> io::Result<()> {
        let p = self.tmp_dir.join(rel);
        if let Some(parent) = p.parent() {
            fs::create_dir_all(parent)?;
        }
        fs::write(p, bytes)
    }
}

impl Staging {
    /// A writer into this staging folder for threads that format files side by side: each
    /// writes its files as soon as they are made. What it writes is listed in
    /// [`Staging::files`] once recorded with [`Staging::path`], in the order the caller
    /// chooses (so the list does not depend on which thread finished first).
    pub fn writer(&self) -> StagedWriter {
        StagedWriter {
            tmp_dir: self.tmp_dir.clone(),
        }
    }

    /// Path in the staging folder for `rel` (e.g. `previews/model.png`); parents are created.
    pub fn path(&mut self, rel: &str) -> io::Result<PathBuf> {
        let p = self.tmp_dir.join(rel);
        if let Some(parent) = p.parent() {
            fs::create_dir_all(parent)?;
        }
        if !self.files.iter().any(|f| f == rel) {
            self.files.push(rel.to_string());
        }
        Ok(p)
    }

    /// Writes a whole file into the staging folder.
    pub fn write(&mut self, rel: &str, bytes: impl AsRef<[u8]>) -> io::Result<()> {
        let p = self.path(rel)?;
        fs::write(p, bytes)
    }

    /// Relative names of the files staged so far, in order.
    pub fn files(&self) -> &[String] {
        &self.files
    }

    /// Swaps the staging folder in for the output folder in one step, then removes the
    /// earlier run's set.
    pub fn commit(mut self) -> Result<Vec<String>, OutputError> {
        let dir = self.lock.dir.clone();
        if dir.symlink_metadata().is_ok() {
            let old = match exchange(&self.tmp_dir, &dir) {
                Ok(()) => self.tmp_dir.clone(),
                Err(_) => {
                    // No atomic exchange here: move the old set aside first; a kill between the
                    // two renames is repaired by the next run (`clean_leftovers`).
                    let old = self.lock.side_path("old");
                    fs::rename(&dir, &old).map_err(io_at(&dir))?;
                    fs::rename(&self.tmp_dir, &dir).map_err(io_at(&dir))?;
                    old
                }
            };
            self.committed = true;
            fs::remove_dir_all(&old).map_err(io_at(&old))?;
        } else {
            fs::rename(&self.tmp_dir, &dir).map_err(io_at(&dir))?;
            self.committed = true;
        }
        Ok(std::mem::take(&mut self.files))
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.tmp_dir);
        }
    }
}

/// Exchanges two paths atomically (both must exist).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let ca = CString::new(a.as_os_str().as_bytes()).map_err(io::Error::other)?;
    let cb = CString::new(b.as_os_str().as_bytes()).map_err(io::Error::other)?;
    // SAFETY: both paths are valid NUL-terminated strings that outlive the call.
    let r = unsafe {
        libc::syscall(
            libc::SYS_renameat2,
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Exchanges two paths atomically: not available here, so the caller falls back.
#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> io::Result<()> {
    Err(io::Error::new(
        io::ErrorKind::Unsupported,
        "no atomic exchange",
    ))
}

/// Writes one regular file atomically (a new temporary file in the same folder, then a
/// rename). Refuses to replace anything but a regular file: a device, a folder or a symbolic
/// link at `path` stays as it is.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    if let Ok(meta) = path.symlink_metadata()
        && !meta.is_file()
    {
        return Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            "exists and is not a regular file; give the path of a regular file or a new one",
        ));
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
    let tmp = dir.join(format!(".{name}{SIDE_INFIX}{}", std::process::id()));
    let written = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .and_then(|mut f| f.write_all(bytes));
    written
        .and_then(|()| fs::rename(&tmp, path))
        .inspect_err(|_| {
            let _ = fs::remove_file(&tmp);
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    fn run(out: &Path, files: &[(&str, &str)]) {
        let mut s = OutputLock::acquire(out, &[]).unwrap().stage().unwrap();
        for (name, text) in files {
            s.write(name, text).unwrap();
        }
        s.commit().unwrap();
    }

    #[test]
    fn dropped_stage_leaves_old_outputs() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        run(&out, &[("report.json", "old")]);
        {
            let mut s = OutputLock::acquire(&out, &[]).unwrap().stage().unwrap();
            s.write("report.json", "new").unwrap();
        }
        assert_eq!(fs::read_to_string(out.join("report.json")).unwrap(), "old");
        assert_eq!(names(&out), ["report.json"]);
        assert_eq!(names(d.path()), [".out.panelize-lock", "out"]);
    }

    #[test]
    fn commit_replaces_the_whole_folder() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        run(
            &out,
            &[
                ("report.json", "1"),
                ("nc1/B-0.nc1", "a"),
                ("nc1/B-1.nc1", "b"),
            ],
        );
        run(&out, &[("report.json", "2"), ("nc1/B-0.nc1", "c")]);
        assert_eq!(names(&out), ["nc1", "report.json"]);
        assert_eq!(names(&out.join("nc1")), ["B-0.nc1"]);
        assert_eq!(fs::read_to_string(out.join("report.json")).unwrap(), "2");
        assert_eq!(names(d.path()), [".out.panelize-lock", "out"]);
    }

    #[test]
    fn a_second_run_into_a_held_folder_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let held = OutputLock::acquire(&out, &[]).unwrap();
        let err = OutputLock::acquire(&out, &[]).unwrap_err();
        assert!(matches!(err, OutputError::InUse { .. }), "{err}");
        assert!(err.to_string().contains("in use"), "{err}");
        drop(held);
        OutputLock::acquire(&out, &[]).unwrap();
    }

    #[test]
    fn leftovers_of_killed_runs_are_removed() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        run(&out, &[("report.json", "1")]);
        let killed = d.path().join(".out.panelize-new-999999");
        fs::create_dir_all(killed.join("nc1")).unwrap();
        fs::write(killed.join("nc1/B-0.nc1"), "x").unwrap();
        run(&out, &[("report.json", "2")]);
        assert_eq!(names(d.path()), [".out.panelize-lock", "out"]);
    }

    #[test]
    fn an_old_set_moved_aside_is_put_back() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let aside = d.path().join(".out.panelize-old-999999");
        fs::create_dir_all(&aside).unwrap();
        fs::write(aside.join("report.json"), "1").unwrap();
        let lock = OutputLock::acquire(&out, &[]).unwrap();
        assert_eq!(fs::read_to_string(out.join("report.json")).unwrap(), "1");
        drop(lock);
    }

    #[test]
    fn folders_that_are_not_outputs_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("work");
        fs::create_dir_all(&out).unwrap();
        fs::write(out.join("roof.obj"), "v 0 0 0").unwrap();
        let err = OutputLock::acquire(&out, &[]).unwrap_err();
        assert!(
            matches!(err, OutputError::NotAnOutputFolder { .. }),
            "{err}"
        );
        let err = OutputLock::acquire(&out, &[out.join("roof.obj")]).unwrap_err();
        assert!(matches!(err, OutputError::ContainsInput { .. }), "{err}");
        fs::write(d.path().join("file"), "").unwrap();
        let err = OutputLock::acquire(&d.path().join("file"), &[]).unwrap_err();
        assert!(matches!(err, OutputError::NotAFolder { .. }), "{err}");
        assert_eq!(names(&out), ["roof.obj"]);
    }

    #[cfg(unix)]
    #[test]
    fn symbolic_links_in_the_old_folder_are_not_followed() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("out");
        let elsewhere = d.path().join("elsewhere");
        fs::create_dir_all(&elsewhere).unwrap();
        fs::write(elsewhere.join("keep.txt"), "mine").unwrap();
        run(&out, &[("report.json", "1")]);
        std::os::unix::fs::symlink(&elsewhere, out.join("nc1")).unwrap();
        run(&out, &[("report.json", "2"), ("nc1/B-0.nc1", "x")]);
        assert_eq!(names(&elsewhere), ["keep.txt"]);
        assert!(!out.join("nc1").symlink_metadata().unwrap().is_symlink());
        // A link to the output folder itself stays a link; its target is replaced.
        let link = d.path().join("link");
        std::os::unix::fs::symlink(&out, &link).unwrap();
        run(&link, &[("report.json", "3")]);
        assert!(link.symlink_metadata().unwrap().is_symlink());
        assert_eq!(fs::read_to_string(out.join("report.json")).unwrap(), "3");
    }

    #[cfg(unix)]
    #[test]
    fn write_atomic_refuses_special_files() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("t.json");
        write_atomic(&target, b"1").unwrap();
        write_atomic(&target, b"2").unwrap();
        assert_eq!(fs::read_to_string(&target).unwrap(), "2");
        std::os::unix::fs::symlink(&target, d.path().join("l.json")).unwrap();
        assert!(write_atomic(&d.path().join("l.json"), b"3").is_err());
        assert!(write_atomic(d.path(), b"3").is_err());
        assert!(write_atomic(Path::new("/dev/null"), b"3").is_err());
        assert_eq!(fs::read_to_string(&target).unwrap(), "2");
        assert_eq!(names(d.path()), ["l.json", "t.json"]);
    }
}
