//! `sarnet dataset merge`: joins the shard files of `--shard` builds (in
//! one folder, or copied in from several) and writes the manifest, which
//! is then byte-identical to the one of a single-machine build.

use super::format::hash::sha256_file;
use super::format::manifest::{finalize, read_build, BuildParams, Manifest};
use super::format::shard::recorded_checksum;
use super::format::{
    checksum_file_name, image_folder, shard_file_name, sidecar_file_name, BUILD_FILE,
};
use super::DatasetError;
use std::path::{Path, PathBuf};

/// Copies `inputs` (dataset folders of one build) into `out` and writes
/// `out/manifest.json`. With no inputs, `out` itself holds the shards.
/// Files already in `out` must be identical to the inputs' copies.
pub fn merge(out: &Path, inputs: &[PathBuf]) -> Result<Manifest, DatasetError> {
    if inputs.is_empty() && !out.join(BUILD_FILE).is_file() {
        return Err(DatasetError::invalid(
            &out.join(BUILD_FILE),
            "not found and no input folders given",
        ));
    }
    let _lock = crate::output_lock::lock_output_dir(
        out,
        None,
        &format!("dataset merge --out {}", out.display()),
    )?;
    let mut builds: Vec<(PathBuf, BuildParams)> = Vec::new();
    for dir in inputs {
        builds.push((dir.clone(), read_build(dir)?));
    }
    let reference = if out.join(BUILD_FILE).is_file() {
        read_build(out)?
    } else {
        let (first, params) = builds.first().ok_or_else(|| {
            DatasetError::invalid(&out.join(BUILD_FILE), "not found and no input folders given")
        })?;
        std::fs::create_dir_all(out)
            .map_err(|e| DatasetError::io(out, format!("cannot create: {e}")))?;
        copy_atomic(&first.join(BUILD_FILE), &out.join(BUILD_FILE))?;
        params.clone()
    };
    for (dir, params) in &builds {
        let diff = reference.differences(params);
        if !diff.is_empty() {
            return Err(DatasetError::invalid(
                &dir.join(BUILD_FILE),
                format!("another build than {} ({})", out.display(), diff.join("; ")),
            ));
        }
    }
    let out_id = std::fs::canonicalize(out).map_err(|e| DatasetError::io(out, e))?;
    for (dir, _) in &builds {
        if std::fs::canonicalize(dir).map_err(|e| DatasetError::io(dir, e))? == out_id {
            continue;
        }
        for t in reference.templates.values() {
            copy_or_compare(&dir.join(&t.file), &out.join(&t.file))?;
        }
        for k in 0..reference.files {
            let shard = dir.join(shard_file_name(k));
            if !shard.is_file() {
                continue;
            }
            if reference.keep_images {
                let images = image_folder(dir, k);
                if images.is_dir() {
                    let target = image_folder(out, k);
                    for entry in
                        std::fs::read_dir(&images).map_err(|e| DatasetError::io(&images, e))?
                    {
                        let entry = entry.map_err(|e| DatasetError::io(&images, e))?;
                        let name = entry.file_name();
                        if !name.to_string_lossy().starts_with('.') {
                            copy_or_compare(&entry.path(), &target.join(name))?;
                        }
                    }
                }
            }
            // In the order a build writes them: a shard is finished once its
            // checksum record is there (finalize checks the record, the bytes
            // and the build id of every shard).
            if recorded_checksum(dir, k).is_none() {
                continue;
            }
            copy_or_compare(&dir.join(sidecar_file_name(k)), &out.join(sidecar_file_name(k)))?;
            copy_or_compare(&shard, &out.join(shard_file_name(k)))?;
            copy_or_compare(&dir.join(checksum_file_name(k)), &out.join(checksum_file_name(k)))?;
        }
    }
    finalize(out)
}

/// Copies `from` to `to` unless `to` exists, in which case both must hold
/// the same bytes.
fn copy_or_compare(from: &Path, to: &Path) -> Result<(), DatasetError> {
    if to.is_file() {
        if sha256_file(from)? != sha256_file(to)? {
            return Err(DatasetError::invalid(
                from,
                format!("differs from {}, which should be the same file", to.display()),
            ));
        }
        return Ok(());
    }
    if let Some(dir) = to.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| DatasetError::io(dir, format!("cannot create: {e}")))?;
    }
    copy_atomic(from, to)
}

/// Copies a regular file through an exclusive temporary file in the target folder.
fn copy_atomic(from: &Path, to: &Path) -> Result<(), DatasetError> {
    let mut source = crate::input_file::open_regular(from)
        .map_err(|e| DatasetError::io(to, format!("cannot copy: {e}")))?;
    crate::atomic_file::write_atomic(to, |w| std::io::copy(&mut source, w).map(|_| ())).map_err(
        |e| {
            let e = crate::atomic_file::without_path(to, e);
            DatasetError::io(to, format!("cannot copy from {}: {e}", from.display()))
        },
    )
}
