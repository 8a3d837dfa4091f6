//! SAR-Net training sets from rendered depth (SARNET_SPEC.md §2): random
//! tabletop scenes, per-instance observed clouds with the targets R, OC,
//! OS and SC, category templates, safetensors shards with a manifest;
//! sharded, resumable and byte-for-byte deterministic builds; merging,
//! checking and previewing.
//!
//! [`format`] is the dataset format itself (what a dataset folder holds
//! and how it is read and written); it and everything here but `build` and
//! `bench` compile without the `gpu` feature.

#[cfg(feature = "gpu")]
pub mod appearance;
#[cfg(feature = "gpu")]
pub mod bench;
#[cfg(feature = "gpu")]
pub mod build;
pub mod check;
pub mod config;
pub mod detector_mask;
pub(crate) mod error;
#[cfg(feature = "gpu")]
pub mod export;
pub mod extract;
pub mod format;
pub mod geometry;
pub mod merge;
pub mod noise;
pub mod point_draw;
pub mod preview;
pub mod rng;
pub mod scene_plan;
pub mod segmentation_points;
pub mod source;
pub mod template_sampling;

#[cfg(feature = "gpu")]
pub use build::{build, BuildOptions, BuildSummary};
pub use check::{check, CheckReport};
pub use config::DatasetConfig;
pub use error::DatasetError;
pub use format::DatasetReader;
pub use merge::merge;
pub use noise::NoiseKind;
pub use source::SourceSpec;
