//! The dataset format: everything a dataset folder holds and how it is
//! named, written and read. The builder writes through it, and `check`,
//! `merge`, `preview`, the trainer and the evaluator read through it; no
//! other code knows the layout.
//!
//! ```text
//! build.json                what the build is (options, config, templates)   manifest.rs
//! manifest.json             build.json + counts, skips, each shard's SHA-256  manifest.rs
//! templates/{cat}_fps_{n}_normalized.obj                                      template.rs
//! shard-00000.safetensors   ≤ 4096 samples (tensors: columns::TENSORS)        shard.rs, shard_file.rs
//! shard-00000.jsonl         the model of each sample                          shard.rs
//! images/00000/0000_{depth,mask,coord}.png, _meta.txt (--keep-images)         nocs_files.rs
//! images/list.txt           the kept images, `00000/0000` a line
//! ```
//!
//! File k covers images [k·M, (k+1)·M) with M = `images_per_file` of the
//! build; image i is kept as `images/{i / M:05}/{i % M:04}_*`.
//! [`DatasetReader`] opens a finished folder for training and evaluation.

pub mod columns;
pub mod hash;
pub mod manifest;
pub mod nocs_files;
pub mod reader;
pub mod sample;
pub mod sample_set;
pub mod shard;
pub mod shard_file;
pub mod template;

pub use columns::Columns;
pub use manifest::{BuildParams, Manifest};
pub use reader::DatasetReader;
pub use sample::{Sample, SkipCounts, SkipReason};
pub use shard_file::ShardFile;

use std::path::{Path, PathBuf};

/// Version of the shard and manifest format.
pub const FORMAT_VERSION: u32 = 1;
/// Version of the generator: scene sampling, rendering, the noise models
/// and sample extraction, everything that turns a build's parameters into
/// bytes. Bumped whenever the same parameters would give other bytes, so a
/// build folder written by other code is never resumed or merged into
/// (`build.json` records it; folders from before it was recorded read as 0).
/// Version 2: shards record their build id and a checksum record
/// `shard-NNNNN.sha256` is written beside each. Version 3: the kinect and
/// realsense models add stereo shadows and mixed pixels at depth edges.
/// Version 4: `--keep-images` also writes the colour render `_color.png`.
/// Version 5: its shading is cheaper (fill light without highlight, gamma 2).
/// Version 6: builds with a sensor model pass each training cloud through the
/// outlier filter prediction applies (`dataset::extract`), and colour images of
/// file meshes show their textures and material colours. Version 7: the
/// colour image's highlight uses Schlick's rational form instead of pow.
pub const GENERATOR_VERSION: u32 = 7;
/// Most samples one shard file holds.
pub const MAX_SAMPLES_PER_SHARD: usize = 4096;
/// Name of the build description file.
pub const BUILD_FILE: &str = "build.json";
/// Name of the manifest.
pub const MANIFEST_FILE: &str = "manifest.json";
/// Folder of the templates used.
pub const TEMPLATE_DIR: &str = "templates";
/// Folder of the `--keep-images` files.
pub const IMAGE_DIR: &str = "images";

/// File name of shard file `k`: `shard-00000.safetensors`.
pub fn shard_file_name(k: usize) -> String {
    format!("shard-{k:05}.safetensors")
}

/// File name of the checksum record of shard file `k`: `shard-00000.sha256`.
pub fn checksum_file_name(k: usize) -> String {
    format!("shard-{k:05}.sha256")
}

/// File name of the sidecar of shard file `k`: `shard-00000.jsonl`.
pub fn sidecar_file_name(k: usize) -> String {
    format!("shard-{k:05}.jsonl")
}

/// The kept-image folder of shard file `k`: `DIR/images/00000`.
pub fn image_folder(dir: &Path, k: usize) -> PathBuf {
    dir.join(IMAGE_DIR).join(format!("{k:05}"))
}

/// The stem of kept image `j` of a folder: `0000`.
pub fn image_stem(j: u64) -> String {
    format!("{j:04}")
}

/// Where image `image` of a build with `images_per_file` images a file is
/// kept: `DIR/images/{k:05}/{j:04}` (append `_depth.png` and so on).
pub fn kept_image(dir: &Path, images_per_file: u64, image: u64) -> PathBuf {
    let (k, j) = (image / images_per_file, image % images_per_file);
    image_folder(dir, k as usize).join(image_stem(j))
}

/// The `images/list.txt` line of image `image`: `00000/0000`.
pub fn kept_image_line(images_per_file: u64, image: u64) -> String {
    let (k, j) = (image / images_per_file, image % images_per_file);
    format!("{k:05}/{}", image_stem(j))
}
