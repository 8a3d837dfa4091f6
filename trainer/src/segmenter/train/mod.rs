//! Training of the 3D-GCN segmenter (`sarnet train-segmenter`) on the `--segmentation`
//! fields of a dataset: the options and the reference recipe ([`options`]), the loop
//! ([`run`]), batches of the set ([`batches`]), the loss and its gradients ([`loss`]),
//! validation ([`validation`]), `log.jsonl` ([`log`]), Adam and checkpoints ([`state`]) and
//! the curves ([`curves`]).

pub mod batches;
pub mod curves;
pub mod log;
pub mod loss;
pub mod options;
pub mod run;
pub mod state;
pub mod step;
pub mod validation;

pub use log::SegEpochRecord;
pub use options::SegTrainOptions;
pub use run::train_segmenter;
