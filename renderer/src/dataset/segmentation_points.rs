//! The segmenter's training fields of one instance (`dataset build
//! --segmentation`): the pixels of a simulated detector mask
//! ([`super::detector_mask`]) with valid depth inside the reference crop
//! window of that mask's box, resampled to `detector_mask.points` as the
//! reference resamples to 2048 (a random subset of distinct pixels when
//! there are more, all of them wrap-padded when fewer), back-projected to
//! the GL frame and normalised by their own centroid and max radius; each
//! point labelled 1 when its pixel shows this instance in the rendered
//! mask.
//!
//! When the simulated mask keeps fewer than [`MIN_SEGMENTATION_PIXELS`]
//! pixels with depth (a tiny instance eroded away), the instance's own
//! pixels are used instead: a detector that reported the object at all saw
//! at least those.

use super::config::DatasetConfig;
use super::detector_mask::simulate;
use super::format::sample::SegmentationSample;
use super::noise::DepthSource;
use super::point_draw::{back_project_chosen, choose_points};
use super::rng::{Purpose, Stream};
use crate::crop_window::crop_window;
use crate::frame::Frame;
use crate::normalisation::Normalisation;
use crate::Intrinsics;
use nalgebra::Vector3;

/// Fewest detector-mask pixels with depth used as they are (the
/// reference's minimum for an instance).
pub const MIN_SEGMENTATION_PIXELS: usize = 32;

#[allow(clippy::too_many_arguments)]
/// The segmentation fields of instance `id` of `frame`, whose own pixels
/// with valid depth are `own_valid` (pixel indices).
pub fn segmentation_sample(
    frame: &Frame,
    depth: &DepthSource,
    k: &Intrinsics,
    id: u8,
    own_valid: &[u32],
    config: &DatasetConfig,
    seed: u64,
    image: u64,
) -> SegmentationSample {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let mut rng = Stream::new(seed, image, Purpose::DetectorMask, u64::from(id));
    let (mask, _) = simulate(&frame.mask, w, id, &config.detector_mask, &mut rng);
    let mut valid = Vec::new();
    if !mask.is_empty() {
        // Each pixel's row and column once (a division each).
        let at: Vec<(usize, usize)> =
            mask.iter().map(|&i| (i as usize / w, i as usize % w)).collect();
        let (mut r0, mut c0, mut r1, mut c1) = (usize::MAX, usize::MAX, 0, 0);
        for &(r, c) in &at {
            (r0, c0, r1, c1) = (r0.min(r), c0.min(c), r1.max(r), c1.max(c));
        }
        let (wr, wc, side) = crop_window((r0, c0, r1, c1), w, h);
        for (&i, &(r, c)) in mask.iter().zip(&at) {
            let inside = (wr..wr + side).contains(&r) && (wc..wc + side).contains(&c);
            if inside && depth.has_depth(i as usize) {
                valid.push(i);
            }
        }
    }
    if valid.len() < MIN_SEGMENTATION_PIXELS {
        valid = own_valid.to_vec();
    }
    let q = config.detector_mask.points;
    let mut pick = Stream::new(seed, image, Purpose::SegmentationSubsample, u64::from(id));
    let (order, distinct) = choose_points(valid.len(), q, &mut pick);
    let cloud = back_project_chosen(frame.width, k, &valid, |i| depth.at(i as usize), &order);
    let norm = Normalisation::fit(&cloud[..distinct])
        .unwrap_or(Normalisation { centre: cloud[0], scale: 1.0 });
    let f = |v: Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    SegmentationSample {
        points: norm.normalise_all(&cloud).into_iter().map(f).collect(),
        labels: order.iter().map(|&j| u8::from(frame.mask[valid[j] as usize] == id)).collect(),
        centroid: f(norm.centre),
        radius: norm.scale as f32,
    }
}
