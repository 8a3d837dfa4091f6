//! `sarnet train-segmenter`: the 3D-GCN trained on the `--segmentation` fields of a dataset
//! with cross-entropy over the 12 labels and the reference recipe (`config/config_seg3d.py`:
//! 50 epochs, batch 48, lr 1.2e-3 for batch 48, scaled linearly with the batch; Adam with
//! PyTorch's defaults; constant rate, as the config gives no schedule).
//!
//! Run folder: `log.jsonl` and `curves.png` rewritten after every epoch, atomic
//! `checkpoints/epoch-NNNN.safetensors`, `model.safetensors` (a segmenter file) at the end;
//! `--resume` continues from the latest checkpoint bit for bit (every draw is a function of
//! the seed, the epoch and the sample or batch). The folder is locked against a second run.
//!
//! Each point's target is `2c` (not the object) or `2c + 1` (the object) for its sample's
//! category c. The pooling rows are drawn once per batch (seeded), shared by its
//! micro-batches, so the step does not depend on the micro-batch size beyond float rounding.
//! The micro-batches run on one thread per core on the CPU (`step.rs`), summed in order.

use std::time::Instant;

use sarnet_renderer::atomic_file::remove_stale_temp_files;
use sarnet_renderer::output_lock::lock_output_dir;
use sarnet_renderer::Category;

use super::batches::{batch_of, draws, open_set};
use super::curves::write_seg_curves;
use super::log::{read_log, SegEpochRecord};
use super::options::SegTrainOptions;
use super::state::{
    HostAdam, SegCheckpoint, SegCheckpointMeta, SegRunIdentity, SEG_CHECKPOINT_FORMAT,
};
use super::step::micro_batch_parts;
use super::validation::validate;
use crate::data::sampling::epoch_order;
use crate::model::error::{Error, Result};
use crate::segmenter::graph::check_point_count;
use crate::segmenter::{save_segmenter, SegWeights};
use crate::train::checkpoint::{checkpoint_path, latest_checkpoint};
use crate::train::log::{log_epoch, Throughput};

