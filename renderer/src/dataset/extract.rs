//! Per-instance training samples from a rendered frame (SARNET_SPEC.md
//! §2.3): the instance's pixels with depth > 0 are back-projected (OpenCV,
//! integer pixel = pixel centre), turned into the GL frame, reduced or
//! wrap-padded to `instance.points` points, normalized, and paired with the
//! targets R, OC, OS and the symmetric cloud SC.
//!
//! Choices made here:
//! - More pixels than points: a random subset (stream of (seed, image,
//!   instance)), all distinct. Fewer: all pixels in row-major order, then
//!   repeated from the start ("wrap" padding); `num_valid` counts the
//!   distinct points, which come first.
//! - With a sensor model (noisy depth), the distinct points then pass the
//!   statistical outlier filter that `predict` applies to real clouds
//!   (`crate::point_filter`): mixed pixels at silhouettes land far behind
//!   the object and would otherwise double the max radius of most noisy
//!   clouds, so a model would learn sizes for clouds that prediction never
//!   shows it. The inliers are wrap-padded back to `instance.points`; a
//!   cloud that would keep fewer than `MIN_FILTERED_POINTS` stays unfiltered.
//! - c and s are the centroid and max radius of the distinct points, so
//!   the first `num_valid` stored points have mean 0 and max norm 1.
//! - Mug handle visibility uses the clean depth (ground truth, not the
//!   noisy sensor) of every visible pixel of the instance: a pixel is on
//!   the handle if, in the normalized object frame, x > x_min + ext_z +
//!   `handle_margin` (the body is a circle of diameter ext_z in xz
//!   touching x_min; the handle sticks out toward +x). Other categories
//!   store 1, as the NOCS ground truth does.
//!
//! This file picks the instances and their pixels; one instance's cloud and
//! targets are made in `extract/targets.rs`.

use super::config::DatasetConfig;
use super::format::sample::{Sample, SkipReason};
use super::noise::DepthSource;
use super::rng::{Purpose, Stream};
use super::segmentation_points::segmentation_sample;
use crate::frame::Frame;
use crate::{Category, Intrinsics};
use nalgebra::{Matrix3, Vector3};

mod targets;
use targets::build_sample;
pub use targets::MIN_FILTERED_POINTS;

/// Ground truth of one rendered object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstanceSpec {
    /// Mask value of the object (k + 1 for object k).
    pub instance_id: u8,
    pub category: Category,
    pub nocs_scale: f64,
    /// Extents of the normalized mesh, object axes.
    pub extents: [f64; 3],
    /// Object to OpenCV camera, unit scale.
    pub rot_cv: Matrix3<f64>,
    /// NOCS origin in the OpenCV camera, metres.
    pub t_cv: Vector3<f64>,
}

/// Pixel indices and mask bounding box of each instance id of a frame.
struct Buckets {
    pixels: Vec<Vec<u32>>,
    /// (u_min, v_min, u_max, v_max) per id.
    bbox: Vec<[u32; 4]>,
}

fn bucket(frame: &Frame, max_id: u8) -> Buckets {
    let n = usize::from(max_id) + 1;
    let mut pixels = vec![Vec::new(); n];
    let mut bbox = vec![[u32::MAX, u32::MAX, 0, 0]; n];
    let w = (frame.width as usize).max(1);
    for (v, row) in frame.mask.chunks(w).enumerate() {
        for (u, &m) in row.iter().enumerate() {
            if m == 0 || m > max_id {
                continue;
            }
            let b = &mut bbox[usize::from(m)];
            let (u, v) = (u as u32, v as u32);
            b[0] = b[0].min(u);
            b[1] = b[1].min(v);
            b[2] = b[2].max(u);
            b[3] = b[3].max(v);
            pixels[usize::from(m)].push(v * w as u32 + u);
        }
    }
    Buckets { pixels, bbox }
}

