//! Training of the 3D-GCN segmenter (`sarnet train-segmenter`) on the `--segmentation`
//! fields of a dataset: the loop and validation ([`run`]), Adam and checkpoints ([`state`]),
//! the curves ([`curves`]).

pub mod curves;
pub mod run;
pub mod state;

pub use run::{train_segmenter, SegEpochRecord, SegTrainOptions};
