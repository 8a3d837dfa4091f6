//! `sarnet eval` with the purification stages (`--segmenter`, `--outlier-filter`) or the
//! simulated detector masks of a `--segmentation` set (`--masks simulated`): each instance's
//! cloud goes through [`super::purify`] as in `predict`, and SAR-Net gets every point that
//! is left (a variable count, as the reference).
//!
//! The cloud is the stored sample's (the true mask; `--masks true`), the stored
//! detector-mask points (`--masks simulated`) or those of them labelled as the object
//! (`--masks simulated-object`, a perfect segmenter), back in GL metres. An instance left with
//! fewer than 32 points gets the reference's failure treatment, a prediction that can never
//! match (identity rotation at the camera centre, zero size), and is counted.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::instance::InstanceResult;
use super::observation::BackProjected;
use super::predict::estimate_one;
use super::purify::{purify, Purifier, PurifyError};
use super::set::{image_records, EvalSetOptions, SetEvaluation};
use crate::data::{self, DatasetReader};
use crate::model::error::{Error, Result};
use crate::model::{predict, HostInput, SarNet};
use crate::pose::{PoseEstimate, RotationSource};

/// Which mask's points an evaluation starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MaskSource {
    /// The rendered (true) mask: the stored sample points.
    #[default]
    True,
    /// The simulated detector mask of a `--segmentation` set.
    Simulated,
    /// The simulated detector mask's points that its stored labels call the object: what a
    /// perfect segmenter would keep. The upper bound of any purification, which tells the
    /// pixels a detector mask loses apart from the points a segmenter gets wrong.
    SimulatedObject,
}

impl MaskSource {
    /// Whether the clouds come from the simulated detector masks.
    pub fn is_simulated(self) -> bool {
        matches!(self, MaskSource::Simulated | MaskSource::SimulatedObject)
    }
}

impl std::str::FromStr for MaskSource {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "true" => Ok(MaskSource::True),
            "simulated" => Ok(MaskSource::Simulated),
            "simulated-object" => Ok(MaskSource::SimulatedObject),
            _ => Err(format!(
                "unknown mask source '{s}' (expected true, simulated or simulated-object)"
            )),
        }
    }
}

/// What a purified evaluation did besides the predictions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct PurificationCounts {
    /// Instances evaluated.
    pub instances: usize,
    /// Instances left with fewer than 32 points (scored as misses).
    pub too_few_points: usize,
    /// Mean points reaching SAR-Net over the other instances.
    pub mean_points: usize,
}

fn gl(p: &[f32; 3], c: &[f32; 3], s: f32) -> Vector3<f64> {
    Vector3::from_fn(|a, _| f64::from(c[a]) + f64::from(p[a]) * f64::from(s))
}

/// Evaluates samples `0..limit` of `set` through `purifier` from the `masks` clouds.
pub fn evaluate_set_purified(
    model: &SarNet,
    set: &DatasetReader,
    opts: &EvalSetOptions,
    masks: MaskSource,
    purifier: &Purifier<'_>,
    mut progress: impl FnMut(usize, usize),
) -> Result<(SetEvaluation, PurificationCounts)> {
    let total = opts.limit.map_or(set.len(), |l| l.min(set.len()));
    let mut instances = Vec::with_capacity(total);
    let mut counts = PurificationCounts { instances: total, ..Default::default() };
    let mut points_sum = 0usize;
    for index in 0..total {
        let (sample, category, template) = data::read(set, index)?;
        let (shard, in_shard) = set.locate(index);
        let bad = |message: String| Error::Sample {
            shard: shard.to_path_buf(),
            sample: in_shard,
            message,
        };
        let cloud_gl: Vec<Vector3<f64>> = match masks {
            MaskSource::True => {
                sample.points.iter().map(|p| gl(p, &sample.centroid, sample.radius)).collect()
            }
            MaskSource::Simulated | MaskSource::SimulatedObject => {
                let g = sample.segmentation.as_ref().ok_or_else(|| {
                    bad("no segmentation fields: --masks simulated needs a set built with --segmentation".into())
                })?;
                let keep_all = masks == MaskSource::Simulated;
                g.points
                    .iter()
                    .zip(&g.labels)
                    .filter(|(_, &label)| keep_all || label == 1)
                    .map(|(p, _)| gl(p, &g.centroid, g.radius))
                    .collect()
            }
        };
        let n_in = cloud_gl.len();
        let bp =
            BackProjected { cloud_gl, valid_pixels: n_in, bbox: (0, 0, 0, 0), window: (0, 0, 0) };
        // The segmenter's pooling draw is seeded per instance.
        let stage_seed = opts.seed ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let seeded = Purifier {
            segmenter: purifier.segmenter.map(|(net, _)| (net, stage_seed)),
            gap_cut: purifier.gap_cut,
            outlier_filter: purifier.outlier_filter,
        };
        let estimate = match purify(bp, category.index(), &seeded) {
            Ok((cloud, _)) => {
                let n = cloud.points.len();
                points_sum += n;
                let input = HostInput {
                    batch: 1,
                    points_per_sample: n,
                    points: cloud
                        .points
                        .iter()
                        .flat_map(|p| [p.x as f32, p.y as f32, p.z as f32])
                        .collect(),
                    template: template.iter().flatten().copied().collect(),
                    categories: vec![category.index()],
                };
                let out = predict(model, &input);
                let mut rng = ChaCha8Rng::seed_from_u64(
                    opts.seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
                );
                estimate_one(&input, &out, &cloud.obs, &cloud.seg, &mut rng)
                    .ok_or_else(|| bad("the network output is not finite".into()))?
            }
            Err(PurifyError::TooFewPoints(_)) => {
                counts.too_few_points += 1;
                PoseEstimate {
                    rotation_cv: nalgebra::Matrix3::identity(),
                    translation_cv: Vector3::zeros(),
                    size_m: Vector3::zeros(),
                    rotation_source: RotationSource::IdentityFallback,
                }
            }
            Err(e) => return Err(bad(e.to_string())),
        };
        instances.push(InstanceResult::new(index, category, &sample, &estimate));
        progress(index + 1, total);
    }
    counts.mean_points = points_sum / (total - counts.too_few_points).max(1);
    Ok((SetEvaluation { records: image_records(&instances), instances }, counts))
}
