//! `sarnet demo`: parses the options of the demo pipeline (`sarnet::demo`).

use clap::Args;
use sarnet_renderer::dataset::NoiseKind;
use sarnet_trainer::model::Backend;
use sarnet_trainer::train::Init;
use std::path::PathBuf;

#[derive(Args)]
pub struct DemoArgs {
    /// Output folder: train/ and val/ datasets, run/ (training), eval-untrained/,
    /// eval-trained/, overlays/, report.md, metrics.json.
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Training images to render (1 to 5 objects each; 1,400 give about 4,000 instances).
    /// Twice 700 images for 10 epochs cost as much as 700 for 20, and the more varied set
    /// leaves the model more accurate on unseen shapes and views (README, "Demo").
    #[arg(long, default_value_t = 1400)]
    train_images: u64,
    /// Validation images to render (unseen procedural instances).
    #[arg(long, default_value_t = 60)]
    val_images: u64,
    /// Training epochs.
    #[arg(long, default_value_t = 10)]
    epochs: u64,
    /// Points per sample in training and evaluation (the full recipe uses 1024).
    #[arg(long, default_value_t = 256)]
    points: usize,
    /// Samples per batch (the full recipe uses 32).
    #[arg(long, default_value_t = 16)]
    batch: usize,
    /// Initial learning rate (×0.75 every 4 epochs). The demo's 1e-3 is higher than the
    /// reference rule 1e-4 · batch / 8 so that a few thousand steps show learning.
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    /// Weight initialisation: torch (PyTorch's default, which leaves the per-point heads'
    /// plateau within the demo's budget), kaiming (He weights, zero head outputs) or
    /// reference (SAR-Net's N(0, 0.02)); see the README's Training section.
    #[arg(long, default_value = "torch")]
    init: Init,
    /// Backend: cpu, wgpu or cuda (GPU ones need the cargo features `wgpu` / `cuda`).
    #[arg(long, default_value = "cpu")]
    backend: Backend,
    /// Seed of datasets, initialisation, shuffling and RANSAC.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Validation images drawn in overlays/.
    #[arg(long, default_value_t = 4)]
    overlays: u64,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
    /// Training samples the reduced 3D-GCN segmenter sees (the first ones of the set).
    #[arg(long, default_value_t = 300)]
    segmenter_samples: usize,
    /// Segmenter epochs.
    #[arg(long, default_value_t = 2)]
    segmenter_epochs: u64,
    /// Points per sample for the segmenter (the reference uses 2048; at least 816).
    #[arg(long, default_value_t = 1024)]
    segmenter_points: usize,
    /// Depth-sensor model of both sets: none (clean renders), kinect or realsense (axial
    /// noise, stereo shadows, edge dropout and mixed pixels, missing pixels, quantisation;
    /// see the dataset config's `noise` section).
    #[arg(long, default_value = "none")]
    noise: NoiseKind,
}

pub fn run(a: DemoArgs) -> anyhow::Result<()> {
    sarnet::demo::run(&sarnet::demo::DemoOptions {
        out: a.out,
        train_images: a.train_images,
        val_images: a.val_images,
        epochs: a.epochs,
        points: a.points,
        batch: a.batch,
        lr: a.lr,
        init: a.init,
        backend: a.backend,
        seed: a.seed,
        overlays: a.overlays,
        quiet: a.quiet,
        segmenter_samples: a.segmenter_samples,
        segmenter_epochs: a.segmenter_epochs,
        segmenter_points: a.segmenter_points,
        noise: a.noise,
    })
}
