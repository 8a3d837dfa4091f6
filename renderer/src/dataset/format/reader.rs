//! A finished dataset folder opened for training and evaluation: the
//! manifest, every shard verified against its SHA-256 and mapped, the
//! templates checked against theirs, and one global sample index.

use super::manifest::{read_manifest, Manifest};
use super::sample::Sample;
use super::shard_file::ShardFile;
use super::template::read_template;
use super::{hash::sha256_file, kept_image};
use crate::camera::Intrinsics;
use crate::dataset::DatasetError;
use crate::Category;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// An opened dataset: its manifest, shards and templates.
#[derive(Debug)]
pub struct DatasetReader {
    dir: PathBuf,
    manifest: Manifest,
    shards: Vec<ShardFile>,
    /// Shard `i` holds global samples `starts[i]..starts[i + 1]`.
    starts: Vec<usize>,
    templates: BTreeMap<Category, Vec<[f32; 3]>>,
    stored_points: usize,
}

/// The templates a manifest lists, each checked against its SHA-256, point count and
/// normalisation (what `DatasetReader::open` and `dataset check` both do).
pub fn read_manifest_templates(
    dir: &Path,
    manifest: &Manifest,
) -> Result<BTreeMap<Category, Vec<[f32; 3]>>, DatasetError> {
    let mut templates = BTreeMap::new();
    for (category, entry) in &manifest.build.templates {
        let path = dir.join(&entry.file);
        let sha = sha256_file(&path)?;
        if !sha.eq_ignore_ascii_case(entry.sha256.trim()) {
            return Err(DatasetError::invalid(
                &path,
                format!("SHA-256 mismatch: the manifest says {}, the file has {sha}", entry.sha256),
            ));
        }
        templates.insert(*category, read_template(&path, manifest.build.template_points)?);
    }
    Ok(templates)
}

impl DatasetReader {
    /// Opens `dir`: reads `manifest.json`, verifies and maps every shard it
    /// lists (SHA-256, tensors, sample counts, equal point counts) and reads
    /// the templates it lists (SHA-256, point count, normalisation).
    pub fn open(dir: &Path) -> Result<DatasetReader, DatasetError> {
        let manifest = read_manifest(dir)?;
        let manifest_path = dir.join(super::MANIFEST_FILE);
        if manifest.shards.is_empty() {
            return Err(DatasetError::invalid(&manifest_path, "the manifest lists no shards"));
        }
        let mut shards = Vec::with_capacity(manifest.shards.len());
        let mut starts = vec![0];
        for entry in &manifest.shards {
            let path = dir.join(&entry.file);
            let shard = ShardFile::open_verified(&path, &entry.sha256)?;
            if shard.len() != entry.samples {
                return Err(DatasetError::invalid(
                    &path,
                    format!("holds {} samples, the manifest says {}", shard.len(), entry.samples),
                ));
            }
            starts.push(starts[starts.len() - 1] + shard.len());
            shards.push(shard);
        }
        let stored_points = shards[0].points_per_sample();
        if let Some(s) = shards.iter().find(|s| s.points_per_sample() != stored_points) {
            return Err(DatasetError::invalid(
                &s.path,
                format!(
                    "stores {} points per sample; the first shard stores {stored_points}",
                    s.points_per_sample()
                ),
            ));
        }
        let templates = read_manifest_templates(dir, &manifest)?;
        Ok(DatasetReader {
            dir: dir.to_path_buf(),
            manifest,
            shards,
            starts,
            templates,
            stored_points,
        })
    }

    /// The dataset folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The manifest (the build's parameters and what it made).
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The camera the images were rendered with.
    pub fn intrinsics(&self) -> Intrinsics {
        self.manifest.build.config.intrinsics()
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.starts[self.starts.len() - 1]
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Points stored per sample (P).
    pub fn stored_points(&self) -> usize {
        self.stored_points
    }

    /// Points per template.
    pub fn template_points(&self) -> usize {
        self.manifest.build.template_points
    }

    /// The template of a category, if the set has one (a set built from
    /// some categories has templates of those only).
    pub fn template(&self, category: Category) -> Option<&[[f32; 3]]> {
        self.templates.get(&category).map(Vec::as_slice)
    }

    /// Every template of the set.
    pub fn templates(&self) -> &BTreeMap<Category, Vec<[f32; 3]>> {
        &self.templates
    }

    /// The shard file and in-shard index of global sample `index` (clamped
    /// to the last sample).
    pub fn locate(&self, index: usize) -> (&Path, usize) {
        let index = index.min(self.len().saturating_sub(1));
        let shard = (self.starts.partition_point(|&s| s <= index) - 1).min(self.shards.len() - 1);
        (&self.shards[shard].path, index - self.starts[shard])
    }

    /// Reads global sample `index`, checking its values.
    pub fn sample(&self, index: usize) -> Result<Sample, DatasetError> {
        if index >= self.len() {
            return Err(DatasetError::invalid(
                &self.dir,
                format!("sample {index} does not exist ({} samples)", self.len()),
            ));
        }
        let shard = self.starts.partition_point(|&s| s <= index) - 1;
        self.shards[shard].sample(index - self.starts[shard])
    }

    /// Where image `image` of the set is kept (append `_depth.png`, …), when
    /// the set was built with `--keep-images`.
    pub fn kept_image(&self, image: u64) -> Option<PathBuf> {
        let build = &self.manifest.build;
        (build.keep_images && image < build.images)
            .then(|| kept_image(&self.dir, build.images_per_file, image))
    }
}
