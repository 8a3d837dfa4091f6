//! What `sarnet train-segmenter` takes, with the reference recipe (`config/config_seg3d.py`)
//! as its defaults.

use std::path::PathBuf;

use crate::model::backend::Backend;

/// Reference batch and learning rate (`config_seg3d.py`).
pub const REFERENCE_BATCH: usize = 48;
/// Learning rate at [`REFERENCE_BATCH`].
pub const REFERENCE_LR: f64 = 1.2e-3;

/// What `sarnet train-segmenter` takes.
#[derive(Debug, Clone)]
pub struct SegTrainOptions {
    pub data: PathBuf,
    pub val: Option<PathBuf>,
    pub out: PathBuf,
    pub epochs: u64,
    pub batch: usize,
    /// Samples per forward/backward pass (the activations at 2,048 points are large).
    pub micro_batch: usize,
    /// Points per sample (≤ the stored `seg_points`; a seeded subset when fewer).
    pub points: usize,
    /// None: `1.2e-3 · batch / 48`.
    pub lr: Option<f64>,
    pub seed: u64,
    pub backend: Backend,
    pub checkpoint_every: u64,
    pub resume: bool,
    /// Train on the first this many samples of the set only (the demo's reduced run).
    pub max_samples: Option<usize>,
}

impl SegTrainOptions {
    /// The reference recipe for `data` into `out`.
    pub fn new(data: PathBuf, out: PathBuf) -> Self {
        SegTrainOptions {
            data,
            val: None,
            out,
            epochs: 50,
            batch: REFERENCE_BATCH,
            micro_batch: 4,
            points: 2048,
            lr: None,
            seed: 0,
            backend: Backend::Cpu,
            checkpoint_every: 1,
            resume: false,
            max_samples: None,
        }
    }

    pub(super) fn lr(&self) -> f64 {
        self.lr.unwrap_or(REFERENCE_LR * self.batch as f64 / REFERENCE_BATCH as f64)
    }
}
