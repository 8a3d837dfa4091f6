//! `sarnet segment-forward` and `sarnet train-segmenter`: the 3D-GCN segmenter.

use std::path::PathBuf;

use clap::Args;
use sarnet_trainer::model::Backend;
use sarnet_trainer::segmenter;

#[derive(Args)]
pub struct SegmentForwardArgs {
    /// Segmenter file (from `sarnet import-torch` of a reference 3D-GCN checkpoint).
    #[arg(long)]
    model: PathBuf,
    /// safetensors with `points` f32 [B, N, 3] (normalised: minus the centroid, divided by the
    /// max radius; N ≥ 816), `category` int [B] (0..5, bottle … mug), and optionally
    /// `pool_index_1` int [N/4] and `pool_index_2` int [N/16], the rows each pooling keeps,
    /// shared by the batch (absent: a draw seeded by --seed).
    #[arg(long)]
    input: PathBuf,
    /// safetensors to write: `logits` f32 [B, N, 12] (labels 2c = not the object, 2c + 1 = the
    /// object of category c).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the pooling draw when the input gives no pool indices.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Compute backend of the network (cpu, or wgpu / cuda where built in).
    #[arg(long, default_value = "cpu")]
    backend: Backend,
}

pub fn forward(a: SegmentForwardArgs) -> anyhow::Result<()> {
    let device = a.backend.device()?;
    let summary = segmenter::segment_forward_file(&a.model, &a.input, &a.out, &device, a.seed)?;
    super::print_json(&summary)
}

#[derive(Args)]
pub struct TrainSegmenterArgs {
    /// Training set built with `sarnet dataset build --segmentation`.
    #[arg(long)]
    data: PathBuf,
    /// Validation set (also with --segmentation): val_loss, val_accuracy (per point) and
    /// val_object_iou (mean per instance) in each epoch's log.jsonl line.
    #[arg(long)]
    val: Option<PathBuf>,
    /// Run folder: log.jsonl, curves.png, checkpoints/, model.safetensors (a segmenter file).
    #[arg(long)]
    out: PathBuf,
    /// Epochs (the reference trains 50).
    #[arg(long, default_value_t = 50)]
    epochs: u64,
    /// Samples per optimiser step (the reference uses 48).
    #[arg(long, default_value_t = 48)]
    batch: usize,
    /// Samples per forward/backward pass; gradients are accumulated over the batch (the
    /// activations at 2,048 points are about 150 MB a sample).
    #[arg(long, default_value_t = 4)]
    micro_batch: usize,
    /// Points per sample: all stored `seg_points` (2,048 by default), or a seeded subset
    /// (at least 816).
    #[arg(long, default_value_t = 2048)]
    points: usize,
    /// Learning rate; default 1.2e-3 · batch / 48, the reference's rate scaled to the batch.
    #[arg(long)]
    lr: Option<f64>,
    /// Seed of the initialisation, the epoch orders, point subsets and pooling draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Compute backend (cpu, or wgpu / cuda where built in).
    #[arg(long, default_value = "cpu")]
    backend: Backend,
    /// Write a checkpoint every this many epochs (and after the last).
    #[arg(long, default_value_t = 1)]
    checkpoint_every: u64,
    /// Continue the run in --out from its latest checkpoint, bit for bit as if uninterrupted.
    #[arg(long)]
    resume: bool,
}

pub fn train(a: TrainSegmenterArgs) -> anyhow::Result<()> {
    use segmenter::train::{train_segmenter, SegTrainOptions};
    let opts = SegTrainOptions {
        val: a.val,
        epochs: a.epochs,
        batch: a.batch,
        micro_batch: a.micro_batch,
        points: a.points,
        lr: a.lr,
        seed: a.seed,
        backend: a.backend,
        checkpoint_every: a.checkpoint_every,
        resume: a.resume,
        ..SegTrainOptions::new(a.data, a.out)
    };
    let log = train_segmenter(&opts, |r| {
        eprintln!("{}", serde_json::to_string(r).expect("records serialise"));
    })?;
    super::print_json(&log.last())
}
