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

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use sarnet_renderer::atomic_file::remove_stale_temp_files;
use sarnet_renderer::dataset::format::DatasetReader;
use sarnet_renderer::output_lock::lock_output_dir;
use sarnet_renderer::Category;

use super::curves::write_seg_curves;
use super::state::{
    HostAdam, SegCheckpoint, SegCheckpointMeta, SegRunIdentity, SEG_CHECKPOINT_FORMAT,
};
use crate::data::sampling::{epoch_order, point_subset};
use crate::model::backend::Backend;
use crate::model::error::{Error, Result};
use crate::model::weights::{tensor_values, transpose};
use crate::segmenter::architecture::{CLASSES, GRAPH_CONVS, HEAD};
use crate::segmenter::graph::{check_point_count, PoolDraws, SampleGraph};
use crate::segmenter::inference::object_mask;
use crate::segmenter::network::{Gcn3d, SegInput};
use crate::segmenter::{save_segmenter, SegWeights};
use crate::train::checkpoint::{checkpoint_path, latest_checkpoint};
use crate::train::log::{log_epoch, Throughput};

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

    fn lr(&self) -> f64 {
        self.lr.unwrap_or(REFERENCE_LR * self.batch as f64 / REFERENCE_BATCH as f64)
    }
}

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

/// The points, labels and category of samples, as the network and the loss take them.
struct Batch {
    points: Vec<f32>,
    targets: Vec<usize>,
    categories: Vec<usize>,
}

/// A set with segmentation fields, and its stored point count.
fn open_set(dir: &Path, points: usize) -> Result<(DatasetReader, usize)> {
    let set = DatasetReader::open(dir)?;
    let q = set.sample(0)?.segmentation.map(|g| g.points.len()).ok_or_else(|| {
        Error::format(
            dir,
            "its samples have no segmentation fields: build it with `sarnet dataset build \
             --segmentation`",
        )
    })?;
    if points > q {
        return Err(Error::Invalid(format!(
            "--points {points}: {} stores {q} segmentation points per sample",
            dir.display()
        )));
    }
    Ok((set, q))
}

/// Samples `indices` of `set` with `points` of their `q` points (a subset fixed per sample
/// and `subset_epoch`).
fn batch_of(
    set: &DatasetReader,
    indices: &[usize],
    q: usize,
    points: usize,
    seed: u64,
    subset_epoch: u64,
) -> Result<Batch> {
    let mut b = Batch { points: Vec::new(), targets: Vec::new(), categories: Vec::new() };
    for &i in indices {
        let s = set.sample(i)?;
        let g = s.segmentation.ok_or_else(|| {
            let (shard, k) = set.locate(i);
            Error::Sample {
                shard: shard.into(),
                sample: k,
                message: "no segmentation fields".into(),
            }
        })?;
        let c = usize::from(s.category);
        let rows: Vec<usize> = if points == q {
            (0..q).collect()
        } else {
            point_subset(seed, subset_epoch, i, q, points, true)
        };
        for r in rows {
            b.points.extend(g.points[r]);
            b.targets.push(2 * c + usize::from(g.labels[r]));
        }
        b.categories.push(c);
    }
    Ok(b)
}

/// The pooling draw of batch `k` of epoch `epoch`.
fn draws(seed: u64, epoch: u64, k: usize, n: usize) -> PoolDraws {
    let key = seed
        ^ epoch.wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (k as u64).wrapping_mul(0xd1b5_4a32_d192_ed03);
    PoolDraws::seeded(n, key)
}

/// Graphs and device input of `b`'s samples `range`.
fn input(
    b: &Batch,
    range: std::ops::Range<usize>,
    n: usize,
    d: &PoolDraws,
    dev: &Device,
) -> SegInput {
    let graphs: Vec<SampleGraph> = range
        .clone()
        .map(|s| {
            let p: Vec<[f32; 3]> = b.points[s * n * 3..(s + 1) * n * 3]
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect();
            SampleGraph::new(&p, d)
        })
        .collect();
    SegInput::new(&graphs, &b.categories[range], [&d.first, &d.second], dev)
}

