//! Run-directory output: every file lands atomically.
//!
//! **Invariant:** a file in an output directory is either the previous good
//! version or the complete new one, never half written. Files are produced in
//! a hidden staging directory inside the target directory (same file system)
//! and renamed into place by [`OutDir::commit`]; a run that fails before the
//! commit leaves the target directory as it was.

use anyhow::{Context, Result};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to a temporary file beside `path`, syncs it, runs `before_rename`
/// (e.g. moving the old file aside) and renames it over `path`; the temporary file is
/// removed on any failure.
fn write_beside_then_rename(
    path: &Path,
    bytes: &[u8],
    before_rename: impl FnOnce() -> Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .with_context(|| format!("{} is not a file path", path.display()))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> Result<()> {
        let mut file =
            fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        file.write_all(bytes)
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        file.sync_all()
            .with_context(|| format!("cannot sync {}", tmp.display()))?;
        before_rename()?;
        fs::rename(&tmp, path)
            .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))?;
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes `bytes` to `path` atomically: a temporary file next to it, fsync,
/// then rename over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&dir)
        .with_context(|| format!("cannot create directory {}", dir.display()))?;
    write_beside_then_rename(path, bytes, || Ok(()))
}

/// Writes `bytes` to `path` atomically and keeps the file it replaces as `previous`:
/// the new file is written and synced beside `path`, then `path` is renamed to
/// `previous` and the new file to `path`. A kill at any point leaves at least one
/// complete file: `path` (new or old), or `previous` during the instant between the two
/// renames.
pub fn write_rotated(path: &Path, previous: &Path, bytes: &[u8]) -> Result<()> {
    write_beside_then_rename(path, bytes, || {
        if path.exists() {
            fs::rename(path, previous).with_context(|| {
                format!("cannot move {} to {}", path.display(), previous.display())
            })?;
        }
        Ok(())
    })
}

/// An output directory whose files appear together, each atomically, on
/// [`OutDir::commit`]. Dropping an uncommitted `OutDir` removes its staging
/// directory and leaves the target untouched.
#[derive(Debug)]
pub struct OutDir {
    target: PathBuf,
    staging: PathBuf,
    files: Vec<String>,
    committed: bool,
}

impl OutDir {
    /// Prepares `target` (created if missing) with a fresh staging directory.
    pub fn new(target: &Path) -> Result<Self> {
        fs::create_dir_all(target)
            .with_context(|| format!("cannot create output directory {}", target.display()))?;
        let staging = target.join(format!(".krossa-staging-{}", std::process::id()));
        if staging.exists() {
            fs::remove_dir_all(&staging)
                .with_context(|| format!("cannot clear {}", staging.display()))?;
        }
        fs::create_dir(&staging).with_context(|| format!("cannot create {}", staging.display()))?;
        Ok(Self {
            target: target.to_path_buf(),
            staging,
            files: Vec::new(),
            committed: false,
        })
    }

    /// The final directory.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// A path in the staging directory for a writer that needs a file path
    /// (plot backends); the file is moved to `target/name` on commit.
    pub fn staged_path(&mut self, name: &str) -> PathBuf {
        if !self.files.iter().any(|f| f == name) {
            self.files.push(name.to_string());
        }
        self.staging.join(name)
    }

    /// Unstages `name` (nothing if it was not staged).
    pub fn remove(&mut self, name: &str) {
        if let Some(i) = self.files.iter().position(|f| f == name) {
            self.files.remove(i);
            let _ = fs::remove_file(self.staging.join(name));
        }
    }

    /// Stages `bytes` as `target/name`.
    pub fn add(&mut self, name: &str, bytes: impl AsRef<[u8]>) -> Result<()> {
        let path = self.staged_path(name);
        fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))
    }

    /// Stages a value as pretty JSON.
    pub fn add_json<T: serde::Serialize>(&mut self, name: &str, value: &T) -> Result<()> {
        let mut text = serde_json::to_string_pretty(value)?;
        text.push('\n');
        self.add(name, text)
    }

    /// Moves every staged file into the target directory (one atomic rename
    /// each) and returns their final paths.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let mut done = Vec::with_capacity(self.files.len());
        for name in &self.files {
            let from = self.staging.join(name);
            let to = self.target.join(name);
            fs::File::open(&from)
                .and_then(|f| f.sync_all())
                .with_context(|| format!("staged file {} is missing", from.display()))?;
            fs::rename(&from, &to)
                .with_context(|| format!("cannot move {} to {}", from.display(), to.display()))?;
            done.push(to);
        }
        self.committed = true;
        let _ = fs::remove_dir_all(&self.staging);
        Ok(done)
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.staging);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("krossa-out-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn uncommitted_outdir_leaves_target_untouched() {
        let dir = scratch("drop");
        fs::create_dir_all(&dir).unwrap();
        fs::write(dir.join("a.csv"), "old").unwrap();
        {
            let mut out = OutDir::new(&dir).unwrap();
            out.add("a.csv", "new").unwrap();
            out.add("b.csv", "new").unwrap();
        }
        assert_eq!(fs::read_to_string(dir.join("a.csv")).unwrap(), "old");
        assert!(!dir.join("b.csv").exists());
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1, "staging removed");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn commit_moves_all_files() {
        let dir = scratch("commit");
        let mut out = OutDir::new(&dir).unwrap();
        out.add("a.csv", "x").unwrap();
        out.add_json("s.json", &serde_json::json!({"k": 1}))
            .unwrap();
        let files = out.commit().unwrap();
        assert_eq!(files.len(), 2);
        assert_eq!(fs::read_to_string(dir.join("a.csv")).unwrap(), "x");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 2);
        write_atomic(&dir.join("a.csv"), b"y").unwrap();
        assert_eq!(fs::read_to_string(dir.join("a.csv")).unwrap(), "y");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 2, "no temp left");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn rotation_keeps_the_previous_file() {
        let dir = scratch("rotate");
        fs::create_dir_all(&dir).unwrap();
        let (cur, prev) = (dir.join("c.bin"), dir.join("c.prev.bin"));
        write_rotated(&cur, &prev, b"1").unwrap();
        assert_eq!(fs::read(&cur).unwrap(), b"1");
        assert!(!prev.exists());
        write_rotated(&cur, &prev, b"2").unwrap();
        write_rotated(&cur, &prev, b"3").unwrap();
        assert_eq!(fs::read(&cur).unwrap(), b"3");
        assert_eq!(fs::read(&prev).unwrap(), b"2");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 2, "no temp left");
        fs::remove_dir_all(&dir).unwrap();
    }
}
