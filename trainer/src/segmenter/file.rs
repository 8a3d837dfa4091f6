//! Segmenter model files: safetensors with the state-dict names of
//! [`architecture::params`](super::architecture::params) and a `sarnet` metadata entry of
//! format `sarnet-segmenter`, so a SAR-Net model and a segmenter are never mistaken for each
//! other.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::architecture::{params, total_params};
use super::weights::SegWeights;
use crate::model::error::{Error, Result};
use crate::model::file::{MODEL_FORMAT, SEGMENTER_FORMAT};
use crate::model::storage::{
    metadata_entry, parse, read_f32, read_file, safetensors_bytes, write_atomic, NamedF32,
};
use sarnet_renderer::Category;

/// Current segmenter file version.
pub const SEGMENTER_VERSION: u32 = 1;

/// The metadata entry of a segmenter file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmenterMetadata {
    /// Always [`SEGMENTER_FORMAT`].
    pub format: String,
    /// [`SEGMENTER_VERSION`].
    pub version: u32,
    /// Trainable parameters (1,687,564).
    pub parameters: usize,
    /// The categories it was trained on (names); an imported reference checkpoint has all six.
    pub categories: Vec<String>,
}

/// A loaded segmenter: weights and the categories it knows.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmenterFile {
    /// The weights.
    pub weights: SegWeights,
    /// Categories it was trained on.
    pub categories: Vec<Category>,
}

impl SegmenterFile {
    /// An error naming `path` unless `category` is one the segmenter was trained on.
    pub fn check_category(&self, category: Category, path: &Path) -> Result<()> {
        if self.categories.contains(&category) {
            return Ok(());
        }
        let known: Vec<&str> = self.categories.iter().map(|c| c.name()).collect();
        Err(Error::format(
            path,
            format!(
                "the segmenter was trained on {} only, not on `{}`",
                known.join(", "),
                category.name()
            ),
        ))
    }
}

/// Writes a segmenter file atomically; equal weights and categories give equal bytes.
pub fn save_segmenter(path: &Path, weights: &SegWeights, categories: &[Category]) -> Result<()> {
    let meta = SegmenterMetadata {
        format: SEGMENTER_FORMAT.to_string(),
        version: SEGMENTER_VERSION,
        parameters: weights.num_params(),
        categories: categories.iter().map(|c| c.name().to_string()).collect(),
    };
    let json = serde_json::to_string(&meta).expect("metadata serialises");
    let tensors: Vec<NamedF32> =
        weights.iter().map(|(spec, values)| (spec.key, spec.shape, values.clone())).collect();
    write_atomic(path, &safetensors_bytes(&tensors, &json, path)?)
}

/// Reads a segmenter file, checking its metadata, every tensor's name, shape and finiteness,
/// and that no other tensor is present. A SAR-Net model file is refused by name.
pub fn load_segmenter(path: &Path) -> Result<SegmenterFile> {
    let bytes = read_file(path)?;
    let meta = metadata_entry(&bytes, path)?
        .ok_or_else(|| Error::format(path, "not a sarnet segmenter file (no `sarnet` metadata)"))?;
    #[derive(Deserialize)]
    struct Format {
        format: String,
    }
    let bad = |e: serde_json::Error| Error::format(path, format!("bad `sarnet` metadata: {e}"));
    if serde_json::from_str::<Format>(&meta).map_err(bad)?.format == MODEL_FORMAT {
        return Err(Error::format(
            path,
            "this is a SAR-Net pose model, not a 3D-GCN segmenter (give it as --model)",
        ));
    }
    let meta: SegmenterMetadata = serde_json::from_str(&meta).map_err(bad)?;
    if meta.format != SEGMENTER_FORMAT || meta.version != SEGMENTER_VERSION {
        return Err(Error::format(
            path,
            format!(
                "format `{}` version {} is not a segmenter file this sarnet reads \
                 (`{SEGMENTER_FORMAT}` version {SEGMENTER_VERSION})",
                meta.format, meta.version
            ),
        ));
    }
    let mut categories = Vec::with_capacity(meta.categories.len());
    for name in &meta.categories {
        let c = name
            .parse::<Category>()
            .map_err(|e| Error::format(path, format!("metadata category `{name}`: {e}")))?;
        categories.push(c);
    }
    let st = parse(&bytes, path)?;
    let specs = params();
    if st.len() != specs.len() {
        let known: Vec<&str> = specs.iter().map(|s| s.key.as_str()).collect();
        let extra: Vec<String> =
            st.names().into_iter().filter(|n| !known.contains(n)).map(str::to_string).collect();
        return Err(Error::format(
            path,
            format!(
                "{} tensors, expected {}{}",
                st.len(),
                specs.len(),
                if extra.is_empty() {
                    String::new()
                } else {
                    format!("; unexpected: {}", extra.join(", "))
                }
            ),
        ));
    }
    let mut tensors = Vec::with_capacity(specs.len());
    for spec in &specs {
        let shape: Vec<Option<usize>> = spec.shape.iter().map(|&d| Some(d)).collect();
        let (_, values) = read_f32(&st, &spec.key, &shape, path)?;
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::format(
                path,
                format!("tensor `{}` has a non-finite value at flat index {i}", spec.key),
            ));
        }
        tensors.push(values);
    }
    let weights = SegWeights { tensors };
    debug_assert_eq!(weights.num_params(), total_params());
    Ok(SegmenterFile { weights, categories })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segmenter_file_round_trips_and_is_told_apart_from_a_pose_model() {
        let dir = tempfile::tempdir().unwrap();
        let seg = dir.path().join("seg.safetensors");
        let w = SegWeights::reference_init(1);
        save_segmenter(&seg, &w, &[Category::Mug, Category::Bowl]).unwrap();
        let read = load_segmenter(&seg).unwrap();
        assert_eq!(read.weights, w);
        assert_eq!(read.categories, vec![Category::Mug, Category::Bowl]);
        let e = read.check_category(Category::Can, &seg).unwrap_err().to_string();
        assert!(e.contains("seg.safetensors") && e.contains("mug, bowl") && e.contains("`can`"));

        let pose = dir.path().join("pose.safetensors");
        crate::model::save_model(&pose, &crate::model::HostWeights::reference_init(1)).unwrap();
        let e = load_segmenter(&pose).unwrap_err().to_string();
        assert!(e.contains("pose.safetensors") && e.contains("SAR-Net pose model"), "{e}");
        let e = crate::model::load_model(&seg).unwrap_err().to_string();
        assert!(e.contains("seg.safetensors") && e.contains("segmenter"), "{e}");
    }
}
