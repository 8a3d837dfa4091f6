//! The training sample of one instance from its valid pixels: points chosen,
//! back-projected, outlier-filtered when the depth is a sensor's, normalised,
//! with the targets R, OC, OS and SC (see the module documentation of
//! `extract.rs` for the choices).

use super::InstanceSpec;
use crate::dataset::config::DatasetConfig;
use crate::dataset::format::sample::Sample;
use crate::dataset::point_draw::{back_project_chosen, choose_points};
use crate::dataset::rng::Stream;
use crate::frames::{cv_to_gl, rotation_cv_to_gl};
use crate::normalisation::Normalisation;
use crate::Intrinsics;
use nalgebra::Vector3;

/// Fewest points the outlier filter may leave a training cloud.
pub const MIN_FILTERED_POINTS: usize = 32;

/// The inliers of the first `distinct` points of `q` under the outlier filter,
/// wrap-padded to `q.len()`, and their count; `None` when fewer than
/// [`MIN_FILTERED_POINTS`] would be left.
fn filtered(q: &[Vector3<f64>], distinct: usize) -> Option<(Vec<Vector3<f64>>, usize)> {
    use crate::point_filter::{statistical_inliers, OUTLIER_NEIGHBOURS, OUTLIER_STD_RATIO};
    let keep = statistical_inliers(&q[..distinct], OUTLIER_NEIGHBOURS, OUTLIER_STD_RATIO);
    let inliers: Vec<Vector3<f64>> =
        q.iter().zip(&keep).filter_map(|(p, &k)| k.then_some(*p)).collect();
    let m = inliers.len();
    (m >= MIN_FILTERED_POINTS).then(|| ((0..q.len()).map(|i| inliers[i % m]).collect(), m))
}

#[allow(clippy::too_many_arguments)]
pub(super) fn build_sample(
    width: u32,
    k: &Intrinsics,
    spec: &InstanceSpec,
    valid: &[u32],
    depth_of: impl Fn(u32) -> f32,
    handle: bool,
    config: &DatasetConfig,
    rng: &mut Stream,
    image: u64,
    filter: bool,
) -> Sample {
    let n = config.instance.points;
    let (order, distinct) = choose_points(valid.len(), n, rng);
    let q = back_project_chosen(width, k, valid, depth_of, &order);
    let (q, distinct) = match filter.then(|| filtered(&q, distinct)).flatten() {
        Some(kept) => kept,
        None => (q, distinct),
    };
    // Distinct pixels back-project to distinct points, so the frame exists;
    // the fallback only keeps a degenerate input from stopping a build.
    let norm =
        Normalisation::fit(&q[..distinct]).unwrap_or(Normalisation { centre: q[0], scale: 1.0 });
    let (c, s) = (norm.centre, norm.scale);
    let r = rotation_cv_to_gl(&spec.rot_cv);
    let t = cv_to_gl(spec.t_cv);
    let oc = norm.normalise(&t);
    let ext = Vector3::from(spec.extents);
    let os = ext * (spec.nocs_scale / s);
    let d = config.categories[&spec.category].sym_matrix();
    // SC_i = R·D·Rᵀ·(p_i − OC) + OC (geometry::sym_point), R·D·Rᵀ once.
    let rdr = r * d * r.transpose();
    let f = |v: Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    let points: Vec<Vector3<f64>> = norm.normalise_all(&q);
    let sym: Vec<[f32; 3]> = points.iter().map(|p| f(rdr * (p - oc) + oc)).collect();
    let mut pose = [[0f32; 4]; 4];
    for i in 0..3 {
        for j in 0..3 {
            pose[i][j] = spec.rot_cv[(i, j)] as f32;
        }
        pose[i][3] = spec.t_cv[i] as f32;
    }
    pose[3][3] = 1.0;
    Sample {
        points: points.into_iter().map(f).collect(),
        sym_points: sym,
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)] as f32)),
        center: f(oc),
        size: f(os),
        centroid: f(c),
        radius: s as f32,
        category: spec.category.index() as u8,
        nocs_scale: spec.nocs_scale as f32,
        extents: spec.extents.map(|v| v as f32),
        pose_cv: pose,
        handle_visible: u8::from(handle),
        num_valid: distinct as i32,
        image_index: image as u32,
        instance_id: spec.instance_id,
        segmentation: None,
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::small_frame;
    use super::*;
    use crate::dataset::rng::Purpose;
    use crate::Category;
    use nalgebra::Matrix3;

    /// Mixed pixels far behind a patch: with a sensor model they are filtered out of the
    /// stored cloud, so the normalisation radius is the patch's own.
    #[test]
    fn sensor_clouds_lose_far_mixed_pixels() {
        let config = DatasetConfig::builtin();
        let (k, _) = small_frame(0.0);
        // A 24 x 20 patch at 1 m and, every 16th pixel of its top row, a pixel at 1.3 m.
        let mut depth = vec![0.0f32; 64 * 48];
        let mut valid: Vec<u32> =
            (10..30).flat_map(|v| (20..44).map(move |u| v * 64 + u)).collect();
        valid.extend((20..44).step_by(4).map(|u| 9 * 64 + u));
        for &i in &valid {
            depth[i as usize] = if i < 10 * 64 { 1.3 } else { 1.0 };
        }
        let spec = InstanceSpec {
            instance_id: 1,
            category: Category::Can,
            nocs_scale: 0.1,
            extents: [0.5, 0.7, 0.5],
            rot_cv: Matrix3::identity(),
            t_cv: Vector3::new(0.0, 0.0, 1.0),
        };
        let sample = |filter| {
            let mut rng = Stream::new(0, 0, Purpose::Subsample, 1);
            let depth_of = |i: u32| depth[i as usize];
            build_sample(64, &k, &spec, &valid, depth_of, true, &config, &mut rng, 0, filter)
        };
        let (raw, clean) = (sample(false), sample(true));
        assert_eq!(raw.num_valid, 486);
        // The six far pixels go; the evenly spaced patch keeps all 480.
        assert_eq!(clean.num_valid, 480);
        // GL z is minus the depth: the far pixels sit near z = −1.3, the patch at −1.
        let lowest_z = |s: &Sample| {
            let (c, r) = (f64::from(s.centroid[2]), f64::from(s.radius));
            let z = s.points[..s.num_valid as usize].iter().map(|p| c + r * f64::from(p[2]));
            z.fold(f64::INFINITY, f64::min)
        };
        assert!(lowest_z(&raw) < -1.29, "{}", lowest_z(&raw));
        assert!(lowest_z(&clean) > -1.001, "{}", lowest_z(&clean));
        assert!(raw.radius > 0.25 && clean.radius < 0.26, "{} {}", raw.radius, clean.radius);
    }
}
