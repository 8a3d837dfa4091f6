//! The training loop (`sarnet train`): epochs of teacher-forced training with Adam and StepLR,
//! validation, `log.jsonl`, checkpoints and `--resume`.
//!
//! Run folder `RUN`: `log.jsonl` and `curves.png` (both rewritten after every epoch),
//! `checkpoints/epoch-NNNN.safetensors`, `templates/` and, when training ends,
//! `model.safetensors` (a model file for `sarnet forward`).

use sarnet_renderer::output_lock::lock_output_dir;
use std::sync::Arc;
use std::time::Instant;

use super::adam::{Adam, AdamConfig};
use super::checkpoint::{
    checkpoint_path, latest_checkpoint, Checkpoint, CheckpointMeta, RngState, RunIdentity,
    CHECKPOINT_FORMAT, CHECKPOINT_VERSION,
};
use super::curves::{write_curves, CURVES_FILE};
use super::loader::{BatchSpec, BatchStream};
use super::log::{log_epoch, EpochRecord, LossRecord, Throughput};
use super::options::TrainOptions;
use super::resume::resume_from;
use super::run_folder::{log_path, model_path, write_templates};
use super::schedule::StepLr;
use super::step::{micro_batch_size, train_step};
use super::validation::{check_points, dataset_losses, val_pose_errors};
use crate::data::{self, sampling::epoch_order};
use crate::model::error::{Error, Result};
use crate::model::file::save_model;
use crate::model::weights::HostWeights;
use sarnet_renderer::atomic_file::remove_stale_temp_files;
use std::path::PathBuf;

/// What a finished [`train`] call did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrainSummary {
    /// The epoch training started at (0, or the resumed checkpoint's).
    pub start_epoch: u64,
    /// Epochs completed in total.
    pub epochs_done: u64,
    /// Losses of the last epoch.
    pub last: Option<EpochRecord>,
    /// The final model file.
    pub model: PathBuf,
}

