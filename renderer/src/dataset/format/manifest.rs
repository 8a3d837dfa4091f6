//! `build.json` (what a build is: every option and the config, written
//! when a build starts) and `manifest.json` (the build plus what it made:
//! counts, skips and each shard's sample count and SHA-256, written once
//! every shard file is there).
//!
//! Neither holds wall-clock times, host names or paths the command line
//! did not name, so the same build gives byte-identical files. This file
//! holds their schema, reading and checks; writing them (claiming a build
//! folder, finalizing a finished build) is in `manifest/write.rs`.

use super::sample::SkipCounts;
use super::{shard_file_name, sidecar_file_name, BUILD_FILE, MANIFEST_FILE};
use crate::dataset::config::DatasetConfig;
use crate::dataset::noise::NoiseKind;
use crate::dataset::DatasetError;
use crate::mesh::lists::Split;
use crate::mesh::UpAxis;
use crate::Category;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

mod write;
pub use write::{claim_build_dir, finalize};

/// One template of the build.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemplateEntry {
    /// Path inside the dataset folder.
    pub file: String,
    /// Where it came from: the mesh it was sampled from, or the reference file.
    pub from: String,
    pub sha256: String,
}

/// Everything that determines a build's content.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuildParams {
    pub format_version: u32,
    /// [`super::GENERATOR_VERSION`] of the code that made the build.
    #[serde(default)]
    pub generator_version: u32,
    /// The command line as given, program name as `sarnet`, without
    /// `--shard` (every shard of a build records the same line).
    pub command_line: Vec<String>,
    pub seed: u64,
    pub source: String,
    pub split: Split,
    pub images: u64,
    pub objects_per_image: [u32; 2],
    /// Images per shard file: file k covers images [k·M, (k+1)·M).
    pub images_per_file: u64,
    pub files: usize,
    pub noise: NoiseKind,
    pub keep_images: bool,
    pub up_axis: UpAxis,
    /// Models available per category.
    pub models: BTreeMap<Category, usize>,
    /// How each category's models were selected.
    pub model_selection: BTreeMap<Category, String>,
    pub template_points: usize,
    pub templates: BTreeMap<Category, TemplateEntry>,
    pub config: DatasetConfig,
    /// Whether samples hold the segmenter's fields (`--segmentation`);
    /// written only when set, so other builds' `build.json` is unchanged.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub segmentation: bool,
}

impl BuildParams {
    /// The build's identity: SHA-256 of its `build.json` text with the
    /// command line left out (every `--shard` task of a build shares it).
    /// Every shard file records it; resume and merge check it.
    pub fn build_id(&self) -> String {
        let mut p = self.clone();
        p.command_line.clear();
        super::hash::sha256_bytes(to_json_text(&p).as_bytes())
    }

    /// Names of the fields that differ from `other`, the command line aside.
    pub fn differences(&self, other: &BuildParams) -> Vec<String> {
        let a = serde_json::to_value(self).expect("params serialize");
        let b = serde_json::to_value(other).expect("params serialize");
        let (serde_json::Value::Object(a), serde_json::Value::Object(b)) = (a, b) else {
            return vec![];
        };
        a.iter()
            .filter(|(k, v)| k.as_str() != "command_line" && b.get(k.as_str()) != Some(v))
            .map(|(k, v)| {
                let short = |v: &serde_json::Value| {
                    let s = v.to_string();
                    if s.len() > 60 {
                        format!("{}…", &s[..s.char_indices().nth(57).map_or(s.len(), |c| c.0)])
                    } else {
                        s
                    }
                };
                format!(
                    "{k}: {} vs {}",
                    short(v),
                    b.get(k.as_str()).map_or("missing".into(), short)
                )
            })
            .collect()
    }
}

/// One shard of the manifest.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardEntry {
    pub file: String,
    pub sidecar: String,
    pub first_image: u64,
    pub images: u64,
    pub samples: usize,
    pub sha256: String,
    pub sidecar_sha256: String,
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    #[serde(flatten)]
    pub build: BuildParams,
    pub samples: u64,
    pub category_counts: BTreeMap<Category, u64>,
    pub skipped: SkipCounts,
    pub shards: Vec<ShardEntry>,
}

/// The command line to record: program name `sarnet`, `--shard I/N` (or
/// `--shard=I/N`) removed, everything else as given.
pub fn recorded_command_line(args: &[String]) -> Vec<String> {
    let mut out = vec!["sarnet".to_string()];
    let mut skip = false;
    for a in args.iter().skip(1) {
        if skip {
            skip = false;
            continue;
        }
        if a == "--shard" {
            skip = true;
            continue;
        }
        if a.starts_with("--shard=") {
            continue;
        }
        out.push(a.clone());
    }
    out
}

