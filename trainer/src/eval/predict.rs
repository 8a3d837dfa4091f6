//! `sarnet predict`: pose and size of one instance of a depth image.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::instance::{to_rows, Rows4};
use super::observation::{observe_instance, DepthAndMask, ObservationError, PinholeCamera};
use crate::model::error::{Error, Result};
use crate::model::{predict, HostInput, SarNet};
use crate::pose::{estimate_pose, InstanceOutputs, PoseEstimate, RotationSource};
use crate::train::dataset::CATEGORY_NAMES;

/// What `sarnet predict` writes to `pose.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// Category name.
    pub category: &'static str,
    /// Mask id of the instance.
    pub instance_id: u16,
    /// Object to OpenCV camera, unit-scale rotation, metres (row-major 4x4).
    pub pose_cv: Rows4,
    /// Extents along the object x, y, z axes, metres.
    pub size_m: [f64; 3],
    /// How the rotation was found.
    pub rotation_source: RotationSource,
    /// Distinct valid pixels of the instance.
    pub valid_pixels: usize,
    /// Points fed to the network.
    pub points: usize,
    /// Mask bounding box `[row_min, col_min, row_max, col_max]`.
    pub bbox: [usize; 4],
    /// Seed of the point subset and RANSAC.
    pub seed: u64,
}

/// Predicts instance `id` of category `category` (0..=5) with `template` (36 points).
/// `points` is the network input size (the reference uses 2048).
#[allow(clippy::too_many_arguments)]
pub fn predict_depth_instance(
    model: &SarNet,
    template: &[[f32; 3]; 36],
    category: usize,
    image: &DepthAndMask<'_>,
    id: u16,
    camera: &PinholeCamera,
    points: usize,
    seed: u64,
) -> Result<(Prediction, PoseEstimate)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cloud = observe_instance(image, id, camera, points, &mut rng)
        .map_err(|e: ObservationError| Error::Invalid(e.to_string()))?;
    let input = HostInput {
        batch: 1,
        points_per_sample: points,
        points: cloud
            .points
            .iter()
            .flat_map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect(),
        template: template.iter().flatten().copied().collect(),
        categories: vec![category],
    };
    let out = predict(model, &input);
    let v3 = |s: &[f32]| -> Vec<Vector3<f64>> {
        s.chunks_exact(3)
            .map(|p| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64))
            .collect()
    };
    let k = v3(&input.template);
    let sa = v3(&out.sa);
    let votes = v3(&out.oc);
    let outputs = InstanceOutputs {
        template: &k,
        sa: &sa,
        votes: &votes,
        size: Vector3::new(out.os[0] as f64, out.os[1] as f64, out.os[2] as f64),
    };
    let estimate = estimate_pose(&outputs, &cloud.obs, &cloud.seg, &mut rng)
        .ok_or_else(|| Error::Invalid("the network output is not finite".into()))?;
    let (r0, c0, r1, c1) = cloud.bbox;
    Ok((
        Prediction {
            category: CATEGORY_NAMES[category],
            instance_id: id,
            pose_cv: to_rows(&estimate.pose_cv()),
            size_m: estimate.size_m.into(),
            rotation_source: estimate.rotation_source,
            valid_pixels: cloud.valid_pixels,
            points,
            bbox: [r0, c0, r1, c1],
            seed,
        },
        estimate,
    ))
}
