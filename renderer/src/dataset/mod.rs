//! SAR-Net training sets from rendered depth (SARNET_SPEC.md §2): random
//! tabletop scenes, per-instance observed clouds with the targets R, OC,
//! OS and SC, category templates, safetensors shards with a manifest;
//! sharded, resumable and byte-for-byte deterministic builds; merging,
//! checking and previewing.
//!
//! Layout of a dataset folder:
//!
//! ```text
//! build.json                what the build is (options, config, templates)
//! manifest.json             build.json + counts, skips, each shard's SHA-256
//! templates/{cat}_fps_{n}_normalized.obj
//! shard-00000.safetensors   ≤ 4096 samples (see `shard` for the tensors)
//! shard-00000.jsonl         the model of each sample
//! images/00000/0000_{depth,mask,coord}.png, _meta.txt   (--keep-images)
//! ```

pub mod bench;
pub mod build;
pub mod check;
pub mod config;
mod error;
pub mod extract;
pub mod geometry;
pub mod manifest;
pub mod merge;
pub mod nocs_files;
pub mod noise;
pub mod preview;
pub mod rng;
pub mod scene_plan;
pub mod shard;
pub mod source;
pub mod template;

pub use build::{build, BuildOptions, BuildSummary};
pub use check::{check, CheckReport};
pub use config::DatasetConfig;
pub use error::DatasetError;
pub use merge::merge;
pub use noise::NoiseKind;
pub use source::SourceSpec;
