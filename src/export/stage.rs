//! Atomic output: files are written into a hidden staging folder inside the output folder and
//! renamed into place only when the whole run has produced them, so a crash or a bad input
//! never leaves a half-written file and never destroys earlier outputs.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// A set of output files being prepared.
pub struct Staging {
    final_dir: PathBuf,
    tmp_dir: PathBuf,
    files: Vec<String>,
    committed: bool,
}

impl Staging {
    /// Creates the output folder (if needed) and an empty staging folder inside it.
    pub fn new(final_dir: &Path) -> io::Result<Staging> {
        fs::create_dir_all(final_dir)?;
        let tmp_dir = final_dir.join(format!(".panelize-partial-{}", std::process::id()));
        if tmp_dir.exists() {
            fs::remove_dir_all(&tmp_dir)?;
        }
        fs::create_dir_all(&tmp_dir)?;
        Ok(Staging {
            final_dir: final_dir.to_path_buf(),
            tmp_dir,
            files: Vec::new(),
            committed: false,
        })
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

    /// Renames every staged file into the output folder and removes the staging folder.
    pub fn commit(mut self) -> io::Result<Vec<String>> {
        for rel in &self.files {
            let target = self.final_dir.join(rel);
            if let Some(parent) = target.parent() {
                fs::create_dir_all(parent)?;
            }
            fs::rename(self.tmp_dir.join(rel), &target)?;
        }
        self.committed = true;
        fs::remove_dir_all(&self.tmp_dir)?;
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

/// Writes one file atomically (temporary name in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.partial-{}", std::process::id()));
    fs::write(&tmp, bytes)?;
    fs::rename(&tmp, path).inspect_err(|_| {
        let _ = fs::remove_file(&tmp);
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropped_stage_leaves_old_outputs() {
        let d = tempfile::tempdir().unwrap();
        fs::write(d.path().join("report.json"), "old").unwrap();
        {
            let mut s = Staging::new(d.path()).unwrap();
            s.write("report.json", "new").unwrap();
        }
        assert_eq!(
            fs::read_to_string(d.path().join("report.json")).unwrap(),
            "old"
        );
        assert_eq!(fs::read_dir(d.path()).unwrap().count(), 1);
        let mut s = Staging::new(d.path()).unwrap();
        s.write("report.json", "new").unwrap();
        s.write("previews/a.png", "x").unwrap();
        s.commit().unwrap();
        assert_eq!(
            fs::read_to_string(d.path().join("report.json")).unwrap(),
            "new"
        );
        assert!(d.path().join("previews/a.png").exists());
    }
}
