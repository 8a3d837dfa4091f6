//! The training loop (`sarnet train`): epochs of teacher-forced training with Adam and StepLR,
//! validation, `log.jsonl`, checkpoints and `--resume`.
//!
//! Run folder `RUN`: `log.jsonl` and `curves.png` (both rewritten after every epoch),
//! `checkpoints/epoch-NNNN.safetensors` and, when training ends, `model.safetensors` (a model
//! file for `sarnet forward`).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use burn::module::Module;
use burn::tensor::Device;

use super::adam::{Adam, AdamConfig};
use super::checkpoint::{
    checkpoint_path, latest_checkpoint, Checkpoint, CheckpointMeta, RngState, RunIdentity,
    CHECKPOINT_FORMAT, CHECKPOINT_VERSION,
};
use super::curves::{write_curves, CURVES_FILE};
use super::dataset::Dataset;
use super::init::Init;
use super::loader::{BatchSpec, BatchStream};
use super::log::{read_log, write_log, EpochRecord, LossRecord, ValPose, VAL_POSE_LIMIT};
use super::sampling::epoch_order;
use super::schedule::StepLr;
use super::step::{micro_batch_size, train_step};
use crate::eval::summary::error_stats;
use crate::eval::{evaluate_set, EvalSetOptions};
use crate::model::backend::{Backend, DeviceSelection};
use crate::model::error::{Error, Result};
use crate::model::file::save_model;
use crate::model::loss::losses;
use crate::model::network::{CoarseShape, SarNet};
use crate::model::weights::HostWeights;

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

    fn validate(&self) -> Result<()> {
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
        if self.points < crate::model::architecture::MIN_POINTS {
            return Err(Error::Invalid(format!(
                "--points must be at least {}",
                crate::model::architecture::MIN_POINTS
            )));
        }
        if let Some(lr) = self.lr {
            if !(lr.is_finite() && lr > 0.0) {
                return Err(Error::Invalid(format!(
                    "--lr must be a positive number, got {lr}"
                )));
            }
        }
        Ok(())
    }
}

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
    let train_set = Arc::new(Dataset::open(&opts.data)?);
    check_points(&train_set, opts.points)?;
    let val_set = match &opts.val {
        Some(dir) => {
            let set = Arc::new(Dataset::open(dir)?);
            check_points(&set, opts.points)?;
            Some(set)
        }
        None => None,
    };
    // Pose errors need the ground truth the dataset builder stores; other sets log losses only.
    let val_has_truth = val_set
        .as_ref()
        .is_some_and(|set| set.ground_truth(0).is_ok());
    std::fs::create_dir_all(opts.out.join("checkpoints")).map_err(Error::io(&opts.out))?;
    write_templates(&opts.out, &train_set)?;
    let schedule = StepLr {
        step_epochs: opts.lr_step_epochs,
        ..StepLr::reference(opts.batch, opts.lr)
    };
    let identity = RunIdentity {
        batch: opts.batch,
        points: opts.points,
        seed: opts.seed,
        resample: opts.resample,
        micro_batch: micro_batch.min(opts.batch),
        train_samples: train_set.len(),
        init: opts.init,
    };
    let log_path = opts.out.join("log.jsonl");

    let (mut model, mut adam, start_epoch, mut log) = match latest_checkpoint(&opts.out)? {
        Some((_, path)) if opts.resume => {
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
        let spec = BatchSpec {
            points: opts.points,
            seed: opts.seed,
            epoch,
            resample: opts.resample,
        };
        let order = epoch_order(opts.seed, epoch, train_set.len());
        let start = Instant::now();
        let mut sums = [0.0f64; 5];
        let mut samples = 0usize;
        for batch in BatchStream::start(
            Arc::clone(&train_set),
            order,
            opts.batch,
            spec,
            opts.workers,
        ) {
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
            Some(set) if val_has_truth => Some(val_pose_errors(&model, set, opts)?),
            _ => None,
        };
        let record = EpochRecord {
            epoch,
            lr,
            train: train_losses,
            val,
            val_pose,
            samples,
            seconds,
            samples_per_second: samples as f64 / seconds.max(1e-9),
        };
        log.push(record.clone());
        write_log(&log_path, &log)?;
        write_curves(&opts.out.join(CURVES_FILE), &log)?;
        on_epoch(&record);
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
                    rng: RngState {
                        seed: opts.seed,
                        next_epoch: done,
                    },
                    run: identity.clone(),
                },
                model: HostWeights::from_model(&model),
                adam: adam.to_host(),
            };
            checkpoint.save(&checkpoint_path(&opts.out, done))?;
        }
    }

    let model_path = opts.out.join("model.safetensors");
    save_model(&model_path, &HostWeights::from_model(&model))?;
    Ok(TrainSummary {
        start_epoch,
        epochs_done: opts.epochs.max(start_epoch),
        last: log.last().cloned(),
        model: model_path,
    })
}

