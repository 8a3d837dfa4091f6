//! The options of `sarnet train` and their checks.

use std::path::PathBuf;

use super::init::Init;
use crate::model::backend::{Backend, DeviceSelection};
use crate::model::error::{Error, Result};

/// The largest `--batch` (and `--micro-batch`): 4096 samples.
pub const MAX_BATCH: usize = 4096;
/// The most `--workers` threads preparing batches.
pub const MAX_WORKERS: usize = 256;

/// Options of `sarnet train`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainOptions {
    /// Training dataset folder (`--data`).
    pub data: PathBuf,
    /// Validation dataset folder (`--val`), optional.
    pub val: Option<PathBuf>,
    /// Run folder (`--out`).
    pub out: PathBuf,
    /// Epochs to train in total (`--epochs`, 100).
    pub epochs: u64,
    /// Samples per batch (`--batch`, 32).
    pub batch: usize,
    /// Initial learning rate (`--lr`); default `1e-4 · batch / 8`.
    pub lr: Option<f64>,
    /// Epochs between the ×0.75 learning-rate decays (`--lr-step-epochs`, 4 as the reference).
    pub lr_step_epochs: u64,
    /// Points drawn per sample (`--points`, 1024).
    pub points: usize,
    /// Compute backend (`--backend`, cpu).
    pub backend: Backend,
    /// Devices of the backend to train on, data parallel (`--devices`, the default device).
    pub devices: DeviceSelection,
    /// Continue from the last checkpoint in `out` (`--resume`).
    pub resume: bool,
    /// Seed of initialisation, shuffles and point subsets (`--seed`, 0).
    pub seed: u64,
    /// Weight initialisation of a fresh run (`--init`, reference).
    pub init: Init,
    /// Redraw each sample's point subset every epoch (`--resample`); by default it is fixed
    /// per sample, as in the reference loader.
    pub resample: bool,
    /// Write a checkpoint every this many epochs (`--checkpoint-every`, 2 as the reference);
    /// the last epoch always gets one.
    pub checkpoint_every: u64,
    /// Batch-assembly threads (`--workers`, 2).
    pub workers: usize,
    /// Samples per forward/backward pass; a batch's gradients are accumulated over its
    /// micro-batches, which are spread over the devices (`--micro-batch`; `None`: 8 on the
    /// CPU, the batch shared by the devices on a GPU backend). Changes only float rounding,
    /// and speed.
    pub micro_batch: Option<usize>,
}

impl TrainOptions {
    /// The defaults of `sarnet train` for the given folders.
    pub fn new(data: impl Into<PathBuf>, val: Option<PathBuf>, out: impl Into<PathBuf>) -> Self {
        TrainOptions {
            data: data.into(),
            val,
            out: out.into(),
            epochs: 100,
            batch: 32,
            lr: None,
            lr_step_epochs: 4,
            points: 1024,
            backend: Backend::Cpu,
            devices: DeviceSelection::Default,
            resume: false,
            seed: 0,
            init: Init::Reference,
            resample: false,
            checkpoint_every: 2,
            workers: 2,
            micro_batch: None,
        }
    }

    /// Checks every option against its bounds: counts at least 1, `--batch` and
    /// `--micro-batch` at most [`MAX_BATCH`], `--workers` at most [`MAX_WORKERS`], `--points`
    /// at least 32 (and at most the points the set stores, checked when it is opened).
    pub(super) fn validate(&self) -> Result<()> {
        if self.batch == 0
            || self.epochs == 0
            || self.checkpoint_every == 0
            || self.lr_step_epochs == 0
            || self.workers == 0
            || self.micro_batch == Some(0)
        {
            return Err(Error::Invalid(
                "--batch, --epochs, --checkpoint-every, --lr-step-epochs, --workers and --micro-batch must be at least 1".into(),
            ));
        }
        for (option, value, max) in [
            ("--batch", self.batch, MAX_BATCH),
            ("--workers", self.workers, MAX_WORKERS),
            ("--micro-batch", self.micro_batch.unwrap_or(1), MAX_BATCH),
        ] {
            if value > max {
                return Err(Error::Invalid(format!("{option} is {value}; at most {max}")));
            }
        }
        if self.points < crate::model::architecture::MIN_POINTS {
            return Err(Error::Invalid(format!(
                "--points must be at least {}",
                crate::model::architecture::MIN_POINTS
            )));
        }
        if let Some(lr) = self.lr {
            if !(lr.is_finite() && lr > 0.0) {
                return Err(Error::Invalid(format!("--lr must be a positive number, got {lr}")));
            }
        }
        Ok(())
    }
}
