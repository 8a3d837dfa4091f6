//! `log.jsonl` of a segmenter run: one [`SegEpochRecord`] a line.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::model::error::{Error, Result};
use crate::train::log::Throughput;

/// One epoch's line of `log.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegEpochRecord {
    pub epoch: u64,
    pub lr: f64,
    /// Mean cross-entropy over the epoch's points.
    pub train_loss: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_loss: Option<f64>,
    /// Share of validation points whose object / not-object label is right (the other
    /// categories' logits masked, as at inference).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_accuracy: Option<f64>,
    /// Mean over validation instances of the IoU of the predicted and the true object points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_object_iou: Option<f64>,
    #[serde(flatten)]
    pub throughput: Throughput,
}

/// The records of `log.jsonl` at `path` for epochs before `epochs` (none when it is absent).
pub(super) fn read_log(path: &Path, epochs: u64) -> Result<Vec<SegEpochRecord>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::io(path)(e)),
    };
    let mut log: Vec<SegEpochRecord> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| Error::format(path, format!("line {}: {e}", i + 1)))
        })
        .collect::<Result<_>>()?;
    log.retain(|r| r.epoch < epochs);
    Ok(log)
}
