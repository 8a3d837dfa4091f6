//! Pure maths of SAR-Net inference post-processing (spec §4 steps 4, 7 and 10–13).
//!
//! The normalisation frames (`c_seg, s_seg` and `c, s`) are
//! `sarnet_renderer::normalisation::Normalisation`, the one the training data was made with.
//!
//! * [`recover`]: rotation from the GL-frame similarity, translation from votes, metric
//!   size and the final CV-frame 4x4 pose.
//! * [`estimate`]: all of it for one instance's network outputs.

pub mod estimate;
pub mod recover;

pub use estimate::{estimate_pose, InstanceOutputs, PoseEstimate, RotationSource};
pub use recover::{
    estimate_rotation_cv, metric_size, pose_cv, rotation_cv_from_gl, translation_cv_from_votes,
    translation_gl, vote_centre,
};