/// Samples (or skip reasons) of every instance of a frame, in the order
/// of `instances`. `depth` is what the sensor shows (clean or noisy);
/// `frame.depth` is the clean ground truth. With `segmentation`, each
/// sample also holds the segmenter's fields
/// ([`super::segmentation_points`]).
#[allow(clippy::too_many_arguments)]
pub fn extract_frame(
    frame: &Frame,
    depth: &DepthSource,
    k: &Intrinsics,
    instances: &[InstanceSpec],
    config: &DatasetConfig,
    seed: u64,
    image: u64,
    segmentation: bool,
) -> Vec<Result<Sample, SkipReason>> {
    let max_id = instances.iter().map(|s| s.instance_id).max().unwrap_or(0);
    let buckets = bucket(frame, max_id);
    instances
        .iter()
        .map(|spec| {
            let id = usize::from(spec.instance_id);
            let pixels = &buckets.pixels[id];
            if pixels.is_empty() {
                return Err(SkipReason::NotVisible);
            }
            let b = buckets.bbox[id];
            let [max_w, max_h] = config.instance.max_bbox_px;
            if b[2] - b[0] + 1 > max_w || b[3] - b[1] + 1 > max_h {
                return Err(SkipReason::BboxTooLarge);
            }
            let valid: Vec<u32> =
                pixels.iter().copied().filter(|&i| depth.has_depth(i as usize)).collect();
            if valid.len() < config.instance.min_pixels {
                return Err(SkipReason::TooFewPixels);
            }
            let handle = if spec.category == Category::Mug {
                handle_visible(frame, k, spec, pixels, config.instance.handle_margin)
            } else {
                true
            };
            let mut rng = Stream::new(seed, image, Purpose::Subsample, u64::from(spec.instance_id));
            let filter = depth.has_sensor_model();
            let depth_of = |i: u32| depth.at(i as usize);
            let mut sample = build_sample(
                frame.width,
                k,
                spec,
                &valid,
                depth_of,
                handle,
                config,
                &mut rng,
                image,
                filter,
            );
            if segmentation {
                sample.segmentation = Some(segmentation_sample(
                    frame,
                    depth,
                    k,
                    spec.instance_id,
                    &valid,
                    config,
                    seed,
                    image,
                ));
            }
            Ok(sample)
        })
        .collect()
}

/// Back-projects pixel `i` at depth `z` into the OpenCV camera.
fn back_project(width: u32, k: &Intrinsics, i: u32, z: f32) -> Vector3<f64> {
    let (u, v) = (f64::from(i % width), f64::from(i / width));
    Vector3::from(k.back_project(u, v, f64::from(z)))
}

