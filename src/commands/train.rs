//! `sarnet train`, `sarnet import-torch` and `sarnet forward`: the SAR-Net
//! network of the trainer crate.

use clap::Args;
use sarnet_trainer::model::{self, Backend};
use sarnet_trainer::train::{self, TrainOptions};
use std::path::PathBuf;

#[derive(Args)]
pub struct TrainArgs {
    /// Training set: a folder written by `sarnet dataset build` (manifest.json, shards, templates).
    #[arg(long)]
    data: PathBuf,
    /// Validation set (same format); its losses are logged every epoch.
    #[arg(long)]
    val: Option<PathBuf>,
    /// Run folder (created): log.jsonl, checkpoints/, model.safetensors.
    #[arg(long)]
    out: PathBuf,
    /// Epochs to train.
    #[arg(long, default_value_t = 100)]
    epochs: u64,
    /// Samples per batch (1 to 4096).
    #[arg(long, default_value_t = 32)]
    batch: usize,
    /// Initial learning rate (default 1e-4 · batch / 8, as the reference);
    /// multiplied by 0.75 every --lr-step-epochs epochs.
    #[arg(long)]
    lr: Option<f64>,
    /// Epochs between the ×0.75 learning-rate decays (4, as the reference).
    #[arg(long, default_value_t = 4)]
    lr_step_epochs: u64,
    /// Points drawn per sample from the stored 2048 (fixed per sample, as the reference does).
    #[arg(long, default_value_t = 1024)]
    points: usize,
    /// Redraw the points of every sample each epoch instead.
    #[arg(long)]
    resample: bool,
    #[command(flatten)]
    compute: super::devices::DeviceArgs,
    /// Continue from the last checkpoint of --out (reproduces the uninterrupted run).
    #[arg(long)]
    resume: bool,
    /// Seed of initialisation, shuffling and point draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Weight initialisation of a fresh run: reference (SAR-Net's N(0, 0.02)
    /// weights), torch (PyTorch's default Conv1d/Linear init, U(±1/√fan_in)
    /// weights and biases) or kaiming (He N(0, 2/fan_in) weights, zero weights
    /// in each head's output layer; the per-point heads learn from the first steps).
    #[arg(long, default_value = "reference")]
    init: String,
    /// Write a checkpoint every this many epochs.
    #[arg(long, default_value_t = 2)]
    checkpoint_every: u64,
    /// Threads preparing batches (1 to 256).
    #[arg(long, default_value_t = 2)]
    workers: usize,
}

pub fn train(a: TrainArgs) -> anyhow::Result<()> {
    let opts = TrainOptions {
        epochs: a.epochs,
        batch: a.batch,
        lr: a.lr,
        lr_step_epochs: a.lr_step_epochs,
        points: a.points,
        resample: a.resample,
        backend: a.compute.backend,
        devices: a.compute.devices.unwrap_or_default(),
        micro_batch: a.compute.micro_batch,
        resume: a.resume,
        seed: a.seed,
        init: a.init.parse::<train::Init>()?,
        checkpoint_every: a.checkpoint_every,
        workers: a.workers,
        ..TrainOptions::new(a.data, a.val, a.out)
    };
    let summary = train::train(&opts, |e| {
        let mut val = e.val.as_ref().map_or(String::new(), |v| format!(", val {:.4}", v.total));
        if let Some(p) = &e.val_pose {
            val += &format!(
                " ({:.1}°, {:.2} cm median)",
                p.rotation_deg_median, p.translation_cm_median
            );
        }
        eprintln!(
            "epoch {}: loss {:.4} (sa {:.4} sc {:.4} oc {:.4} os {:.4}){val}, lr {:.2e}, {:.1} samples/s",
            e.epoch, e.train.total, e.train.sa, e.train.sc, e.train.oc, e.train.os, e.lr, e.throughput.samples_per_second
        );
    })?;
    super::print_json(&summary)
}

#[derive(Args)]
pub struct ImportArgs {
    /// Reference PyTorch checkpoint (torch.save zip): a dict with the state dict under `net`, or a bare state dict.
    #[arg(long)]
    checkpoint: PathBuf,
    /// File to write (safetensors): a model file for a SAR-Net checkpoint, a segmenter file
    /// for a 3D-GCN one; the printed report says which (`network`).
    #[arg(long)]
    out: PathBuf,
}

pub fn import_torch(a: ImportArgs) -> anyhow::Result<()> {
    let report = sarnet_trainer::torch_import::import_torch(&a.checkpoint, &a.out)?;
    super::print_json(&report)
}

#[derive(Args)]
pub struct ForwardArgs {
    /// Model file (from `sarnet train` or `sarnet import-torch`).
    #[arg(long)]
    model: PathBuf,
    /// safetensors with `points` [B, N, 3] (N ≥ 32), `template` [B, 36, 3], `category` [B].
    #[arg(long)]
    input: PathBuf,
    /// safetensors to write: `pred_sa` [B, 36, 3], `pred_sc` [B, N, 3], `pred_oc` [B, 2N, 3], `pred_os` [B, 3].
    #[arg(long)]
    out: PathBuf,
    /// Backend: cpu, wgpu or cuda.
    #[arg(long, default_value = "cpu")]
    backend: Backend,
}

pub fn forward(a: ForwardArgs) -> anyhow::Result<()> {
    let device = a.backend.device()?;
    let summary = model::forward_file(&a.model, &a.input, &a.out, &device)?;
    super::print_json(&summary)
}
