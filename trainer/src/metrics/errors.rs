//! Rotation and translation errors between two poses (spec §5.5).

use nalgebra::{Matrix3, Matrix4, Vector3};
use serde::{Deserialize, Serialize};

/// Rotation error (degrees) and translation error (centimetres) of a pose pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseError {
    /// Rotation error θ in degrees.
    pub degrees: f64,
    /// Translation error ‖t₁ − t₂‖ · 100 (poses in metres).
    pub cm: f64,
}

/// Which pose of a pair was malformed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseRole {
    /// The first argument (the prediction in evaluation).
    First,
    /// The second argument (the GT in evaluation).
    Second,
}

/// A pose whose bottom row is not exactly `[0, 0, 0, 1]` (the reference exits here;
/// this crate returns an error).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the {role:?} pose's bottom row is {row:?}, not [0, 0, 0, 1]")]
pub struct BottomRowError {
    /// Which pose.
    pub role: PoseRole,
    /// Its bottom row.
    pub row: [f64; 4],
}

/// The 3x3 of a pose divided by `∛det`, removing a uniform scale.
pub fn unit_rotation(pose: &Matrix4<f64>) -> Matrix3<f64> {
    let m: Matrix3<f64> = pose.fixed_view::<3, 3>(0, 0).into_owned();
    m / m.determinant().cbrt()
}

/// The error of `pose_1` against `pose_2` (spec §5.5). Both 3x3s are normalised by `∛det`.
/// With `y_symmetric` (the GT class is bottle, bowl or can, or a mug with its handle not
/// visible) θ is the angle between the two object y axes `R₁ŷ` and `R₂ŷ`; otherwise the
/// geodesic angle `arccos(clip((tr(R₁R₂ᵀ) − 1)/2, −1, 1))`.
pub fn pose_error(
    pose_1: &Matrix4<f64>,
    pose_2: &Matrix4<f64>,
    y_symmetric: bool,
) -> Result<PoseError, BottomRowError> {
    for (role, p) in [(PoseRole::First, pose_1), (PoseRole::Second, pose_2)] {
        let row = [p[(3, 0)], p[(3, 1)], p[(3, 2)], p[(3, 3)]];
        if row != [0.0, 0.0, 0.0, 1.0] {
            return Err(BottomRowError { role, row });
        }
    }
    let r1 = unit_rotation(pose_1);
    let r2 = unit_rotation(pose_2);
    let cos_theta = if y_symmetric {
        let y1 = r1 * Vector3::y();
        let y2 = r2 * Vector3::y();
        y1.dot(&y2) / (y1.norm() * y2.norm())
    } else {
        ((r1 * r2.transpose()).trace() - 1.0) / 2.0
    };
    // NaN stays NaN (f64::clamp would too); it never satisfies a threshold.
    let degrees = cos_theta.clamp(-1.0, 1.0).acos().to_degrees();
    let t1: Vector3<f64> = pose_1.fixed_view::<3, 1>(0, 3).into_owned();
    let t2: Vector3<f64> = pose_2.fixed_view::<3, 1>(0, 3).into_owned();
    Ok(PoseError { degrees, cm: (t1 - t2).norm() * 100.0 })
}
