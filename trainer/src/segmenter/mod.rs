//! The 3D-GCN point segmenter that purifies a detector mask's points before SAR-Net (spec
//! appendix; the reference is `GCN3D` of hetolin/SAR-Net): its parameter table, the graph it
//! runs on (computed on the host from the input points), the network in burn, host weights
//! with the reference initialisation, model files, inference and training.

pub mod architecture;
pub mod file;
pub mod graph;
pub mod host_conv;
pub mod inference;
pub mod network;
pub mod train;
pub mod weights;

pub use architecture::{object_label, PARAMETER_COUNT};
pub use file::{load_segmenter, save_segmenter, SegmenterFile};
pub use graph::{PoolDraws, SampleGraph};
pub use inference::{logits, object_mask, segment_forward_file, SegmentSummary};
pub use network::{Gcn3d, SegInput};
pub use weights::SegWeights;
