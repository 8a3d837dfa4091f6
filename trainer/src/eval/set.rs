//! `sarnet eval`: predicts every instance of a dataset folder and pairs each prediction with
//! its ground truth, as NOCS-style per-image records and per-instance errors.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::instance::InstanceResult;
use crate::data::sampling::point_subset;
use crate::data::{self, DatasetReader};
use crate::metrics::ImageRecord;
use crate::model::architecture::MIN_POINTS;
use crate::model::error::{Error, Result};
use crate::model::{predict, HostInput, SarNet};
use crate::pose::{estimate_pose, InstanceOutputs};
use sarnet_renderer::normalisation::Normalisation;

/// Options of a dataset evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalSetOptions {
    /// Points per instance fed to the network (a fixed random subset of the stored ones);
    /// `0` or more than stored = all stored points.
    pub points: usize,
    /// Seed of the point subsets and of RANSAC (results repeat for a seed).
    pub seed: u64,
    /// Evaluate only the first this many samples.
    pub limit: Option<usize>,
    /// Samples per network call.
    pub batch: usize,
}

impl Default for EvalSetOptions {
    fn default() -> Self {
        EvalSetOptions { points: 1024, seed: 0, limit: None, batch: 16 }
    }
}

/// Everything an evaluation produced.
#[derive(Debug, Clone)]
pub struct SetEvaluation {
    /// One record per image, in image order: the input of [`crate::metrics::evaluate`].
    pub records: Vec<ImageRecord>,
    /// One entry per instance, in sample order.
    pub instances: Vec<InstanceResult>,
}

/// Predicts samples `0..limit` of `set` with `model` (test mode) and recovers their poses.
/// `progress(done, total)` is called after each batch.
pub fn evaluate_set(
    model: &SarNet,
    set: &DatasetReader,
    opts: &EvalSetOptions,
    mut progress: impl FnMut(usize, usize),
) -> Result<SetEvaluation> {
    let total = opts.limit.map_or(set.len(), |l| l.min(set.len()));
    if total == 0 {
        return Err(Error::Invalid(format!("{}: no samples to evaluate", set.dir().display())));
    }
    if opts.points != 0 && opts.points < MIN_POINTS {
        return Err(Error::Invalid(format!(
            "--points {} is too few: give 0 (every stored point) or at least {MIN_POINTS}",
            opts.points
        )));
    }
    let stored = set.stored_points();
    let n = if opts.points == 0 || opts.points >= stored { stored } else { opts.points };
    let batch = opts.batch.max(1);
    let mut instances = Vec::with_capacity(total);
    let mut start = 0;
    while start < total {
        let end = (start + batch).min(total);
        let mut input = HostInput {
            batch: end - start,
            points_per_sample: n,
            points: Vec::with_capacity((end - start) * n * 3),
            template: Vec::with_capacity((end - start) * 36 * 3),
            categories: Vec::with_capacity(end - start),
        };
        let mut truths = Vec::with_capacity(end - start);
        for index in start..end {
            let (sample, category, template) = data::read(set, index)?;
            if n == stored {
                input.points.extend(sample.points.iter().flatten());
            } else {
                for i in point_subset(opts.seed, 0, index, stored, n, false) {
                    input.points.extend_from_slice(&sample.points[i]);
                }
            }
            input.template.extend(template.iter().flatten());
            input.categories.push(category.index());
            truths.push((category, sample));
        }
        let out = predict(model, &input);
        for (j, (category, truth)) in truths.into_iter().enumerate() {
            let index = start + j;
            let template = points3(&input.template[j * 108..(j + 1) * 108]);
            let sa = points3(&out.sa[j * 108..(j + 1) * 108]);
            let votes = points3(&out.oc[j * 2 * n * 3..(j + 1) * 2 * n * 3]);
            let size = Vector3::new(
                out.os[j * 3] as f64,
                out.os[j * 3 + 1] as f64,
                out.os[j * 3 + 2] as f64,
            );
            let obs = Normalisation {
                centre: Vector3::from(truth.centroid.map(f64::from)),
                scale: truth.radius as f64,
            };
            let mut rng = ChaCha8Rng::seed_from_u64(
                opts.seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            let outputs = InstanceOutputs { template: &template, sa: &sa, votes: &votes, size };
            let (shard, in_shard) = set.locate(index);
            let estimate = estimate_pose(&outputs, &obs, &Normalisation::IDENTITY, &mut rng)
                .ok_or_else(|| Error::Sample {
                    shard: shard.to_path_buf(),
                    sample: in_shard,
                    message: "the network output is not finite".into(),
                })?;
            instances.push(InstanceResult::new(index, category, &truth, &estimate));
        }
        progress(end, total);
        start = end;
    }
    Ok(SetEvaluation { records: image_records(&instances), instances })
}

fn points3(values: &[f32]) -> Vec<Vector3<f64>> {
    values.chunks_exact(3).map(|p| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect()
}

/// Groups instances by image into NOCS-style records (score 1 for every prediction: the
/// instances come from ground-truth masks).
pub fn image_records(instances: &[InstanceResult]) -> Vec<ImageRecord> {
    let mut by_image: BTreeMap<u32, Vec<&InstanceResult>> = BTreeMap::new();
    for inst in instances {
        by_image.entry(inst.image_index).or_default().push(inst);
    }
    by_image
        .into_values()
        .map(|list| ImageRecord {
            gt_class_ids: list.iter().map(|i| i.class().nocs_class_id()).collect(),
            gt_rts: list.iter().map(|i| i.gt_rt_scaled()).collect(),
            gt_scales: list.iter().map(|i| i.gt_extents).collect(),
            gt_handle_visibility: list.iter().map(|i| i.handle_visible).collect(),
            pred_class_ids: list.iter().map(|i| i.class().nocs_class_id()).collect(),
            pred_rts: list.iter().map(|i| i.pred_pose_cv).collect(),
            pred_scales: list.iter().map(|i| i.pred_size_m).collect(),
            pred_scores: list.iter().map(|_| 1.0).collect(),
        })
        .collect()
}
