//! Temporary files that a killed run left behind.

use crate::dataset::format::{
    checksum_file_name, image_folder, shard_file_name, sidecar_file_name,
};
use crate::dataset::DatasetError;
use std::path::Path;

/// Removes temporary files a killed run left for shard file k (its own
/// files only, so parallel shard runs in one folder are untouched).
pub(super) fn remove_stale_temp_files(out: &Path, k: usize) -> Result<(), DatasetError> {
    let prefixes = [
        format!(".{}.tmp", shard_file_name(k)),
        format!(".{}.tmp", sidecar_file_name(k)),
        format!(".{}.tmp", checksum_file_name(k)),
    ];
    remove_matching(out, |name| prefixes.iter().any(|p| name.starts_with(p.as_str())))?;
    let images = image_folder(out, k);
    if images.is_dir() {
        remove_matching(&images, |name| name.starts_with('.') && name.contains(".tmp"))?;
    }
    Ok(())
}

fn remove_matching(dir: &Path, matches: impl Fn(&str) -> bool) -> Result<(), DatasetError> {
    let entries = std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| DatasetError::io(dir, e))?;
        if entry.file_name().to_str().is_some_and(&matches) {
            std::fs::remove_file(entry.path()).map_err(|e| {
                DatasetError::io(&entry.path(), format!("cannot remove stale temporary file: {e}"))
            })?;
        }
    }
    Ok(())
}
