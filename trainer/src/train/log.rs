//! The per-epoch training log `RUN/log.jsonl`: one JSON object per epoch, rewritten atomically
//! after every epoch.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::model::error::{Error, Result};
use crate::model::storage::write_atomic;

/// The five losses of spec §3.5, averaged over samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LossRecord {
    /// `sa + sc + oc + os`.
    pub total: f64,
    /// Shape alignment.
    pub sa: f64,
    /// Symmetric cloud.
    pub sc: f64,
    /// Centre votes.
    pub oc: f64,
    /// Size.
    pub os: f64,
}

impl LossRecord {
    /// From `[total, sa, sc, oc, os]`.
    pub fn from_array(v: [f64; 5]) -> Self {
        LossRecord { total: v[0], sa: v[1], sc: v[2], oc: v[3], os: v[4] }
    }
}

/// Validation pose errors of one epoch, over the first [`VAL_POSE_LIMIT`] instances.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ValPose {
    /// Instances evaluated.
    pub instances: usize,
    /// Median rotation error, degrees (about y only for symmetric classes).
    pub rotation_deg_median: f64,
    /// Median translation error, cm.
    pub translation_cm_median: f64,
    /// Share within 10° and 5 cm, percent.
    pub within_10deg_5cm_percent: f64,
}

/// Validation instances whose pose errors are logged each epoch, at most.
pub const VAL_POSE_LIMIT: usize = 512;

/// One line of `log.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    /// 0-based epoch.
    pub epoch: u64,
    /// Learning rate used in the epoch.
    pub lr: f64,
    /// Mean training losses (teacher forcing).
    pub train: LossRecord,
    /// Mean validation losses (same definition, no gradient), when a validation set is given.
    pub val: Option<LossRecord>,
    /// Pose errors of the validation set (test mode, RANSAC + voting as `sarnet eval`), when
    /// it holds the ground truth of `sarnet dataset build`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_pose: Option<ValPose>,
    /// Samples, seconds and samples per second of the training pass.
    #[serde(flatten)]
    pub throughput: Throughput,
}

/// How much an epoch's training pass did and how fast: the last fields of a line of a
/// pose or segmenter `log.jsonl`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Throughput {
    /// Training samples seen.
    pub samples: usize,
    /// Wall-clock seconds of the training pass.
    pub seconds: f64,
    /// Training throughput (forward, backward, step).
    pub samples_per_second: f64,
}

impl Throughput {
    /// `samples` in `seconds` (a zero time counts as a nanosecond).
    pub fn new(samples: usize, seconds: f64) -> Self {
        Throughput { samples, seconds, samples_per_second: samples as f64 / seconds.max(1e-9) }
    }
}

/// Reads `log.jsonl`, naming the file and line on error. A missing file is an empty log.
pub fn read_log(path: &Path) -> Result<Vec<EpochRecord>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::io(path)(e)),
    };
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| Error::format(path, format!("line {}: {e}", i + 1)))
        })
        .collect()
}

/// Writes the whole log atomically, one record per line.
pub fn write_log<R: Serialize>(path: &Path, records: &[R]) -> Result<()> {
    let mut text = String::new();
    for r in records {
        text.push_str(&serde_json::to_string(r).expect("log records serialise"));
        text.push('\n');
    }
    write_atomic(path, text.as_bytes())
}

/// The end of an epoch of either training loop: appends `record` to `log`, rewrites
/// `log_path` and the curves (`write_curves`) from the whole log, then hands the record to
/// `on_epoch`.
pub fn log_epoch<R: Serialize + Clone>(
    log: &mut Vec<R>,
    record: R,
    log_path: &Path,
    write_curves: impl FnOnce(&[R]) -> Result<()>,
    on_epoch: impl FnOnce(&R),
) -> Result<()> {
    log.push(record.clone());
    write_log(log_path, log)?;
    write_curves(log)?;
    on_epoch(&record);
    Ok(())
}
