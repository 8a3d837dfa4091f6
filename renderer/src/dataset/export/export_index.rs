//! `ROOT/sarnet_export.json`: the builds exported into a NOCS root and one
//! record per exported image with the build's image index, so NOCS-side
//! labels join back to the shards. Exporting a train and a val build into
//! one root fills both splits side by side; each export replaces its own
//! split's entries. Updated under a lock of its own (waited for), written
//! atomically.

use super::ExportedImage;
use crate::atomic_file::write_bytes_atomic;
use crate::dataset::error::write_error;
use crate::dataset::format::manifest::{to_json_text, BuildParams};
use crate::dataset::DatasetError;
use crate::output_lock::lock_output_dir;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

pub const INDEX_FILE: &str = "sarnet_export.json";

/// The build behind one split of the root.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExportedBuild {
    pub data: PathBuf,
    pub build_id: String,
    pub seed: u64,
    pub images: u64,
    pub exported_images: u64,
}

/// One exported image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageRecord {
    pub split: String,
    /// `train/00000/0000`.
    pub name: String,
    pub image_index: u64,
}

/// The whole file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExportIndex {
    pub builds: BTreeMap<String, ExportedBuild>,
    pub images: Vec<ImageRecord>,
}

/// Reads `ROOT/sarnet_export.json` (empty when absent).
pub fn read(root: &Path) -> Result<ExportIndex, DatasetError> {
    let path = root.join(INDEX_FILE);
    match std::fs::read(&path) {
        Ok(bytes) => serde_json::from_slice(&bytes)
            .map_err(|e| DatasetError::invalid(&path, format!("not an export index: {e}"))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(ExportIndex::default()),
        Err(e) => Err(DatasetError::io(&path, e)),
    }
}

/// Replaces `split`'s build and image records.
pub fn update(
    root: &Path,
    split: &str,
    data: &Path,
    params: &BuildParams,
    images: &[ExportedImage],
) -> Result<(), DatasetError> {
    // Shards of one export finish at about the same time: wait for the index's own lock.
    let deadline = Instant::now() + Duration::from_secs(120);
    let _lock = loop {
        match lock_output_dir(root, Some("sarnet-export-index"), "dataset export (index)") {
            Ok(l) => break l,
            Err(_) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(200)),
            Err(e) => return Err(e.into()),
        }
    };
    let mut index = read(root)?;
    let data = std::fs::canonicalize(data).unwrap_or_else(|_| data.to_path_buf());
    index.builds.insert(
        split.to_string(),
        ExportedBuild {
            data,
            build_id: params.build_id(),
            seed: params.seed,
            images: params.images,
            exported_images: images.len() as u64,
        },
    );
    index.images.retain(|r| r.split != split);
    index.images.extend(images.iter().map(|e| ImageRecord {
        split: split.to_string(),
        name: super::nocs::exported_name(split, e.number),
        image_index: e.image_index,
    }));
    index.images.sort_by(|a, b| (&a.split, &a.name).cmp(&(&b.split, &b.name)));
    let path = root.join(INDEX_FILE);
    write_bytes_atomic(&path, to_json_text(&index).as_bytes()).map_err(|e| write_error(&path, e))
}
