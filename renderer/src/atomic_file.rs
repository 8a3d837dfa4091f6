//! Atomic file writes, for every file sarnet writes: data goes to a
//! temporary file in the target's directory, is flushed to disk, then
//! renamed over the target, so a crash never leaves a half-written file
//! under the final name. Temporary names carry the process id and a random
//! number (no one can guess them in advance), and a temporary file is
//! created exclusively without following links: a link or file planted
//! under that name is never written through.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes a file atomically through `write`, which gets a buffered writer.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<&File>) -> io::Result<()>,
) -> io::Result<()> {
    let (file, tmp) = temp_beside(path)?;
    let result = (|| {
        {
            let mut w = BufWriter::new(&file);
            write(&mut w)?;
            w.flush()?;
        }
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))
}

/// A number no other process can predict: the standard library's random
/// hash keys (seeded from the OS) mixed with a counter.
fn unpredictable() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    h.finish()
}

/// Creates `.NAME.tmpPID-RANDOM` in `dir` exclusively (`O_EXCL`), not
/// following a link (`O_NOFOLLOW`), trying new names if one exists.
fn create_temp(dir: &Path, name: &str) -> io::Result<(File, std::path::PathBuf)> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW).mode(0o666);
    }
    let mut last = None;
    for _ in 0..16 {
        let tmp = dir.join(format!(".{name}.tmp{}-{}", std::process::id(), unpredictable()));
        match options.open(&tmp) {
            Ok(f) => return Ok((f, tmp)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| io::Error::other("no free temporary name")))
}

/// A new temporary file for `path` in its folder ([`create_temp`]); errors name `path`.
fn temp_beside(path: &Path) -> io::Result<(File, std::path::PathBuf)> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let with_path = |e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", path.display()));
    let name = path
        .file_name()
        .ok_or_else(|| with_path(io::Error::new(io::ErrorKind::InvalidInput, "no file name")))?;
    create_temp(dir, &name.to_string_lossy()).map_err(with_path)
}

/// Whether `name` is a temporary name of [`write_atomic`]: `.NAME.tmpPID-N`.
pub fn is_temp_name(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('.') else { return false };
    let Some((_, tail)) = rest.rsplit_once(".tmp") else { return false };
    let mut parts = tail.splitn(2, '-');
    let digits =
        |s: Option<&str>| s.is_some_and(|s| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()));
    digits(parts.next()) && digits(parts.next())
}

/// Removes the temporary files a killed writer left in `dir` (regular files
/// with [`is_temp_name`] names; nothing else is touched). Returns how many.
pub fn remove_stale_temp_files(dir: &Path) -> io::Result<usize> {
    let mut removed = 0;
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let stale =
            entry.file_type()?.is_file() && entry.file_name().to_str().is_some_and(is_temp_name);
        if stale {
            std::fs::remove_file(entry.path())?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// The error of a failed atomic write without the path it starts with, for
/// callers whose own error type names the path.
pub fn without_path(path: &Path, e: io::Error) -> io::Error {
    let text = e.to_string();
    match text.strip_prefix(&format!("{}: ", path.display())) {
        Some(rest) => io::Error::new(e.kind(), rest.to_string()),
        None => e,
    }
}

/// Writes `bytes` to `path` only if no file of that name exists, atomically
/// (written under a temporary name, then hard-linked to `path`, which fails
/// if it exists). Returns false, writing nothing, when it existed.
pub fn write_new_atomic(path: &Path, bytes: &[u8]) -> io::Result<bool> {
    let with_path = |e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", path.display()));
    let (mut file, tmp) = temp_beside(path)?;
    let result = (|| {
        file.write_all(bytes)?;
        file.sync_all()?;
        match std::fs::hard_link(&tmp, path) {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Ok(false),
            Err(e) => Err(e),
        }
    })();
    let _ = std::fs::remove_file(&tmp);
    result.map_err(with_path)
}

/// Writes bytes atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_replace_and_leave_no_temp_files() {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let p = dir.path().join("a.txt");
        write_bytes_atomic(&p, b"one").unwrap();
        write_bytes_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        assert!(is_temp_name(".epoch-0002.safetensors.tmp4242-7"));
        assert!(!is_temp_name("epoch-0002.safetensors") && !is_temp_name(".a.tmp12"));
        std::fs::write(dir.path().join(".a.txt.tmp99-0"), b"half").unwrap();
        assert_eq!(remove_stale_temp_files(dir.path()).unwrap(), 1);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        let q = dir.path().join("new.json");
        assert!(write_new_atomic(&q, b"first").unwrap());
        assert!(!write_new_atomic(&q, b"second").unwrap());
        assert_eq!(std::fs::read(&q).unwrap(), b"first");
        std::fs::remove_file(&q).unwrap();
        let err = write_bytes_atomic(&dir.path().join("missing/b.txt"), b"x").unwrap_err();
        assert!(err.to_string().contains("missing/b.txt"), "{err}");
    }

    /// A link under the target's name is replaced, never written through,
    /// and two temporary names of one process differ unpredictably.
    #[cfg(unix)]
    #[test]
    fn links_are_never_followed() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, b"keep").unwrap();
        let target = dir.path().join("depth.exr");
        std::os::unix::fs::symlink(&victim, &target).unwrap();
        write_bytes_atomic(&target, b"new").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        assert!(!std::fs::symlink_metadata(&target).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        let (a, pa) = create_temp(dir.path(), "x").unwrap();
        let (b, pb) = create_temp(dir.path(), "x").unwrap();
        drop((a, b));
        assert_ne!(pa, pb);
        assert!(is_temp_name(pa.file_name().unwrap().to_str().unwrap()));
        // An existing name is never opened again.
        std::os::unix::fs::symlink(&victim, dir.path().join(".y.tmp1-1")).unwrap();
        let mut o = std::fs::OpenOptions::new();
        o.write(true).create_new(true);
        assert!(o.open(dir.path().join(".y.tmp1-1")).is_err());
    }
}
