//! `sarnet eval`: predicts every instance of a validation set and scores it.

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use sarnet_trainer::data;
use sarnet_trainer::eval::{evaluate_set, write_evaluation, EvalSetOptions};
use sarnet_trainer::metrics::IouMode;
use sarnet_trainer::model::{load_model, Backend, HostWeights};
use std::path::PathBuf;

#[derive(Args)]
pub struct EvalArgs {
    /// Model file (from `sarnet train` or `sarnet import-torch`).
    #[arg(long, required_unless_present = "untrained", conflicts_with = "untrained")]
    model: Option<PathBuf>,
    /// Evaluate the untrained network instead (reference initialisation with this seed):
    /// the baseline a trained model must beat.
    #[arg(long, value_name = "SEED")]
    untrained: Option<u64>,
    /// Dataset folder to evaluate (from `sarnet dataset build`; its ground truth is used).
    #[arg(long)]
    data: PathBuf,
    /// Output folder: results.json (NOCS format, for `sarnet metrics`), instances.jsonl,
    /// errors.json, metrics.json and the AP plots.
    #[arg(long)]
    out: PathBuf,
    /// Points per instance fed to the network (a fixed random subset of the stored
    /// ones; 0 = all stored, as the reference test does with 2048).
    #[arg(long, default_value_t = 1024)]
    points: usize,
    /// Evaluate only the first N instances.
    #[arg(long)]
    limit: Option<usize>,
    /// Seed of point subsets and RANSAC (same seed, same results).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Instances per network call.
    #[arg(long, default_value_t = 16)]
    batch: usize,
    /// Score with the original NOCS 3D IoU instead of SAR-Net's fixed one.
    #[arg(long)]
    nocs_iou: bool,
    /// Backend: cpu, wgpu or cuda (GPU ones need the cargo features `wgpu` / `cuda`).
    #[arg(long, default_value = "cpu")]
    backend: String,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let device = a.backend.parse::<Backend>()?.device()?;
    let weights = match (&a.model, a.untrained) {
        (Some(path), _) => load_model(path)?,
        (None, Some(seed)) => HostWeights::reference_init(seed),
        (None, None) => unreachable!("clap requires --model or --untrained"),
    };
    let model = weights.to_model(&device);
    let set = data::open(&a.data)?;
    let opts = EvalSetOptions { points: a.points, seed: a.seed, limit: a.limit, batch: a.batch };
    let bar = if a.quiet { ProgressBar::hidden() } else { ProgressBar::new(0) };
    bar.set_style(
        ProgressStyle::with_template("eval {bar:40} {pos}/{len} instances {per_sec} eta {eta}")
            .expect("valid template"),
    );
    let evaluation = evaluate_set(&model, &set, &opts, |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })
    .with_context(|| format!("evaluating {}", a.data.display()))?;
    bar.finish_and_clear();
    let mode = if a.nocs_iou { IouMode::NocsBug } else { IouMode::Fixed };
    let (metrics, errors) = write_evaluation(&a.out, &evaluation, mode)?;
    println!("{}", metrics.table());
    println!("{}", errors.table());
    eprintln!(
        "wrote results.json, instances.jsonl, errors.json, metrics.json and plots to {}",
        a.out.display()
    );
    Ok(())
}
