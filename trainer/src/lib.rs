//! SAR-Net trainer crate: the network in burn, training, pose recovery, evaluation and the
//! NOCS metrics. The contracts it shares with the dataset builder (categories, camera,
//! frames, normalisation, the dataset format, atomic files) come from `sarnet_renderer`.
//!
//! * [`align`]: Umeyama similarity fitting and its seeded RANSAC wrapper (spec §4 step 10).
//! * [`pose`]: the pure maths of inference post-processing (spec §4 steps 4, 7, 10–13):
//!   normalisation frames, rotation from the GL similarity, translation from votes and
//!   metric size.
//! * [`metrics`]: the NOCS evaluation with SAR-Net's fixed 3D IoU (spec §5), its
//!   `metrics.json`, text table and PNG plots.
//! * [`model`]: the SAR-Net network in burn (spec §3), losses, model files and inference.
//! * [`segmenter`]: the 3D-GCN point segmenter (spec appendix) that purifies a mask's points.
//! * [`torch_import`]: reference PyTorch checkpoints (SAR-Net or 3D-GCN) → model files.
//! * [`data`]: datasets as training and evaluation read them (through the dataset format of
//!   `sarnet_renderer::dataset::format`), seeded point subsets and epoch orders.
//! * [`train`]: the training loop, checkpoints, validation and benchmark.
//! * [`eval`]: dataset evaluation, prediction from depth and mask, overlays.

pub mod align;
pub mod data;
pub mod eval;
pub mod metrics;
pub mod model;
pub mod pose;
pub mod segmenter;
pub mod torch_import;
pub mod train;