/// Trains the segmenter per `opts`, calling `on_epoch` after each epoch; returns the log.
pub fn train_segmenter(
    opts: &SegTrainOptions,
    mut on_epoch: impl FnMut(&SegEpochRecord),
) -> Result<Vec<SegEpochRecord>> {
    if opts.batch == 0 || opts.micro_batch == 0 || opts.epochs == 0 || opts.checkpoint_every == 0 {
        return Err(Error::Invalid(
            "--batch, --micro-batch, --epochs and --checkpoint-every must be at least 1".into(),
        ));
    }
    if opts.batch > 4096 {
        return Err(Error::Invalid(format!("--batch {} is more than 4096", opts.batch)));
    }
    check_point_count(opts.points).map_err(|m| Error::Invalid(format!("--points: {m}")))?;
    let (train_set, q) = open_set(&opts.data, opts.points)?;
    let val = match &opts.val {
        Some(dir) => Some(open_set(dir, opts.points)?),
        None => None,
    };
    let _lock =
        lock_output_dir(&opts.out, None, &format!("train-segmenter --out {}", opts.out.display()))?;
    let ckpt_dir = opts.out.join("checkpoints");
    std::fs::create_dir_all(&ckpt_dir).map_err(Error::io(&ckpt_dir))?;
    let lr = opts.lr();
    let train_samples = opts.max_samples.map_or(train_set.len(), |m| m.min(train_set.len()));
    // The categories the segmenter sees (its file records them; predict refuses others).
    let categories: Vec<Category> = if train_samples == train_set.len() {
        let counts = &train_set.manifest().category_counts;
        counts.iter().filter(|(_, &n)| n > 0).map(|(c, _)| *c).collect()
    } else {
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..train_samples {
            let c = train_set.sample(i)?.category;
            seen.extend(Category::from_index(usize::from(c)));
        }
        seen.into_iter().collect()
    };
    let identity = SegRunIdentity {
        batch: opts.batch,
        micro_batch: opts.micro_batch,
        points: opts.points,
        seed: opts.seed,
        train_samples,
        lr_bits: lr.to_bits(),
    };
    let log_path = opts.out.join("log.jsonl");
    let (mut weights, mut adam, start, mut log) = match latest_checkpoint(&opts.out)? {
        Some((_, path)) if opts.resume => {
            for dir in [opts.out.clone(), ckpt_dir.clone()] {
                remove_stale_temp_files(&dir).map_err(Error::io(&dir))?;
            }
            let c = SegCheckpoint::load(&path)?;
            if c.meta.run != identity {
                return Err(Error::Invalid(format!(
                    "--resume: {} was written with {:?}, this run has {:?}",
                    path.display(),
                    c.meta.run,
                    identity
                )));
            }
            let done = c.meta.epochs_done;
            (c.weights, c.adam, done, read_log(&log_path, done)?)
        }
        Some((_, path)) => {
            return Err(Error::Invalid(format!(
            "{} already holds checkpoint {}: pass --resume to continue it, or choose another --out",
            opts.out.display(),
            path.display()
        )))
        }
        None if opts.resume => {
            return Err(Error::Invalid(format!(
                "--resume: {} holds no checkpoint",
                opts.out.display()
            )))
        }
        None => {
            let w = SegWeights::reference_init(opts.seed);
            let a = HostAdam::new(&w);
            (w, a, 0, Vec::new())
        }
    };
    let dev = opts.backend.training_device()?;
    let n = opts.points;
    for epoch in start..opts.epochs {
        let started = Instant::now();
        let order = epoch_order(opts.seed, epoch, train_samples);
        let (mut loss_sum, mut samples) = (0.0f64, 0usize);
        for (k, indices) in order.chunks(opts.batch).enumerate() {
            let b = batch_of(&train_set, indices, q, n, opts.seed, epoch)?;
            let d = draws(opts.seed, epoch, k, n);
            let mut grads: Option<Vec<Vec<f32>>> = None;
            let scale = 1.0 / (indices.len() * n) as f64;
            let parts = micro_batch_parts(
                &weights,
                &b,
                indices.len(),
                opts.micro_batch,
                n,
                &d,
                scale,
                &dev,
            );
            for (value, part) in parts {
                loss_sum += f64::from(value) * indices.len() as f64;
                match grads.as_mut() {
                    None => grads = Some(part),
                    Some(all) => all
                        .iter_mut()
                        .zip(part)
                        .for_each(|(a, p)| a.iter_mut().zip(p).for_each(|(x, y)| *x += y)),
                }
            }
            let grads = grads.expect("a batch has at least one micro-batch");
            if grads.iter().flatten().any(|g| !g.is_finite()) {
                return Err(Error::Invalid(format!(
                    "epoch {epoch}: non-finite gradient in batch {k}"
                )));
            }
            adam.step(&mut weights, &grads, lr);
            samples += indices.len();
        }
        let seconds = started.elapsed().as_secs_f64();
        let (val_loss, val_accuracy, val_object_iou) = match &val {
            Some((set, vq)) => {
                let (l, a, i) = validate(&weights, set, *vq, opts)?;
                (Some(l), Some(a), Some(i))
            }
            None => (None, None, None),
        };
        let record = SegEpochRecord {
            epoch,
            lr,
            train_loss: loss_sum / samples.max(1) as f64,
            val_loss,
            val_accuracy,
            val_object_iou,
            throughput: Throughput::new(samples, seconds),
        };
        let curves = |log: &[SegEpochRecord]| write_seg_curves(&opts.out.join("curves.png"), log);
        log_epoch(&mut log, record, &log_path, curves, &mut on_epoch)?;
        let done = epoch + 1;
        if done % opts.checkpoint_every == 0 || done == opts.epochs {
            SegCheckpoint {
                meta: SegCheckpointMeta {
                    format: SEG_CHECKPOINT_FORMAT.to_string(),
                    epochs_done: done,
                    adam_step: adam.step,
                    run: identity.clone(),
                    categories: categories.iter().map(|c| c.name().to_string()).collect(),
                },
                weights: weights.clone(),
                adam: adam.clone(),
            }
            .save(&checkpoint_path(&opts.out, done))?;
        }
    }
    save_segmenter(&opts.out.join("model.safetensors"), &weights, &categories)?;
    Ok(log)
}
