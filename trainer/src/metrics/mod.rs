//! The NOCS evaluation with SAR-Net's fixed 3D IoU (spec §5).
//!
//! * [`input`]: the JSON input records;
//! * [`boxes`]: box corners and 3D IoU (fixed, or the original NOCS bug);
//! * [`errors`]: rotation/translation errors;
//! * [`matching`]: IoU matching and pose matching;
//! * [`ap`]: VOC all-point AP and accuracy;
//! * [`thresholds`]: the threshold lists;
//! * [`mod@evaluate`]: per-class aggregation, [`evaluate_file`];
//! * [`report`]: `metrics.json` and the text table;
//! * [`plots`]: PNG curves.
//!
//! ```no_run
//! use sarnet_trainer::metrics::{evaluate_file, write_plots, EvalOptions};
//! let result = evaluate_file("results.json".as_ref(), &EvalOptions::default())?;
//! print!("{}", result.table());
//! result.write_metrics_json("out/metrics.json".as_ref())?;
//! write_plots("out".as_ref(), &result)?;
//! # Ok::<(), sarnet_trainer::metrics::Error>(())
//! ```

pub mod ap;
pub mod boxes;
pub mod errors;
pub mod evaluate;
pub mod input;
pub mod matching;
pub mod plots;
pub mod report;
pub mod thresholds;

pub use boxes::IouMode;
pub use evaluate::{evaluate, evaluate_file, ClassResult, Curves, EvalOptions, EvalResult};
pub use input::{load_records, parse_records, ImageRecord};
pub use plots::write_plots;
pub use report::{MetricsJson, Statistic, SummaryMetric};
pub use thresholds::Thresholds;

use std::path::PathBuf;

/// Errors of the evaluation.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written (the crate's file error, which
    /// names the path).
    #[error(transparent)]
    File(#[from] crate::model::error::Error),
    /// An evaluation input file is malformed: the file and what is wrong in it.
    #[error("{}: {source}", path.display())]
    Input {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong (record, field).
        source: Box<Error>,
    },
    /// Malformed JSON.
    #[error("invalid JSON: {source}")]
    Json {
        /// The cause (with line and column).
        source: serde_json::Error,
    },
    /// The input is not a list of records.
    #[error("{0}")]
    Format(String),
    /// A record is not an object, or is inconsistent.
    #[error("record {record}: {message}")]
    Record {
        /// 0-based record index.
        record: usize,
        /// What is wrong.
        message: String,
    },
    /// A field of a record is missing or malformed.
    #[error("record {record}: field `{field}`: {message}")]
    Field {
        /// 0-based record index.
        record: usize,
        /// The field, with the element index for list elements (`gt_RTs[2]`).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A pose entering the pose errors has a bottom row other than `[0, 0, 0, 1]`.
    #[error("record {record}: pred_RTs[{pred}] vs gt_RTs[{gt}]: {source}")]
    Pose {
        /// 0-based record index.
        record: usize,
        /// Index in `pred_RTs`.
        pred: usize,
        /// Index in `gt_RTs`.
        gt: usize,
        /// The malformed pose.
        source: errors::BottomRowError,
    },
    /// A plot could not be drawn or encoded.
    #[error("plot {}: {message}", path.display())]
    Plot {
        /// The target file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

/// Result type of the evaluation.
pub type Result<T> = std::result::Result<T, Error>;
