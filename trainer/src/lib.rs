//! SAR-Net trainer crate: geometry of pose recovery and the NOCS evaluation.
//!
//! * [`frames`]: the OpenCV (CV) <-> SAR-Net (GL) camera-frame flip `F = diag(1, -1, -1)`.
//! * [`align`]: Umeyama similarity fitting and its seeded RANSAC wrapper (spec §4 step 10).
//! * [`pose`]: the pure maths of inference post-processing (spec §4 steps 4, 7, 10–13):
//!   normalisation frames, rotation from the GL similarity, translation from votes and
//!   metric size.
//! * [`metrics`]: the NOCS evaluation with SAR-Net's fixed 3D IoU (spec §5), its
//!   `metrics.json`, text table and PNG plots.
//! * [`model`]: the SAR-Net network in burn (spec §3), losses, model files and inference.
//! * [`torch_import`]: reference PyTorch checkpoints → model files.
//! * [`train`]: the dataset reader, training loop, checkpoints and benchmark.
//! * [`eval`]: dataset evaluation, prediction from depth and mask, overlays.

pub mod align;
pub mod atomic_file;
pub mod eval;
pub mod frames;
pub mod metrics;
pub mod model;
pub mod pose;
pub mod torch_import;
pub mod train;
