//! Import of reference PyTorch weights (`sarnet import-torch`).
//!
//! Reads a `torch.save` checkpoint (ZIP or legacy format, through the `pytorch-reader` crate
//! that burn's PyTorch store uses) holding either `{"net": state_dict, ...}` (the reference
//! training checkpoints) or a bare state dict, with the keys of spec §3.4 (SAR-Net) or of the
//! spec appendix (3D-GCN), and converts it to a model file or a segmenter file.

mod convert;

pub use convert::{
    import_torch, is_segmenter_state_dict, read_torch_checkpoint, read_torch_segmenter,
    ImportReport, Network,
};