/// Trains SAR-Net per `opts`, calling `on_epoch` after each epoch with its log record.
///
/// Stops with an error naming the file (and shard and sample) on any data problem, and
/// refuses to start over a run folder that already has checkpoints unless `resume` is set.
pub fn train(opts: &TrainOptions, mut on_epoch: impl FnMut(&EpochRecord)) -> Result<TrainSummary> {
    opts.validate()?;
    let devices = opts.backend.training_devices(&opts.devices)?;
    let device = devices[0].clone();
    let micro_batch = micro_batch_size(opts.micro_batch, opts.backend, opts.batch, devices.len());
    let train_set = Arc::new(data::open(&opts.data)?);
    check_points(&train_set, opts.points)?;
    let val_set = match &opts.val {
        Some(dir) => {
            let set = Arc::new(data::open(dir)?);
            check_points(&set, opts.points)?;
            Some(set)
        }
        None => None,
    };
    // Held until the run ends: a second `train` into this folder stops here.
    let _lock = lock_output_dir(&opts.out, None, &format!("train --out {}", opts.out.display()))?;
    if opts.resume && latest_checkpoint(&opts.out)?.is_none() {
        return Err(Error::Invalid(format!(
            "--resume: {} holds no checkpoint (checkpoints/ is missing or empty); nothing to \
             continue, and starting over would overwrite the run: train without --resume into \
             a new --out",
            opts.out.display()
        )));
    }
    std::fs::create_dir_all(opts.out.join("checkpoints")).map_err(Error::io(&opts.out))?;
    write_templates(&opts.out, &train_set)?;
    let schedule =
        StepLr { step_epochs: opts.lr_step_epochs, ..StepLr::reference(opts.batch, opts.lr) };
    let identity = RunIdentity {
        batch: opts.batch,
        points: opts.points,
        seed: opts.seed,
        resample: opts.resample,
        micro_batch: micro_batch.min(opts.batch),
        train_samples: train_set.len(),
        init: opts.init,
    };
    let log_path = log_path(&opts.out);

    let (mut model, mut adam, start_epoch, mut log) = match latest_checkpoint(&opts.out)? {
        Some((_, path)) if opts.resume => {
            // What a killed run was writing (a checkpoint, the log, the curves).
            for dir in [opts.out.clone(), opts.out.join("checkpoints")] {
                remove_stale_temp_files(&dir).map_err(Error::io(&dir))?;
            }
            resume_from(&path, &identity, &schedule, &log_path, &device)?
        }
        Some((_, path)) => {
            return Err(Error::Invalid(format!(
            "{} already holds checkpoint {}: pass --resume to continue it, or choose another --out",
            opts.out.display(),
            path.display()
        )))
        }
        None => (
            opts.init.weights(opts.seed).to_model(&device),
            Adam::new(AdamConfig::default(), &device),
            0,
            Vec::new(),
        ),
    };

    for epoch in start_epoch..opts.epochs {
        let lr = schedule.lr(epoch);
        let spec =
            BatchSpec { points: opts.points, seed: opts.seed, epoch, resample: opts.resample };
        let order = epoch_order(opts.seed, epoch, train_set.len());
        let start = Instant::now();
        let mut sums = [0.0f64; 5];
        let mut samples = 0usize;
        for batch in
            BatchStream::start(Arc::clone(&train_set), order, opts.batch, spec, opts.workers)
        {
            let batch = batch?;
            let (next, values) = train_step(model, &mut adam, &batch, micro_batch, lr, &devices);
            model = next;
            if values.iter().any(|v| !v.is_finite()) {
                let (shard, sample) = train_set.locate(batch.indices[0]);
                return Err(Error::Invalid(format!(
                    "epoch {epoch}: non-finite loss {values:?} on the batch starting at {} sample {sample}",
                    shard.display()
                )));
            }
            for (s, v) in sums.iter_mut().zip(values) {
                *s += v as f64 * batch.len() as f64;
            }
            samples += batch.len();
        }
        let seconds = start.elapsed().as_secs_f64();
        let train_losses = LossRecord::from_array(sums.map(|s| s / samples.max(1) as f64));
        let val = match &val_set {
            Some(set) => Some(dataset_losses(
                &model,
                set,
                opts.points,
                opts.batch,
                opts.seed,
                opts.workers,
                &device,
            )?),
            None => None,
        };
        let val_pose = match &val_set {
            Some(set) => Some(val_pose_errors(&model, set, opts)?),
            None => None,
        };
        let record = EpochRecord {
            epoch,
            lr,
            train: train_losses,
            val,
            val_pose,
            throughput: Throughput::new(samples, seconds),
        };
        let curves = |log: &[EpochRecord]| write_curves(&opts.out.join(CURVES_FILE), log);
        log_epoch(&mut log, record, &log_path, curves, &mut on_epoch)?;
        let done = epoch + 1;
        if done % opts.checkpoint_every == 0 || done == opts.epochs {
            let checkpoint = Checkpoint {
                meta: CheckpointMeta {
                    format: CHECKPOINT_FORMAT.to_string(),
                    version: CHECKPOINT_VERSION,
                    epochs_done: done,
                    adam_step: adam.steps(),
                    adam: AdamConfig::default(),
                    scheduler: schedule,
                    rng: RngState { seed: opts.seed, next_epoch: done },
                    run: identity.clone(),
                    content_sha256: None,
                },
                model: HostWeights::from_model(&model),
                adam: adam.to_host(),
            };
            checkpoint.save(&checkpoint_path(&opts.out, done))?;
        }
    }

    let model_path = model_path(&opts.out);
    save_model(&model_path, &HostWeights::from_model(&model))?;
    Ok(TrainSummary {
        start_epoch,
        epochs_done: opts.epochs.max(start_epoch),
        last: log.last().cloned(),
        model: model_path,
    })
}