/// `Σ −log softmax(logits)[target]` of `[m, n, 12]` logits, one tensor element.
fn cross_entropy_sum(logits: Tensor<3>, targets: &[usize], dev: &Device) -> Tensor<1> {
    let [m, n, _] = logits.dims();
    let mut hot = vec![0.0f32; m * n * CLASSES];
    for (i, &t) in targets.iter().enumerate() {
        hot[i * CLASSES + t] = 1.0;
    }
    let hot = Tensor::<3>::from_data(TensorData::new(hot, [m, n, CLASSES]), dev);
    (log_softmax(logits, 2) * hot).sum().neg()
}

/// The gradients of every tensor of [`crate::segmenter::architecture::params`], host layout.
fn host_grads(model: &Gcn3d, grads: &burn::tensor::Gradients) -> Vec<Vec<f32>> {
    let g = |t: Tensor<2>| t.grad(grads).map(tensor_values);
    let g1 = |t: Tensor<1>| t.grad(grads).map(tensor_values);
    let shape = |n: usize| vec![0.0f32; n];
    let mut out = vec![g(model.surface.val()).unwrap_or_else(|| shape(3 * 128))];
    for (c, &(d_in, d_out)) in model.convs.iter().zip(&GRAPH_CONVS) {
        out.push(g(c.weights.val()).unwrap_or_else(|| shape(d_in * 2 * d_out)));
        out.push(g1(c.bias.val()).unwrap_or_else(|| shape(2 * d_out)));
        out.push(g(c.directions.val()).unwrap_or_else(|| shape(3 * d_out)));
    }
    for (l, &(_, d_in, d_out)) in model.head.iter().zip(&HEAD) {
        let w = g(l.weight.val()).unwrap_or_else(|| shape(d_in * d_out));
        out.push(transpose(&w, d_in, d_out));
        let b = l.bias.as_ref().and_then(|b| g1(b.val()));
        out.push(b.unwrap_or_else(|| shape(d_out)));
    }
    out
}

/// Validation loss, point accuracy and mean object IoU of `weights` on `set`.
fn validate(
    weights: &SegWeights,
    set: &DatasetReader,
    q: usize,
    opts: &SegTrainOptions,
) -> Result<(f64, f64, f64)> {
    let dev = opts.backend.device()?;
    let model = weights.to_model(&dev);
    let n = opts.points;
    let (mut loss, mut right, mut total, mut iou_sum) = (0.0f64, 0usize, 0usize, 0.0f64);
    let indices: Vec<usize> = (0..set.len()).collect();
    for (k, chunk) in indices.chunks(opts.micro_batch.max(1)).enumerate() {
        // Fixed subsets and draws (epoch u64::MAX), so epochs compare like for like.
        let b = batch_of(set, chunk, q, n, opts.seed, u64::MAX)?;
        let d = draws(opts.seed, u64::MAX, k, n);
        let logits = model.forward(&input(&b, 0..chunk.len(), n, &d, &dev));
        loss += f64::from(cross_entropy_sum(logits.clone(), &b.targets, &dev).into_scalar::<f32>());
        let values = tensor_values(logits);
        for (s, &c) in b.categories.iter().enumerate() {
            let object = object_mask(&values[s * n * CLASSES..(s + 1) * n * CLASSES], c);
            let (mut inter, mut union) = (0usize, 0usize);
            for (j, &pred) in object.iter().enumerate() {
                let truth = b.targets[s * n + j] % 2 == 1;
                right += usize::from(pred == truth);
                inter += usize::from(pred && truth);
                union += usize::from(pred || truth);
            }
            total += n;
            iou_sum += if union == 0 { 1.0 } else { inter as f64 / union as f64 };
        }
    }
    Ok((
        loss / total.max(1) as f64,
        right as f64 / total.max(1) as f64,
        iou_sum / set.len().max(1) as f64,
    ))
}

fn read_log(path: &Path, epochs: u64) -> Result<Vec<SegEpochRecord>> {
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
            let model = weights.to_model(&dev);
            let mut grads: Option<Vec<Vec<f32>>> = None;
            let scale = 1.0 / (indices.len() * n) as f64;
            for start in (0..indices.len()).step_by(opts.micro_batch) {
                let end = (start + opts.micro_batch).min(indices.len());
                let logits = model.forward(&input(&b, start..end, n, &d, &dev));
                let loss = cross_entropy_sum(logits, &b.targets[start * n..end * n], &dev)
                    .mul_scalar(scale);
                loss_sum += f64::from(loss.clone().into_scalar::<f32>()) * indices.len() as f64;
                let part = host_grads(&model, &loss.backward());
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
