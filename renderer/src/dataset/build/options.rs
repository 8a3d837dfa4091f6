//! What `sarnet dataset build` takes, and the checks of those options
//! that do not need the source.

use crate::dataset::config::DatasetConfig;
use crate::dataset::format::template::TEMPLATE_SIZES;
use crate::dataset::format::MAX_SAMPLES_PER_SHARD;
use crate::dataset::noise::NoiseKind;
use crate::dataset::source::SourceSpec;
use crate::dataset::DatasetError;
use crate::mesh::lists::Split;
use crate::mesh::UpAxis;
use std::path::PathBuf;

/// Everything `sarnet dataset build` takes.
#[derive(Debug, Clone)]
pub struct BuildOptions {
    pub source: SourceSpec,
    pub split: Split,
    pub out: PathBuf,
    pub images: u64,
    pub seed: u64,
    /// Objects per image, drawn uniformly from [min, max].
    pub objects_per_image: (u32, u32),
    /// (I, N): build the files k ≡ I (mod N). (0, 1) builds everything
    /// and writes the manifest.
    pub shard: (u32, u32),
    /// Folder of reference templates (`{category}_fps_{n}_normalized.obj`);
    /// None samples them from each category's template mesh.
    pub templates: Option<PathBuf>,
    /// Points per template: 16, 36 or 128.
    pub template_points: usize,
    pub keep_images: bool,
    pub noise: NoiseKind,
    /// Add the segmenter's training fields to every sample (simulated
    /// detector masks, `dataset::segmentation_points`).
    pub segmentation: bool,
    pub config: DatasetConfig,
    /// None: ⌊4096 / max objects per image⌋.
    pub images_per_file: Option<u64>,
    /// Folder of model-id lists (`<category>_<split>.txt`).
    pub lists: PathBuf,
    /// Up axis of the source's mesh files.
    pub up_axis: UpAxis,
    /// What the build records as its command line.
    pub command_line: Vec<String>,
    /// Draw progress bars (on a terminal).
    pub progress: bool,
    /// Test hook: abort the process hard (no clean-up) after writing this
    /// many shard files.
    pub abort_after_files: Option<usize>,
}

impl BuildOptions {
    /// Options with the defaults of the command line.
    pub fn new(
        source: SourceSpec,
        split: Split,
        out: PathBuf,
        images: u64,
        seed: u64,
    ) -> BuildOptions {
        BuildOptions {
            source,
            split,
            out,
            images,
            seed,
            objects_per_image: (1, 5),
            shard: (0, 1),
            templates: None,
            template_points: 36,
            keep_images: false,
            noise: NoiseKind::None,
            segmentation: false,
            config: DatasetConfig::builtin(),
            images_per_file: None,
            lists: PathBuf::from("shapenet_lists"),
            up_axis: UpAxis::Y,
            command_line: Vec::new(),
            progress: false,
            abort_after_files: None,
        }
    }
}

impl BuildOptions {
    /// Checks the counts and returns the images per shard file (the shard
    /// unit): `--images-per-file`, or ⌊4096 / max objects per image⌋.
    pub(super) fn images_per_file(&self) -> Result<u64, DatasetError> {
        let bad = |m: String| Err(DatasetError::Options(m));
        if self.images == 0 {
            return bad("--images must be at least 1".into());
        }
        let (lo, hi) = self.objects_per_image;
        if lo == 0 || lo > hi || hi > 254 {
            return bad(format!("--objects-per-image {lo}..{hi}: need 1 <= min <= max <= 254"));
        }
        let (index, count) = self.shard;
        if count == 0 || index >= count {
            return bad(format!("--shard {index}/{count}: need 0 <= I < N"));
        }
        if !TEMPLATE_SIZES.contains(&self.template_points) {
            return bad(format!(
                "--template-points {}: expected one of 16, 36, 128",
                self.template_points
            ));
        }
        let max_per_file = (MAX_SAMPLES_PER_SHARD as u64) / u64::from(hi);
        let images_per_file = self.images_per_file.unwrap_or(max_per_file);
        if images_per_file == 0 || images_per_file > max_per_file {
            return bad(format!(
                "--images-per-file {images_per_file}: must be between 1 and {max_per_file} so a file of {hi}-object images stays within {MAX_SAMPLES_PER_SHARD} samples"
            ));
        }
        Ok(images_per_file)
    }
}
