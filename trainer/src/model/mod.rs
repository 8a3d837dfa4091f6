//! The SAR-Net network in burn (spec §3): architecture table, layers, encoders, heads, the
//! forward pass with teacher forcing, losses, host weights with the reference initialisation,
//! model files, backends and file-to-file inference; on the CPU without autodiff, each
//! layer's element-wise work runs fused on the host (`host_epilogue`).
//!
//! Activations are points-major `[B, N, C]` (the reference works channels-first `[B, C, N]`),
//! so every per-point `Conv1d(a, b, 1)` is a batched matrix product with a `[a, b]` weight.

pub mod architecture;
pub mod backend;
pub mod encoders;
pub mod error;
pub mod file;
pub mod heads;
pub mod host_epilogue;
pub mod inference;
pub mod layers;
pub mod loss;
pub mod network;
pub mod storage;
pub mod weights;

pub use architecture::{LayerSpec, LAYERS, PARAMETER_COUNT};
pub use backend::{Backend, DeviceSelection};
pub use error::{Error, Result};
pub use file::{load_model, save_model};
pub use inference::{forward_file, predict, ForwardSummary, HostInput, HostOutput};
pub use loss::{losses, sa_targets, Losses, Targets};
pub use network::{CoarseShape, SarNet, SarNetInput, SarNetOutput};
pub use weights::{HostLayer, HostWeights};