/// Whether any visible pixel of a mug lies on its handle (see the module
/// documentation for the rule).
pub fn handle_visible(
    frame: &Frame,
    k: &Intrinsics,
    spec: &InstanceSpec,
    pixels: &[u32],
    margin: f64,
) -> bool {
    let [ex, _, ez] = spec.extents;
    let threshold = -0.5 * ex + ez + margin;
    let to_object = spec.rot_cv.transpose();
    pixels.iter().any(|&i| {
        let z = frame.depth[i as usize];
        if !(z > 0.0) {
            return false;
        }
        let q = back_project(frame.width, k, i, z);
        let o = to_object * (q - spec.t_cv) / spec.nocs_scale;
        o.x > threshold
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::MASK_BACKGROUND;

    /// A 64x48 camera and a frame of constant depth with no object.
    pub(super) fn small_frame(depth: f32) -> (Intrinsics, Frame) {
        let k = Intrinsics { width: 64, height: 48, fx: 60.0, fy: 60.0, cx: 31.5, cy: 23.5 };
        let frame = Frame {
            width: 64,
            height: 48,
            depth: vec![depth; 64 * 48],
            mask: vec![MASK_BACKGROUND; 64 * 48],
            nocs: None,
            color: None,
        };
        (k, frame)
    }

    /// A synthetic frame: a fronto-parallel square patch of an object at
    /// 1 m, mask id 1, checked against the formulas of §2.3.
    #[test]
    fn targets_follow_the_spec_formulas() {
        let config = DatasetConfig::builtin();
        let (k, mut frame) = small_frame(0.0);
        for v in 10..30 {
            for u in 20..44 {
                frame.depth[v * 64 + u] = 1.0;
                frame.mask[v * 64 + u] = 1;
            }
        }
        let rot_cv = *nalgebra::Rotation3::from_euler_angles(0.2, 0.4, -0.3).matrix();
        let spec = InstanceSpec {
            instance_id: 1,
            category: Category::Bowl,
            nocs_scale: 0.2,
            extents: [0.7, 0.2, 0.68],
            rot_cv,
            t_cv: Vector3::new(0.01, 0.02, 1.05),
        };
        let depth = DepthSource::new(&frame.depth, 64, k.fx, None, 0, 0);
        let out = extract_frame(&frame, &depth, &k, &[spec], &config, 0, 7, false);
        let s = out[0].as_ref().unwrap();
        assert_eq!(s.num_valid, 480);
        assert_eq!((s.image_index, s.instance_id, s.category, s.handle_visible), (7, 1, 1, 1));
        // Points: distinct ones have mean 0 and max radius 1; padding wraps.
        let p: Vec<Vector3<f64>> =
            s.points.iter().map(|p| Vector3::from(p.map(f64::from))).collect();
        let mean = p[..480].iter().sum::<Vector3<f64>>() / 480.0;
        assert!(mean.norm() < 1e-6);
        let rmax = p[..480].iter().map(|v| v.norm()).fold(0.0, f64::max);
        assert!((rmax - 1.0).abs() < 1e-6);
        assert_eq!(s.points[480], s.points[0]);
        // Point 0 is pixel (20, 10): back-projected, flipped, normalized.
        let c = Vector3::from(s.centroid.map(f64::from));
        let q0 = Vector3::new((20.0 - 31.5) / 60.0, -(10.0 - 23.5) / 60.0, -1.0);
        assert!(((q0 - c) / f64::from(s.radius) - p[0]).norm() < 1e-6);
        // The patch is at z = −1 in GL; its centroid is the patch centre.
        assert!(
            (c - Vector3::new((31.5 - 31.5) / 60.0, -(19.5 - 23.5) / 60.0, -1.0)).norm() < 1e-6
        );
        // R = F·R_cv, OC = (F·t − c)/s, OS = scale·ext/s.
        let r = Matrix3::from_fn(|i, j| f64::from(s.rotation[i][j]));
        let f = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        assert!((r - f * rot_cv).abs().max() < 1e-6);
        let oc = Vector3::from(s.center.map(f64::from));
        assert!((oc - (Vector3::new(0.01, -0.02, -1.05) - c) / f64::from(s.radius)).norm() < 1e-5);
        assert!((f64::from(s.size[0]) - 0.2 * 0.7 / f64::from(s.radius)).abs() < 1e-5);
        // SC: the half turn about the object's y axis through OC.
        let d = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, -1.0));
        for i in [0, 100, 479] {
            let sc = Vector3::from(s.sym_points[i].map(f64::from));
            assert!((sc - (r * d * r.transpose() * (p[i] - oc) + oc)).norm() < 1e-5);
        }
        assert_eq!(s.pose_cv[2][3], 1.05);
        assert_eq!(s.pose_cv[3], [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn skip_reasons_are_reported() {
        let mut config = DatasetConfig::builtin();
        config.instance.max_bbox_px = [20, 440];
        let (k, mut frame) = small_frame(1.0);
        for i in 0..10 {
            frame.mask[i] = 1; // 10 pixels: too few
        }
        for u in 0..30 {
            frame.mask[20 * 64 + u] = 2; // 30 px wide: too large
        }
        for i in 0..100 {
            frame.mask[40 * 64 + i % 16 + (i / 16) * 64] = 4;
            frame.depth[40 * 64 + i % 16 + (i / 16) * 64] = if i < 50 { 0.0 } else { 1.0 };
            // 50 with depth
        }
        let spec = |id| InstanceSpec {
            instance_id: id,
            category: Category::Can,
            nocs_scale: 0.1,
            extents: [0.5, 0.7, 0.5],
            rot_cv: Matrix3::identity(),
            t_cv: Vector3::new(0.0, 0.0, 1.0),
        };
        let depth = DepthSource::new(&frame.depth, 64, k.fx, None, 0, 0);
        let out = extract_frame(
            &frame,
            &depth,
            &k,
            &[spec(1), spec(2), spec(3), spec(4)],
            &config,
            0,
            0,
            false,
        );
        let reasons: Vec<Option<SkipReason>> =
            out.iter().map(|r| r.as_ref().err().copied()).collect();
        assert_eq!(
            reasons,
            [
                Some(SkipReason::TooFewPixels),
                Some(SkipReason::BboxTooLarge),
                Some(SkipReason::NotVisible),
                Some(SkipReason::TooFewPixels)
            ]
        );
    }
}