/// Writes the training set's six templates to `RUN/templates/`, so `sarnet predict` finds
/// the templates the model was trained with next to the model file.
fn write_templates(out: &Path, set: &Dataset) -> Result<()> {
    let dir = out.join("templates");
    std::fs::create_dir_all(&dir).map_err(Error::io(&dir))?;
    for (c, name) in super::dataset::CATEGORY_NAMES.iter().enumerate() {
        let text: String = set
            .template(c)
            .iter()
            .map(|p| format!("v {} {} {}\n", p[0], p[1], p[2]))
            .collect();
        let path = dir.join(format!("{name}_fps_36_normalized.obj"));
        crate::atomic_file::write_atomic(&path, text.as_bytes()).map_err(Error::io(&path))?;
    }
    Ok(())
}

/// Pose errors of the current weights on the first [`VAL_POSE_LIMIT`] validation instances,
/// in test mode on the inference device (as `sarnet eval` computes them).
fn val_pose_errors(model: &SarNet, set: &Dataset, opts: &TrainOptions) -> Result<ValPose> {
    let device = opts.backend.device()?;
    let eval_model = HostWeights::from_model(model).to_model(&device);
    let eval_opts = EvalSetOptions {
        points: opts.points,
        seed: opts.seed,
        limit: Some(VAL_POSE_LIMIT),
        batch: 16,
    };
    let evaluation = evaluate_set(&eval_model, set, &eval_opts, |_, _| {})?;
    let stats = error_stats(&evaluation.instances.iter().collect::<Vec<_>>());
    Ok(ValPose {
        instances: stats.instances,
        rotation_deg_median: stats.rotation_deg_median,
        translation_cm_median: stats.translation_cm_median,
        within_10deg_5cm_percent: stats.within_10deg_5cm_percent,
    })
}

type Resumed = (SarNet, Adam, u64, Vec<EpochRecord>);

/// Restores model, optimiser, schedule position and the log up to the checkpoint.
fn resume_from(
    path: &Path,
    identity: &RunIdentity,
    schedule: &StepLr,
    log_path: &Path,
    device: &Device,
) -> Result<Resumed> {
    let checkpoint = Checkpoint::load(path)?;
    if &checkpoint.meta.run != identity {
        return Err(Error::format(
            path,
            format!(
                "was written with {:?}; this run has {identity:?}: resume with the same options",
                checkpoint.meta.run
            ),
        ));
    }
    if &checkpoint.meta.scheduler != schedule {
        return Err(Error::format(
            path,
            format!(
                "was written with learning rate {} (×{} every {} epochs); this run has {} (×{} every {})",
                checkpoint.meta.scheduler.lr0,
                checkpoint.meta.scheduler.gamma,
                checkpoint.meta.scheduler.step_epochs,
                schedule.lr0,
                schedule.gamma,
                schedule.step_epochs
            ),
        ));
    }
    let done = checkpoint.meta.epochs_done;
    // Epochs logged after the checkpoint are redone, so their lines are dropped.
    let mut log = read_log(log_path)?;
    log.retain(|r| r.epoch < done);
    if log.len() as u64 != done {
        return Err(Error::format(
            log_path,
            format!(
                "holds {} epochs before the checkpoint after epoch {done}",
                log.len()
            ),
        ));
    }
    let model = checkpoint.model.to_model(device);
    let adam = Adam::from_host(checkpoint.meta.adam, &checkpoint.adam, device);
    Ok((model, adam, done, log))
}

/// Mean losses of `model` over every sample of `set` (teacher forcing, fixed point subsets of
/// `points` points seeded by `seed`, no gradients), in batches of `batch` on `device`.
pub fn dataset_losses(
    model: &SarNet,
    set: &Arc<Dataset>,
    points: usize,
    batch: usize,
    seed: u64,
    workers: usize,
    device: &Device,
) -> Result<LossRecord> {
    check_points(set, points)?;
    let plain = model.valid();
    let device = device.clone().inner();
    let spec = BatchSpec {
        points,
        seed,
        epoch: 0,
        resample: false,
    };
    let mut sums = [0.0f64; 5];
    let mut samples = 0usize;
    for host in BatchStream::start(
        Arc::clone(set),
        (0..set.len()).collect(),
        batch.max(1),
        spec,
        workers,
    ) {
        let host = host?;
        let input = host.input(&device);
        let targets = host.targets(&device);
        let out = plain.forward(&input, CoarseShape::GroundTruth(targets.sc.clone()));
        let values = losses(&out, &targets).values();
        for (s, v) in sums.iter_mut().zip(values) {
            *s += v as f64 * host.len() as f64;
        }
        samples += host.len();
    }
    Ok(LossRecord::from_array(
        sums.map(|s| s / samples.max(1) as f64),
    ))
}

fn check_points(set: &Dataset, points: usize) -> Result<()> {
    if set.is_empty() {
        return Err(Error::format(set.dir(), "the dataset has no samples"));
    }
    if points > set.stored_points() {
        return Err(Error::format(
            set.dir(),
            format!(
                "stores {} points per sample; --points {points} needs at least that many",
                set.stored_points()
            ),
        ));
    }
    Ok(())
}
