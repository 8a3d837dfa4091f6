//! Evaluation and prediction: network outputs to metric poses, scored against ground truth.
//!
//! * [`set`]: predict every instance of a dataset folder ([`evaluate_set`], `sarnet eval`);
//! * [`purified_set`]: the same through the purification stages or from simulated detector masks;
//! * [`instance`]: one evaluated instance with its errors;
//! * [`outputs`]: the files of an evaluation folder;
//! * [`summary`]: per-class error statistics (`errors.json`);
//! * [`observation`]: depth image + mask → network input cloud (spec §4 steps 1–7);
//! * [`purify`]: the 3D-GCN segmenter, the gap cut and the outlier filter between the two
//!   normalisations;
//! * [`gap_cut`]: the far points a segmenter keeps, cut at the first empty shell;
//! * [`outlier_filter`]: open3d's statistical outlier removal;
//! * [`predict`]: one instance of a depth image (`sarnet predict`);
//! * [`overlay`]: posed boxes and axes drawn over an image;
//! * [`bench`]: milliseconds per stage of the inference pipeline (`sarnet bench predict`).

pub mod bench;
pub mod gap_cut;
pub mod instance;
pub mod observation;
pub mod outlier_filter;
pub mod outputs;
pub mod overlay;
pub mod predict;
pub mod purified_set;
pub mod purify;
pub mod set;
pub mod summary;

pub use instance::InstanceResult;
pub use observation::{DepthAndMask, ObservationError};
pub use outputs::write_evaluation;
pub use overlay::{BoxStyle, Picture};
pub use predict::{predict_depth_instance, predict_files, PredictRequest, Prediction};
pub use purified_set::{evaluate_set_purified, MaskSource, PurificationCounts};
pub use purify::{PointsKept, Purifier};
pub use set::{evaluate_set, image_records, EvalSetOptions, SetEvaluation};
pub use summary::{summarise, ErrorStats, ErrorSummary};
