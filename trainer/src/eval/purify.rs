//! The stages between back-projection and SAR-Net (spec §4 steps 4–7): the first
//! normalisation, the 3D-GCN segmenter keeping the points it labels "the object", the gap cut
//! on its output, the statistical outlier filter, and the second normalisation on what is
//! left.

use nalgebra::Vector3;
use serde::Serialize;

use sarnet_renderer::normalisation::Normalisation;

use super::gap_cut::{gap_cut_inliers, GAP_RATIO};
use super::observation::{BackProjected, ObservedCloud, MIN_PIXELS};
use super::outlier_filter::{statistical_inliers, OUTLIER_NEIGHBOURS, OUTLIER_STD_RATIO};
use crate::segmenter::graph::check_point_count;
use crate::segmenter::{logits, object_mask, Gcn3d, PoolDraws};

/// Which purification stages run.
#[derive(Debug, Clone, Copy)]
pub struct Purifier<'a> {
    /// The segmenter, if any, and the seed of its pooling draw.
    pub segmenter: Option<(&'a Gcn3d, u64)>,
    /// Whether the gap cut runs on the segmenter's output (without a segmenter it never does).
    pub gap_cut: bool,
    /// Whether the statistical outlier filter runs (on the segmenter's output, if any).
    pub outlier_filter: bool,
}

impl Purifier<'_> {
    /// No stage: the mask's points go to SAR-Net as they are.
    pub const NONE: Purifier<'static> =
        Purifier { segmenter: None, gap_cut: false, outlier_filter: false };
}

/// Points left after each stage (`pose.json`'s `points_kept`); `null` for a stage that did not
/// run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PointsKept {
    /// Back-projected from the mask (after resampling).
    pub mask: usize,
    /// Labelled "the object" by the segmenter.
    pub segmenter: Option<usize>,
    /// Kept by the gap cut.
    pub gap_cut: Option<usize>,
    /// Kept by the outlier filter.
    pub outlier_filter: Option<usize>,
}

impl PointsKept {
    /// Points that reach SAR-Net.
    pub fn last(&self) -> usize {
        self.outlier_filter.or(self.gap_cut).or(self.segmenter).unwrap_or(self.mask)
    }
}

/// Why purification left no usable cloud.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PurifyError {
    /// Fewer than [`MIN_PIXELS`] points survived.
    #[error(
        "{} points remain after purification, at least {MIN_PIXELS} are needed (mask: {}, \
         segmenter: {}, gap cut: {}, outlier filter: {})",
        .0.last(), .0.mask, stage(.0.segmenter), stage(.0.gap_cut), stage(.0.outlier_filter)
    )]
    TooFewPoints(PointsKept),
    /// The segmenter cannot run on this many points.
    #[error("--segmenter: {0} (raise --points)")]
    SegmenterInput(String),
}

fn stage(n: Option<usize>) -> String {
    n.map_or_else(|| "off".to_string(), |n| n.to_string())
}

/// Runs the stages of `purifier` for an instance of category `category` (0..6).
pub fn purify(
    bp: BackProjected,
    category: usize,
    purifier: &Purifier<'_>,
) -> Result<(ObservedCloud, PointsKept), PurifyError> {
    let BackProjected { cloud_gl, valid_pixels, bbox, window } = bp;
    let mut kept =
        PointsKept { mask: cloud_gl.len(), segmenter: None, gap_cut: None, outlier_filter: None };
    let too_few = |kept: PointsKept| PurifyError::TooFewPoints(kept);
    let seg = Normalisation::fit(&cloud_gl).ok_or(too_few(kept))?;
    let mut cloud = seg.normalise_all(&cloud_gl);
    if let Some((net, seed)) = purifier.segmenter {
        let n = cloud.len();
        check_point_count(n).map_err(PurifyError::SegmenterInput)?;
        let flat: Vec<f32> =
            cloud.iter().flat_map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
        let l = logits(net, &flat, n, &[category], &PoolDraws::seeded(n, seed));
        let object = object_mask(&l, category);
        cloud = keep(cloud, &object);
        kept.segmenter = Some(cloud.len());
        if purifier.gap_cut {
            let inliers = gap_cut_inliers(&cloud, GAP_RATIO);
            cloud = keep(cloud, &inliers);
            kept.gap_cut = Some(cloud.len());
        }
    }
    if purifier.outlier_filter {
        let inliers = statistical_inliers(&cloud, OUTLIER_NEIGHBOURS, OUTLIER_STD_RATIO);
        cloud = keep(cloud, &inliers);
        kept.outlier_filter = Some(cloud.len());
    }
    if cloud.len() < MIN_PIXELS {
        return Err(too_few(kept));
    }
    let obs = Normalisation::fit(&cloud).ok_or(too_few(kept))?;
    let points = obs.normalise_all(&cloud);
    Ok((ObservedCloud { points, seg, obs, valid_pixels, bbox, window }, kept))
}

/// The points of `cloud` whose `mask` entry is true.
pub(super) fn keep(cloud: Vec<Vector3<f64>>, mask: &[bool]) -> Vec<Vector3<f64>> {
    cloud.into_iter().zip(mask).filter_map(|(p, &k)| k.then_some(p)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn back_projected(cloud_gl: Vec<Vector3<f64>>) -> BackProjected {
        BackProjected {
            valid_pixels: cloud_gl.len(),
            cloud_gl,
            bbox: (0, 0, 1, 1),
            window: (0, 0, 40),
        }
    }

    #[test]
    fn without_stages_it_is_the_plain_observation_and_the_filter_drops_the_table() {
        let mut cloud: Vec<Vector3<f64>> = (0..400)
            .map(|i| Vector3::new((i % 20) as f64 * 0.005, (i / 20) as f64 * 0.005, -0.6))
            .collect();
        let (plain, kept) = purify(back_projected(cloud.clone()), 5, &Purifier::NONE).unwrap();
        assert_eq!(
            kept,
            PointsKept { mask: 400, segmenter: None, gap_cut: None, outlier_filter: None }
        );
        assert_eq!(plain.points.len(), 400);
        // Table pixels 15 cm behind: the max radius grows, the filter removes them.
        cloud.extend((0..10).map(|i| Vector3::new(i as f64 * 0.02, -0.02, -0.75)));
        // The metric max radius of the network input: both normalisations' scales.
        let radius = |c: &ObservedCloud| c.seg.scale * c.obs.scale;
        let loose = purify(back_projected(cloud.clone()), 5, &Purifier::NONE).unwrap().0;
        assert!(radius(&loose) > 1.5 * radius(&plain));
        let on = Purifier { segmenter: None, gap_cut: true, outlier_filter: true };
        let (filtered, kept) = purify(back_projected(cloud), 5, &on).unwrap();
        assert_eq!(kept.mask, 410);
        assert!(kept.outlier_filter.unwrap() <= 400);
        assert!(radius(&filtered) < 1.1 * radius(&plain), "{}", radius(&filtered) / radius(&plain));
    }

    #[test]
    fn too_few_points_after_a_stage_say_what_each_stage_kept() {
        let cloud: Vec<Vector3<f64>> =
            (0..33).map(|i| Vector3::new(i as f64 * 0.01, 0.0, -0.5)).collect();
        let e = purify(
            back_projected(cloud),
            0,
            &Purifier { segmenter: None, gap_cut: true, outlier_filter: true },
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("at least 32") && e.contains("mask: 33") && e.contains("segmenter: off"),
            "{e}"
        );
    }
}
