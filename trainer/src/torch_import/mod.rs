//! Import of reference PyTorch weights (`sarnet import-torch`).
//!
//! Reads a `torch.save` checkpoint (ZIP or legacy format, through the `pytorch-reader` crate
//! that burn's PyTorch store uses) holding either `{"net": state_dict, ...}` (the reference
//! training checkpoints) or a bare state dict, with the keys of spec §3.4, and converts it to
//! [`HostWeights`] / a model file.

mod convert;

pub use convert::{import_torch, read_torch_checkpoint, ImportReport};
