//! SHA-256 checksums of dataset files, as the manifest and the shard
//! metadata record them (lower-case hex).

use crate::dataset::DatasetError;
use sha2::{Digest, Sha256};
use std::path::Path;

/// Hex of a SHA-256 digest.
pub fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 (hex) of a file, read in blocks.
pub fn sha256_file(path: &Path) -> Result<String, DatasetError> {
    let mut f = crate::input_file::open_regular(path)
        .map_err(|e| DatasetError::io(path, crate::atomic_file::without_path(path, e)))?;
    let mut h = Sha256::new();
    std::io::copy(&mut f, &mut h).map_err(|e| DatasetError::io(path, e))?;
    Ok(hex(&h.finalize()))
}

/// SHA-256 (hex) of bytes.
pub fn sha256_bytes(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}