/// Pretty JSON with a trailing newline.
pub fn to_json_text<T: Serialize>(v: &T) -> String {
    serde_json::to_string_pretty(v).expect("serializes") + "\n"
}

/// Reads `DIR/build.json`.
pub fn read_build(dir: &Path) -> Result<BuildParams, DatasetError> {
    let path = dir.join(BUILD_FILE);
    let text = crate::input_file::read_text(&path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => {
            DatasetError::invalid(&path, "not found: not a sarnet dataset folder")
        }
        _ => DatasetError::io(&path, crate::atomic_file::without_path(&path, e)),
    })?;
    let params: BuildParams = serde_json::from_str(&text)
        .map_err(|e| DatasetError::invalid(&path, format!("bad build description: {e}")))?;
    if params.images_per_file == 0
        || params.files as u64 != params.images.div_ceil(params.images_per_file)
    {
        return Err(DatasetError::invalid(
            &path,
            format!(
                "{} files of {} images do not cover {} images",
                params.files, params.images_per_file, params.images
            ),
        ));
    }
    Ok(params)
}

/// Reads `DIR/manifest.json`.
pub fn read_manifest(dir: &Path) -> Result<Manifest, DatasetError> {
    let path = dir.join(MANIFEST_FILE);
    let text = crate::input_file::read_text(&path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => DatasetError::invalid(&path, "not found: the dataset is unfinished (run the remaining shards, then sarnet dataset merge)"),
        _ => DatasetError::io(&path, crate::atomic_file::without_path(&path, e)),
    })?;
    let manifest: Manifest = serde_json::from_str(&text)
        .map_err(|e| DatasetError::invalid(&path, format!("bad manifest: {e}")))?;
    manifest.verify(dir).map_err(|m| DatasetError::invalid(&path, m))?;
    Ok(manifest)
}

impl Manifest {
    /// The checks every reader of a manifest gets (`check`, `train`, `eval`,
    /// `merge`, `export`): shard `k` is `shard-NNNNN` covering images
    /// `[k·M, (k+1)·M)`, each listed once and all `files` of them; the sample
    /// and category totals add up; every named file lies inside `dir`.
    /// Returns what is wrong, in words.
    pub fn verify(&self, dir: &Path) -> Result<(), String> {
        let b = &self.build;
        if b.images_per_file == 0 || b.files as u64 != b.images.div_ceil(b.images_per_file) {
            return Err(format!(
                "{} files of {} images do not cover {} images",
                b.files, b.images_per_file, b.images
            ));
        }
        if self.shards.len() != b.files {
            return Err(format!(
                "lists {} shards, the build has {} files of {} images",
                self.shards.len(),
                b.files,
                b.images_per_file
            ));
        }
        for (k, e) in self.shards.iter().enumerate() {
            let first = k as u64 * b.images_per_file;
            let images = b.images_per_file.min(b.images - first);
            let (file, sidecar) = (shard_file_name(k), sidecar_file_name(k));
            if e.file != file || e.sidecar != sidecar {
                return Err(format!(
                    "shard entry {k} names '{}' and '{}', expected '{file}' and '{sidecar}' \
                     (each shard listed once, in order)",
                    e.file, e.sidecar
                ));
            }
            if (e.first_image, e.images) != (first, images) {
                return Err(format!(
                    "{file} is listed with images {}..{}, expected {first}..{}",
                    e.first_image,
                    e.first_image + e.images,
                    first + images
                ));
            }
            for name in [&e.file, &e.sidecar] {
                crate::input_file::confined(dir, name)?;
            }
        }
        let listed: u64 = self.shards.iter().map(|e| e.samples as u64).sum();
        let counted: u64 = self.category_counts.values().sum();
        if listed != self.samples || counted != self.samples {
            return Err(format!(
                "'samples' is {}, but the shards list {listed} and the category counts add up \
                 to {counted}",
                self.samples
            ));
        }
        for (category, t) in &b.templates {
            crate::input_file::confined(dir, &t.file)
                .map_err(|why| format!("template of {category}: {why}"))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_option_is_left_out_of_the_recorded_command_line() {
        let args: Vec<String> = [
            "/usr/bin/sarnet",
            "dataset",
            "build",
            "--shard",
            "1/4",
            "--seed",
            "3",
            "--shard=2/4",
            "--out",
            "d",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert_eq!(
            recorded_command_line(&args),
            ["sarnet", "dataset", "build", "--seed", "3", "--out", "d"]
        );
    }
}
