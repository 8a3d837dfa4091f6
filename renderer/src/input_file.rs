//! Opening the files sarnet reads, so that no input can hang it or make it
//! allocate without bound: only regular files are read (a FIFO blocks
//! forever, `/dev/zero` never ends), never more bytes than the caller allows,
//! and a path written inside a file (a glTF buffer, an OBJ `mtllib`, a
//! manifest's shard) only inside the folder that file belongs to.

use std::fs::File;
use std::io::{self, Read};
use std::path::{Component, Path, PathBuf};

/// The most bytes a text file sarnet reads (scene, manifest, build.json,
/// template, list, results) may have.
pub const MAX_TEXT_FILE_BYTES: u64 = 256 << 20;

/// The most bytes a binary input (mesh, glTF buffer, model, checkpoint, PyTorch file) may have.
pub const MAX_BINARY_FILE_BYTES: u64 = 4 << 30;

fn error(path: &Path, kind: io::ErrorKind, message: impl std::fmt::Display) -> io::Error {
    io::Error::new(kind, format!("{}: {message}", path.display()))
}

/// What a non-regular file is, in words.
fn kind_name(t: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    }
}

/// Opens `path` for reading if it is a regular file (after links). Opening
/// does not block on a FIFO; a folder, FIFO, device or socket is refused by
/// name. Errors keep the kind of the underlying error (`NotFound` stays
/// `NotFound`) and start with the path.
pub fn open_regular(path: &Path) -> io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(|e| error(path, e.kind(), e))?;
    let meta = file.metadata().map_err(|e| error(path, e.kind(), e))?;
    if !meta.is_file() {
        return Err(error(
            path,
            io::ErrorKind::InvalidInput,
            format!("{}, expected a regular file", kind_name(meta.file_type())),
        ));
    }
    Ok(file)
}

/// The whole of a regular file, refused when it is larger than `max_bytes`.
pub fn read_regular(path: &Path, max_bytes: u64) -> io::Result<Vec<u8>> {
    let file = open_regular(path)?;
    let len = file.metadata().map_err(|e| error(path, e.kind(), e))?.len();
    if len > max_bytes {
        return Err(error(
            path,
            io::ErrorKind::InvalidData,
            format!("{len} bytes, more than the {max_bytes} this file may have"),
        ));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    // A file that grows while being read still stops at the limit.
    file.take(max_bytes + 1).read_to_end(&mut bytes).map_err(|e| error(path, e.kind(), e))?;
    if bytes.len() as u64 > max_bytes {
        return Err(error(path, io::ErrorKind::InvalidData, "grew past its limit while read"));
    }
    Ok(bytes)
}

/// At most the first `max_bytes` of a regular file (for a glTF buffer: its
/// declared `byteLength`).
pub fn read_regular_prefix(path: &Path, max_bytes: u64) -> io::Result<Vec<u8>> {
    let file = open_regular(path)?;
    let mut bytes = Vec::new();
    file.take(max_bytes).read_to_end(&mut bytes).map_err(|e| error(path, e.kind(), e))?;
    Ok(bytes)
}

/// A text file (UTF-8, a leading byte-order mark dropped) of at most
/// [`MAX_TEXT_FILE_BYTES`].
pub fn read_text(path: &Path) -> io::Result<String> {
    let bytes = read_regular(path, MAX_TEXT_FILE_BYTES)?;
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes);
    String::from_utf8(bytes.to_vec()).map_err(|e| {
        error(
            path,
            io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {} is invalid)", e.utf8_error().valid_up_to()),
        )
    })
}

/// `name`, a relative path written in a file that lives in `root`, joined to
/// `root` if it stays inside: no absolute path, no `..`, no drive prefix, and
/// (when it exists) no link that leads outside `root`. The error says why,
/// without the path of the file that held `name` (the caller adds it).
pub fn confined(root: &Path, name: &str) -> Result<PathBuf, String> {
    if name.is_empty() {
        return Err("an empty file name".into());
    }
    let rel = Path::new(name);
    for c in rel.components() {
        match c {
            Component::Normal(_) | Component::CurDir => {}
            Component::ParentDir => {
                return Err(format!("'{name}' leads out of {} ('..')", root.display()))
            }
            Component::RootDir | Component::Prefix(_) => {
                return Err(format!(
                    "'{name}' is an absolute path; only files inside {} are read",
                    root.display()
                ))
            }
        }
    }
    let joined = root.join(rel);
    if let (Ok(real), Ok(real_root)) = (joined.canonicalize(), root.canonicalize()) {
        if !real.starts_with(&real_root) {
            return Err(format!(
                "'{name}' is a link to {}, outside {}",
                real.display(),
                root.display()
            ));
        }
    }
    Ok(joined)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_bounded_regular_files_inside_the_root_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        std::fs::write(&p, b"\xEF\xBB\xBF{\"x\": 1}").unwrap();
        assert_eq!(read_text(&p).unwrap(), "{\"x\": 1}");
        let e = read_regular(&p, 4).unwrap_err().to_string();
        assert!(e.contains("a.txt") && e.contains("more than the 4"), "{e}");
        assert_eq!(read_regular_prefix(&p, 3).unwrap(), b"\xEF\xBB\xBF");
        let e = open_regular(dir.path()).unwrap_err().to_string();
        assert!(e.contains("a folder, expected a regular file"), "{e}");
        let e = open_regular(Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("/dev/zero: a device"), "{e}");
        let missing = open_regular(&dir.path().join("none")).unwrap_err();
        assert_eq!(missing.kind(), io::ErrorKind::NotFound);

        assert_eq!(confined(dir.path(), "a.txt").unwrap(), p);
        assert!(confined(dir.path(), "../a.txt").unwrap_err().contains("'..'"));
        assert!(confined(dir.path(), "/etc/passwd").unwrap_err().contains("absolute"));
        assert!(confined(dir.path(), "").is_err());
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink("/etc/hostname", dir.path().join("link")).unwrap();
            assert!(confined(dir.path(), "link").unwrap_err().contains("outside"));
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let e = read_text(&fifo).unwrap_err().to_string();
        assert!(e.contains("pipe: a FIFO, expected a regular file"), "{e}");
    }
}
