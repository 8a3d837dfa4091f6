//! `sarnet eval`: predicts every instance of a validation set and scores it.

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use sarnet_trainer::data;
use sarnet_trainer::eval::{
    evaluate_set, evaluate_set_purified, write_evaluation, EvalSetOptions, MaskSource, Purifier,
};
use sarnet_trainer::metrics::IouMode;
use sarnet_trainer::model::{load_model, Backend, HostWeights};
use sarnet_trainer::segmenter::load_segmenter;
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
    backend: Backend,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Which mask's points each instance starts from: `true` (the rendered mask, the stored
    /// sample), `simulated` (the simulated detector mask of a set built with
    /// `--segmentation`) or `simulated-object` (the detector mask's points that the stored
    /// labels call the object: a perfect segmenter, the bound any purification can reach).
    #[arg(long, default_value = "true")]
    masks: MaskSource,
    /// 3D-GCN segmenter file: keep the points it labels as the object before SAR-Net, as the
    /// paper's pipeline does (then every remaining point goes to SAR-Net; --points is unused).
    #[arg(long)]
    segmenter: Option<PathBuf>,
    /// Run the statistical outlier filter (open3d's rule) after segmentation; off by default
    /// so that rendered-data results stay as they are.
    #[arg(long)]
    outlier_filter: bool,
    /// With --segmenter, skip the gap cut: by default the points the segmenter keeps beyond
    /// the first empty shell around the cloud (a shell half as wide as the points' median
    /// distance from their median) are dropped, as stray far points wreck the normalisation.
    /// The paper's pipeline has no such stage; with this flag it runs as the paper has it.
    #[arg(long)]
    no_gap_cut: bool,
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let device = a.backend.device()?;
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
    let tick = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let staged = a.masks.is_simulated() || a.segmenter.is_some() || a.outlier_filter;
    let evaluation = if staged {
        let segmenter = match &a.segmenter {
            Some(path) => {
                let file = load_segmenter(path)?;
                for c in set.manifest().category_counts.iter().filter(|(_, &n)| n > 0) {
                    file.check_category(*c.0, path)?;
                }
                Some(file.weights.to_model(&device))
            }
            None => None,
        };
        let purifier = Purifier {
            segmenter: segmenter.as_ref().map(|net| (net, a.seed)),
            gap_cut: !a.no_gap_cut,
            outlier_filter: a.outlier_filter,
        };
        let (evaluation, counts) =
            evaluate_set_purified(&model, &set, &opts, a.masks, &purifier, tick)
                .with_context(|| format!("evaluating {}", a.data.display()))?;
        eprintln!("purification: {}", serde_json::to_string(&counts)?);
        evaluation
    } else {
        evaluate_set(&model, &set, &opts, tick)
            .with_context(|| format!("evaluating {}", a.data.display()))?
    };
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
