//! One instance from network outputs to a metric pose and size (spec §4 steps 10–13).

use crate::align::{ransac_similarity, RansacParams};
use crate::pose::recover::{metric_size, pose_cv, rotation_cv_from_gl, translation_cv_from_votes};
use nalgebra::{Matrix3, Matrix4, Vector3};
use rand::Rng;
use sarnet_renderer::normalisation::Normalisation;

/// The network outputs of one instance, in frame P.
#[derive(Debug, Clone, Copy)]
pub struct InstanceOutputs<'a> {
    /// The category template `K`, 36 points (object frame).
    pub template: &'a [Vector3<f64>],
    /// Predicted deformed template `pred_SA`, 36 points.
    pub sa: &'a [Vector3<f64>],
    /// Predicted centre votes `pred_OC`, 2N points.
    pub votes: &'a [Vector3<f64>],
    /// Predicted size `pred_OS`.
    pub size: Vector3<f64>,
}

/// How the rotation was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RotationSource {
    /// RANSAC + Umeyama found a fit with at least 10 % inliers.
    Ransac,
    /// No fit (too few inliers or a degenerate prediction): the identity, as the reference.
    IdentityFallback,
}

/// A recovered pose: object to OpenCV camera, metres, plus metric extents.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseEstimate {
    /// Pure rotation `R_CV`.
    pub rotation_cv: Matrix3<f64>,
    /// Object centre in the CV camera frame, metres.
    pub translation_cv: Vector3<f64>,
    /// Extents along the object x, y, z axes, metres.
    pub size_m: Vector3<f64>,
    /// Whether RANSAC succeeded.
    pub rotation_source: RotationSource,
}

impl PoseEstimate {
    /// `[R_CV | t_CV]` with unit scale (`pred_RTs`).
    pub fn pose_cv(&self) -> Matrix4<f64> {
        pose_cv(&self.rotation_cv, &self.translation_cv)
    }
}

/// Recovers pose and size from one instance's outputs. `obs` is the frame of the network
/// input (`c`, `s`, step 7), `seg` the frame applied before it (`c_seg`, `s_seg`, step 4;
/// [`Normalisation::IDENTITY`] when there was none). `None` when there are no votes or a
/// value is not finite.
pub fn estimate_pose<R: Rng + ?Sized>(
    out: &InstanceOutputs<'_>,
    obs: &Normalisation,
    seg: &Normalisation,
    rng: &mut R,
) -> Option<PoseEstimate> {
    let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
    if !out.sa.iter().chain(out.votes).all(finite) || !finite(&out.size) {
        return None;
    }
    let translation_cv = translation_cv_from_votes(out.votes, obs, seg)?;
    let fit = ransac_similarity(out.template, out.sa, &RansacParams::default(), rng)
        .and_then(|fit| rotation_cv_from_gl(&fit.similarity.scaled_rotation()));
    let (rotation_cv, rotation_source) = match fit {
        Some(r) => (r, RotationSource::Ransac),
        None => (Matrix3::identity(), RotationSource::IdentityFallback),
    };
    Some(PoseEstimate {
        rotation_cv,
        translation_cv,
        size_m: metric_size(&out.size, obs, seg),
        rotation_source,
    })
}
