//! Outputs of several files (`render`, `eval`, `export`) published whole: the
//! files are written into a hidden folder beside the target, which then
//! replaces the target by two renames. A reader of the target sees the
//! earlier output or the new one, never a mix (an interrupted run leaves the
//! earlier output as it was, and its hidden folder, removed by the next run).
//!
//! A target that exists must hold only files the command itself writes (an
//! earlier output of it); anything else there is refused, so a user's folder
//! is never replaced by mistake. The parent folder holds the output's lock
//! (`.sarnet-lock-NAME`, see [`output_lock`](crate::output_lock)) while staging.

use crate::output_lock::{LockError, OutputLock};
use std::path::{Path, PathBuf};

/// A staged output folder; removed on drop unless published.
#[derive(Debug)]
pub struct StagedDir {
    target: PathBuf,
    stage: PathBuf,
    published: bool,
    _lock: OutputLock,
}

/// Staging or publishing failed.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error(transparent)]
    Lock(#[from] LockError),
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
}

fn io_error(path: &Path, e: impl std::fmt::Display) -> StageError {
    StageError::Io { path: path.to_path_buf(), message: e.to_string() }
}

/// Whether `name` is a hidden stage or old-output folder of this module.
pub fn is_stage_name(name: &str) -> bool {
    name.starts_with('.') && (name.contains(".stage-") || name.contains(".old-"))
}

impl StagedDir {
    /// Starts a staged output for `target`, taking its lock (a second run into
    /// the same target stops here, naming the first) and removing stage
    /// folders an interrupted run of it left.
    pub fn new(target: &Path, command: &str) -> Result<StagedDir, StageError> {
        let name = target
            .file_name()
            .ok_or_else(|| io_error(target, "the output needs a folder name"))?
            .to_string_lossy()
            .into_owned();
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| io_error(&parent, e))?;
        if target.exists() && !target.is_dir() {
            return Err(io_error(
                target,
                "exists and is not a folder; the output must be a folder",
            ));
        }
        let lock = OutputLock::acquire(&parent, Some(&name), command)?;
        let prefix = [format!(".{name}.stage-"), format!(".{name}.old-")];
        for entry in std::fs::read_dir(&parent).map_err(|e| io_error(&parent, e))? {
            let entry = entry.map_err(|e| io_error(&parent, e))?;
            let n = entry.file_name().to_string_lossy().into_owned();
            if prefix.iter().any(|p| n.starts_with(p.as_str())) {
                std::fs::remove_dir_all(entry.path()).map_err(|e| io_error(&entry.path(), e))?;
            }
        }
        let stage = parent.join(format!("{}{}", prefix[0], std::process::id()));
        std::fs::create_dir(&stage).map_err(|e| io_error(&stage, e))?;
        Ok(StagedDir { target: target.to_path_buf(), stage, published: false, _lock: lock })
    }

    /// The folder to write the files into.
    pub fn path(&self) -> &Path {
        &self.stage
    }

    /// The final folder.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Replaces the target by the staged folder. An existing target must
    /// hold only entries for which `owned` is true (files this command
    /// writes); else it is left alone and the error names what is in it.
    pub fn publish(mut self, owned: impl Fn(&str) -> bool) -> Result<(), StageError> {
        let target = self.target.clone();
        if target.is_dir() {
            let mut foreign = Vec::new();
            for entry in std::fs::read_dir(&target).map_err(|e| io_error(&target, e))? {
                let entry = entry.map_err(|e| io_error(&target, e))?;
                let n = entry.file_name().to_string_lossy().into_owned();
                if !owned(&n) || !entry.file_type().map_err(|e| io_error(&target, e))?.is_file() {
                    foreign.push(n);
                }
            }
            if !foreign.is_empty() {
                foreign.sort();
                return Err(io_error(
                    &target,
                    format!(
                        "holds files this command does not write ({}); it is replaced only \
                         when it holds an earlier output alone: choose a new or empty folder",
                        foreign.join(", ")
                    ),
                ));
            }
            let old = self.stage.with_file_name(
                self.stage.file_name().unwrap().to_string_lossy().replace(".stage-", ".old-"),
            );
            std::fs::rename(&target, &old).map_err(|e| io_error(&target, e))?;
            if let Err(e) = std::fs::rename(&self.stage, &target) {
                let _ = std::fs::rename(&old, &target);
                return Err(io_error(&target, e));
            }
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&self.stage, &target).map_err(|e| io_error(&target, e))?;
        }
        self.published = true;
        Ok(())
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.published {
            let _ = std::fs::remove_dir_all(&self.stage);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_are_replaced_whole_and_foreign_folders_kept() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("render");
        let owned = |n: &str| ["a.txt", "b.txt"].contains(&n);
        let s = StagedDir::new(&out, "render").unwrap();
        std::fs::write(s.path().join("a.txt"), "1").unwrap();
        std::fs::write(s.path().join("b.txt"), "1").unwrap();
        s.publish(owned).unwrap();
        // A second run that writes only a.txt leaves no b.txt of the first.
        let s = StagedDir::new(&out, "render").unwrap();
        assert!(StagedDir::new(&out, "render").unwrap_err().to_string().contains("another"));
        std::fs::write(s.path().join("a.txt"), "2").unwrap();
        s.publish(owned).unwrap();
        assert_eq!(std::fs::read_to_string(out.join("a.txt")).unwrap(), "2");
        assert!(!out.join("b.txt").exists());
        // An unpublished stage disappears and the output stays.
        drop(StagedDir::new(&out, "render").unwrap());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // A folder with other files is not replaced.
        std::fs::write(out.join("thesis.tex"), "mine").unwrap();
        let s = StagedDir::new(&out, "render").unwrap();
        let e = s.publish(owned).unwrap_err().to_string();
        assert!(e.contains("thesis.tex"), "{e}");
        assert!(out.join("thesis.tex").exists() && out.join("a.txt").exists());
        assert!(is_stage_name(".render.stage-12") && !is_stage_name("render"));
    }
}
