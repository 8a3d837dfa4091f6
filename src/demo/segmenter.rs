//! The demo's segmenter stage: a reduced 3D-GCN trained on the training set's simulated
//! detector masks, and the trained SAR-Net scored on the validation set's detector masks
//! with and without it, beside the true-mask figures.

use anyhow::Context;
use sarnet_trainer::data::DatasetReader;
use sarnet_trainer::eval::{
    evaluate_set_purified, write_evaluation, ErrorSummary, EvalSetOptions, MaskSource,
    PurificationCounts, Purifier,
};
use sarnet_trainer::metrics::{EvalResult, IouMode};
use sarnet_trainer::model::HostWeights;
use sarnet_trainer::segmenter::load_segmenter;
use sarnet_trainer::segmenter::train::{train_segmenter, SegEpochRecord, SegTrainOptions};
use sarnet_trainer::train::checkpoint::latest_checkpoint;
use std::path::Path;

use super::DemoOptions;

/// One scored way of feeding SAR-Net.
pub(crate) struct MaskScore {
    pub(crate) metrics: EvalResult,
    pub(crate) errors: ErrorSummary,
    pub(crate) counts: PurificationCounts,
}

/// The demo segmenter's learning rate: the reference's 1.2e-3 without its scaling to the
/// batch (8 here, 48 there), so that the few hundred steps show learning, as the SAR-Net part
/// of the demo also uses a higher rate than the reference rule.
pub(crate) const DEMO_SEGMENTER_LR: f64 = 1.2e-3;

/// Trains (or resumes) the demo's segmenter into `OUT/segmenter/`; returns its log.
pub(crate) fn train(
    a: &DemoOptions,
    train_dir: &Path,
    val_dir: &Path,
) -> anyhow::Result<Vec<SegEpochRecord>> {
    let run = a.out.join("segmenter");
    let mut opts = SegTrainOptions::new(train_dir.to_path_buf(), run.clone());
    opts.val = Some(val_dir.to_path_buf());
    opts.epochs = a.segmenter_epochs;
    opts.points = a.segmenter_points;
    opts.batch = 8;
    opts.micro_batch = 4;
    opts.lr = Some(DEMO_SEGMENTER_LR);
    opts.max_samples = Some(a.segmenter_samples);
    opts.seed = a.seed;
    opts.backend = a.backend;
    opts.resume = latest_checkpoint(&run)?.is_some();
    train_segmenter(&opts, |r| {
        eprintln!(
            "  segmenter epoch {}: loss {:.4}{}, {:.1} samples/s",
            r.epoch,
            r.train_loss,
            r.val_object_iou.map_or(String::new(), |v| format!(", val object IoU {v:.3}")),
            r.throughput.samples_per_second
        );
    })
    .with_context(|| format!("training the segmenter in {}", run.display()))
}

/// The trained SAR-Net on the validation set's simulated detector masks, without
/// (`segmenter` false) or with the demo's segmenter, written to `OUT/{dir}`.
pub(crate) fn score(
    a: &DemoOptions,
    weights: &HostWeights,
    val: &DatasetReader,
    dir: &str,
    segmenter: bool,
) -> anyhow::Result<MaskScore> {
    let device = a.backend.device()?;
    let model = weights.to_model(&device);
    let seg = if segmenter {
        Some(load_segmenter(&a.out.join("segmenter/model.safetensors"))?.weights.to_model(&device))
    } else {
        None
    };
    // With a sensor model the training clouds passed the outlier filter (dataset::extract),
    // so the detector masks' clouds pass it too, as `predict` filters real ones.
    let outlier_filter = a.noise != sarnet_renderer::dataset::NoiseKind::None;
    let purifier =
        Purifier { segmenter: seg.as_ref().map(|n| (n, a.seed)), gap_cut: true, outlier_filter };
    let opts = EvalSetOptions { points: 0, seed: a.seed, limit: None, batch: 1 };
    let (evaluation, counts) =
        evaluate_set_purified(&model, val, &opts, MaskSource::Simulated, &purifier, |_, _| {})?;
    let (metrics, errors) = write_evaluation(&a.out.join(dir), &evaluation, IouMode::Fixed)?;
    Ok(MaskScore { metrics, errors, counts })
}
