//! One writer per output: every command that writes an output folder
//! (`dataset build`, `dataset merge`, `dataset export`, `train`, `eval`, ...)
//! holds a lock file in it for as long as it writes. A second run of the
//! same work stops at once and names the holder (host, PID, command).
//!
//! The lock is an advisory `flock` on `DIR/.sarnet-lock[-SCOPE]`, so it is
//! released by the kernel when the holder exits, however it exits: a killed
//! run never leaves a stale lock. The file holds the holder's description as
//! JSON and is removed when the lock is dropped. `--shard I/N` tasks of one
//! build each lock their own scope, so they write side by side.
//!
//! Not guaranteed: `flock` between machines on network file systems that do
//! not support it (NFS before v4 without a lock daemon). There each cluster
//! task should get its own `--shard`, which is what the scheduler does anyway.

use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

/// Who holds a lock.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Holder {
    pub host: String,
    pub pid: u32,
    /// What the holder is doing, e.g. `dataset build --shard 3/8`.
    pub command: String,
}

impl Holder {
    fn this_process(command: &str) -> Holder {
        Holder { host: host_name(), pid: std::process::id(), command: command.to_string() }
    }
}

/// A held lock; released (and its file removed) on drop.
#[derive(Debug)]
pub struct OutputLock {
    file: File,
    path: PathBuf,
}

/// The lock was not taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error(
        "{dir}: another sarnet run is writing here: `{}` on host {}, PID {} (lock file {}); \
         wait for it to finish or choose another output",
        holder.command, holder.host, holder.pid, path.display()
    )]
    Held { dir: PathBuf, path: PathBuf, holder: Holder },
    #[error("{}: cannot take the output lock: {message}", path.display())]
    Io { path: PathBuf, message: String },
    #[error("{}: {message}", dir.display())]
    Folder { dir: PathBuf, message: String },
}

/// Creates the output folder `dir` (a file there is refused by name) and
/// takes its lock for `scope`.
pub fn lock_output_dir(
    dir: &Path,
    scope: Option<&str>,
    command: &str,
) -> Result<OutputLock, LockError> {
    let folder = |message: String| LockError::Folder { dir: dir.to_path_buf(), message };
    if dir.exists() && !dir.is_dir() {
        return Err(folder("exists and is not a folder; the output must be a folder".into()));
    }
    std::fs::create_dir_all(dir).map_err(|e| folder(format!("cannot create the folder: {e}")))?;
    OutputLock::acquire(dir, scope, command)
}

/// The machine's host name (`/proc/sys/kernel/hostname`, then `$HOSTNAME`).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// The lock file of `dir` for `scope` (`None`: the whole folder).
pub fn lock_path(dir: &Path, scope: Option<&str>) -> PathBuf {
    match scope {
        None => dir.join(".sarnet-lock"),
        Some(s) => dir.join(format!(".sarnet-lock-{s}")),
    }
}

/// Whether `name` is a lock file name of this module.
pub fn is_lock_name(name: &str) -> bool {
    name == ".sarnet-lock" || name.starts_with(".sarnet-lock-")
}

impl OutputLock {
    /// Takes the lock of `dir` (which must exist) for `scope`, describing
    /// this process as running `command`; fails at once, naming the holder,
    /// if another process holds it.
    pub fn acquire(
        dir: &Path,
        scope: Option<&str>,
        command: &str,
    ) -> Result<OutputLock, LockError> {
        let path = lock_path(dir, scope);
        let io_err = |e: io::Error| LockError::Io { path: path.clone(), message: e.to_string() };
        // A holder removes the file on release; a file opened just before
        // that is a stale inode, so lock, then check the name still leads to it.
        for _ in 0..100 {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io_err)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let mut text = String::new();
                    let _ = file.read_to_string(&mut text);
                    let holder = serde_json::from_str(&text).unwrap_or(Holder {
                        host: "unknown".into(),
                        pid: 0,
                        command: "(starting)".into(),
                    });
                    return Err(LockError::Held { dir: dir.to_path_buf(), path, holder });
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(io_err(e)),
            }
            if !same_file(&file, &path) {
                continue;
            }
            let text = serde_json::to_string(&Holder::this_process(command)).expect("serializes");
            file.set_len(0).map_err(io_err)?;
            file.write_all(text.as_bytes()).map_err(io_err)?;
            file.flush().map_err(io_err)?;
            return Ok(OutputLock { file, path });
        }
        Err(io_err(io::Error::other("the lock file keeps being replaced")))
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_: &File, path: &Path) -> bool {
    path.exists()
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // Remove while still holding it, so no one locks the old inode after.
        let _ = std::fs::remove_file(&self.path);
        let _ = self.file.unlock();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_and_named() {
        let dir = tempfile::tempdir().unwrap();
        let a = OutputLock::acquire(dir.path(), None, "train --out x").unwrap();
        let e = OutputLock::acquire(dir.path(), None, "train --out x").unwrap_err();
        let text = e.to_string();
        assert!(text.contains("`train --out x` on host"), "{text}");
        assert!(text.contains(&format!("PID {}", std::process::id())), "{text}");
        // Another scope is another lock.
        let b = OutputLock::acquire(dir.path(), Some("shard-1-of-2"), "build").unwrap();
        drop(a);
        assert!(!lock_path(dir.path(), None).exists());
        let _again = OutputLock::acquire(dir.path(), None, "train").unwrap();
        assert!(is_lock_name(b.path().file_name().unwrap().to_str().unwrap()));
    }
}
