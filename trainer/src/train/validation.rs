//! What training measures on a validation set after each epoch: the mean
//! losses over every sample, and the pose errors of the first instances as
//! `sarnet eval` computes them.

use std::sync::Arc;

use burn::module::Module;
use burn::tensor::Device;

use super::loader::{BatchSpec, BatchStream};
use super::log::{LossRecord, ValPose, VAL_POSE_LIMIT};
use super::options::TrainOptions;
use crate::data::DatasetReader;
use crate::eval::summary::error_stats;
use crate::eval::{evaluate_set, EvalSetOptions};
use crate::model::error::{Error, Result};
use crate::model::loss::losses;
use crate::model::network::{CoarseShape, SarNet};
use crate::model::weights::HostWeights;

/// Pose errors of the current weights on the first [`VAL_POSE_LIMIT`] validation instances,
/// in test mode on the inference device (as `sarnet eval` computes them).
pub(super) fn val_pose_errors(
    model: &SarNet,
    set: &DatasetReader,
    opts: &TrainOptions,
) -> Result<ValPose> {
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

/// Mean losses of `model` over every sample of `set` (teacher forcing, fixed point subsets of
/// `points` points seeded by `seed`, no gradients), in batches of `batch` on `device`.
pub fn dataset_losses(
    model: &SarNet,
    set: &Arc<DatasetReader>,
    points: usize,
    batch: usize,
    seed: u64,
    workers: usize,
    device: &Device,
) -> Result<LossRecord> {
    check_points(set, points)?;
    let plain = model.valid();
    let device = device.clone().inner();
    let spec = BatchSpec { points, seed, epoch: 0, resample: false };
    let mut sums = [0.0f64; 5];
    let mut samples = 0usize;
    for host in
        BatchStream::start(Arc::clone(set), (0..set.len()).collect(), batch.max(1), spec, workers)
    {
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
    Ok(LossRecord::from_array(sums.map(|s| s / samples.max(1) as f64)))
}

pub(super) fn check_points(set: &DatasetReader, points: usize) -> Result<()> {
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
