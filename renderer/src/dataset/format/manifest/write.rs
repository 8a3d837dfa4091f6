//! Writing a build's records: `build.json` when a build claims its folder,
//! `manifest.json` (and the kept images' list) once every shard is there.

use super::super::hash::sha256_file;
use super::super::sample::empty_skip_counts;
use super::super::shard::verify_finished_shard;
use super::super::shard_file::ShardFile;
use super::super::{
    kept_image_line, shard_file_name, sidecar_file_name, BUILD_FILE, IMAGE_DIR, MANIFEST_FILE,
};
use super::{read_build, to_json_text, BuildParams, Manifest, ShardEntry};
use crate::atomic_file::write_bytes_atomic;
use crate::dataset::error::write_error;
use crate::dataset::DatasetError;
use crate::Category;
use std::collections::BTreeMap;
use std::path::Path;

/// Writes `build.json` for a new build, or checks that an existing one
/// describes the same build (a resumed or parallel run). Returns the
/// description on disk.
pub fn claim_build_dir(dir: &Path, params: &BuildParams) -> Result<BuildParams, DatasetError> {
    let path = dir.join(BUILD_FILE);
    // Created exclusively: of two runs starting at once, one writes it and
    // the other compares against it.
    let created = crate::atomic_file::write_new_atomic(&path, to_json_text(params).as_bytes())
        .map_err(|e| write_error(&path, e))?;
    if !created {
        let old = read_build(dir)?;
        let diff = old.differences(params);
        if !diff.is_empty() {
            return Err(DatasetError::invalid(
                &path,
                format!("this folder holds a different build ({}); use a new --out, or the same options to resume", diff.join("; ")),
            ));
        }
        return Ok(old);
    }
    Ok(params.clone())
}

/// Builds the manifest from the shard files in `dir` and writes it. Fails
/// naming the missing files when the build is incomplete.
pub fn finalize(dir: &Path) -> Result<Manifest, DatasetError> {
    let build = read_build(dir)?;
    let missing: Vec<usize> =
        (0..build.files).filter(|&k| !dir.join(shard_file_name(k)).is_file()).collect();
    if !missing.is_empty() {
        let list: Vec<String> = missing.iter().take(10).map(|k| k.to_string()).collect();
        let more = if missing.len() > 10 {
            format!(" and {} more", missing.len() - 10)
        } else {
            String::new()
        };
        return Err(DatasetError::invalid(
            dir,
            format!(
                "{} of {} shard files missing (files {}{more}); run the remaining --shard builds",
                missing.len(),
                build.files,
                list.join(", ")
            ),
        ));
    }
    let build_id = build.build_id();
    let mut category_counts: BTreeMap<Category, u64> =
        build.models.keys().map(|&c| (c, 0)).collect();
    let mut skipped = empty_skip_counts();
    let mut shards = Vec::with_capacity(build.files);
    let mut samples = 0u64;
    for k in 0..build.files {
        let path = dir.join(shard_file_name(k));
        let sha256 = verify_finished_shard(dir, k, &build_id).map_err(|m| {
            DatasetError::invalid(dir, format!("{m}; run the build again to redo that shard"))
        })?;
        let file = ShardFile::open(&path)?;
        let meta = file.meta()?;
        let first = k as u64 * build.images_per_file;
        let images = build.images_per_file.min(build.images - first);
        if meta.file_index != k || meta.first_image != first || meta.images != images {
            return Err(DatasetError::invalid(
                &path,
                format!(
                    "covers images {}..{} as file {}, expected file {k} with images {first}..{}",
                    meta.first_image,
                    meta.first_image + meta.images,
                    meta.file_index,
                    first + images
                ),
            ));
        }
        let sidecar = dir.join(sidecar_file_name(k));
        let sidecar_sha = sha256_file(&sidecar)?;
        if sidecar_sha != meta.sidecar_sha256 {
            return Err(DatasetError::invalid(
                &sidecar,
                "SHA-256 differs from the one its shard file records",
            ));
        }
        let st = file.tensors()?;
        let cats = st
            .tensor("category")
            .map_err(|e| DatasetError::invalid(&path, format!("tensor category: {e}")))?;
        for &c in cats.data() {
            let cat = Category::from_index(usize::from(c)).ok_or_else(|| {
                DatasetError::invalid(&path, format!("category index {c} out of range"))
            })?;
            *category_counts.entry(cat).or_default() += 1;
        }
        for (reason, n) in &meta.skipped {
            *skipped.entry(reason.clone()).or_default() += n;
        }
        samples += meta.samples as u64;
        shards.push(ShardEntry {
            file: shard_file_name(k),
            sidecar: sidecar_file_name(k),
            first_image: first,
            images,
            samples: meta.samples,
            sha256,
            sidecar_sha256: sidecar_sha,
        });
    }
    let manifest = Manifest { build, samples, category_counts, skipped, shards };
    if manifest.build.keep_images {
        let list: String = (0..manifest.build.images)
            .map(|i| kept_image_line(manifest.build.images_per_file, i) + "\n")
            .collect();
        let path = dir.join(IMAGE_DIR).join("list.txt");
        write_bytes_atomic(&path, list.as_bytes()).map_err(|e| write_error(&path, e))?;
    }
    let path = dir.join(MANIFEST_FILE);
    write_bytes_atomic(&path, to_json_text(&manifest).as_bytes())
        .map_err(|e| write_error(&path, e))?;
    Ok(manifest)
}

#[cfg(test)]
mod tests {
    use super::super::super::sample::Sample;
    use super::super::super::sample_set::write_sample_set;
    use super::*;

    #[test]
    fn a_build_of_another_generator_version_is_not_resumed() {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let sample = Sample {
            points: vec![[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]],
            sym_points: vec![[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]],
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            center: [0.0; 3],
            size: [1.0; 3],
            centroid: [0.0, 0.0, -1.0],
            radius: 0.1,
            category: 0,
            nocs_scale: 0.2,
            extents: [0.5; 3],
            pose_cv: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0], [0.0; 4]],
            handle_visible: 1,
            num_valid: 2,
            image_index: 0,
            instance_id: 1,
            segmentation: None,
        };
        let t = BTreeMap::from([(Category::Bottle, vec![[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])]);
        let m = write_sample_set(dir.path(), "test", &[sample], 1, &t).unwrap();
        assert_eq!(m.build.generator_version, crate::dataset::format::GENERATOR_VERSION);
        // The same parameters claim the folder again (a resume) ...
        claim_build_dir(dir.path(), &m.build).unwrap();
        // ... but a build.json written before the version was recorded does not.
        let path = dir.path().join(BUILD_FILE);
        let mut old: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        old.as_object_mut().unwrap().remove("generator_version");
        std::fs::write(&path, serde_json::to_vec(&old).unwrap()).unwrap();
        assert_eq!(read_build(dir.path()).unwrap().generator_version, 0);
        let e = claim_build_dir(dir.path(), &m.build).unwrap_err().to_string();
        let want = format!("generator_version: 0 vs {}", crate::dataset::format::GENERATOR_VERSION);
        assert!(e.contains(&want), "{e}");
    }
}
