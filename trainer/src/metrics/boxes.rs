//! 3D boxes and their IoU (spec §4 step 14, §5.3).
//!
//! A box is the 8 corners `(±sx/2, ±sy/2, ±sz/2)` of an object-frame size, mapped to the
//! camera by a 4x4 pose (homogeneous, divided by w like the reference). The IoU is that
//! of the **camera-axis-aligned** boxes of the two corner sets:
//!
//! * [`IouMode::Fixed`] (SAR-Net): per-axis min/max over the 8 corners (`axis=1` on the
//!   3x8 array), intersection = product of the 3 overlaps (0 if any is negative),
//!   union = vol₁ + vol₂ − intersection.
//! * [`IouMode::NocsBug`] (NOCS / SPD and the papers evaluated with them): the same
//!   formula on per-**corner** max/min over x, y, z (`axis=0` on the 3x8 array), i.e.
//!   8 "overlaps" multiplied together. Only for reproducing older numbers.
//!
//! For y-symmetric GT ([`sarnet_renderer::Category::is_y_symmetric_instance`]) the predicted pose is
//! right-multiplied by `Ry(2πi/20)`, i = 0..19, and the max IoU is kept (starting at 0).

use nalgebra::{Matrix4, Vector3};
use serde::{Deserialize, Serialize};

/// Number of turns about the object y axis tried for symmetric objects.
pub const SYMMETRY_TURNS: usize = 20;

/// Which 3D IoU to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IouMode {
    /// SAR-Net's fixed IoU: per-axis boxes (default).
    #[default]
    Fixed,
    /// The original NOCS computation (per-corner max/min), the `nocs_iou` option.
    NocsBug,
}

/// The 8 corners of a box of extents `size` centred at the origin, in the order
/// (+,+,+), (+,+,−), (−,+,+), (−,+,−), (+,−,+), (+,−,−), (−,−,+), (−,−,−).
pub fn box_corners(size: &[f64; 3]) -> [Vector3<f64>; 8] {
    let (x, y, z) = (size[0] / 2.0, size[1] / 2.0, size[2] / 2.0);
    [
        Vector3::new(x, y, z),
        Vector3::new(x, y, -z),
        Vector3::new(-x, y, z),
        Vector3::new(-x, y, -z),
        Vector3::new(x, -y, z),
        Vector3::new(x, -y, -z),
        Vector3::new(-x, -y, z),
        Vector3::new(-x, -y, -z),
    ]
}

/// Maps points by a 4x4 pose with the homogeneous division (w = 0 gives non-finite
/// values, as for the reference's all-zero failure poses).
pub fn transform_points(pose: &Matrix4<f64>, points: &[Vector3<f64>; 8]) -> [Vector3<f64>; 8] {
    points.map(|p| {
        let h = pose * p.push(1.0);
        h.xyz() / h.w
    })
}

/// The transformed corners of a box of extents `size` under `pose`.
pub fn posed_corners(pose: &Matrix4<f64>, size: &[f64; 3]) -> [Vector3<f64>; 8] {
    transform_points(pose, &box_corners(size))
}

/// IoU of the camera-axis-aligned bounds of two corner sets, as selected by `mode`.
/// NaN when both boxes have zero volume or a corner is not finite.
pub fn corners_iou(a: &[Vector3<f64>; 8], b: &[Vector3<f64>; 8], mode: IouMode) -> f64 {
    match mode {
        IouMode::Fixed => {
            let (amin, amax) = axis_bounds(a);
            let (bmin, bmax) = axis_bounds(b);
            iou_from_bounds(&amin, &amax, &bmin, &bmax)
        }
        IouMode::NocsBug => {
            let (amin, amax) = corner_bounds(a);
            let (bmin, bmax) = corner_bounds(b);
            iou_from_bounds(&amin, &amax, &bmin, &bmax)
        }
    }
}

/// IoU of two posed boxes (no symmetry handling).
pub fn iou_3d(
    pose_1: &Matrix4<f64>,
    size_1: &[f64; 3],
    pose_2: &Matrix4<f64>,
    size_2: &[f64; 3],
    mode: IouMode,
) -> f64 {
    corners_iou(&posed_corners(pose_1, size_1), &posed_corners(pose_2, size_2), mode)
}

/// A 4x4 rotation by `theta` radians about y: `[[c,0,s,0],[0,1,0,0],[−s,0,c,0],[0,0,0,1]]`.
pub fn rotation_y(theta: f64) -> Matrix4<f64> {
    let (s, c) = theta.sin_cos();
    Matrix4::new(c, 0.0, s, 0.0, 0.0, 1.0, 0.0, 0.0, -s, 0.0, c, 0.0, 0.0, 0.0, 0.0, 1.0)
}

/// The evaluation IoU of a prediction against a GT (spec §5.3). With `y_symmetric`,
/// the max over the [`SYMMETRY_TURNS`] turns `pred_pose · Ry(2πi/20)`, starting from 0
/// (so an all-NaN series gives 0, like the reference's `max(0, nan)`); else the plain IoU.
pub fn evaluation_iou(
    pred_pose: &Matrix4<f64>,
    pred_size: &[f64; 3],
    gt_pose: &Matrix4<f64>,
    gt_size: &[f64; 3],
    y_symmetric: bool,
    mode: IouMode,
) -> f64 {
    if !y_symmetric {
        return iou_3d(pred_pose, pred_size, gt_pose, gt_size, mode);
    }
    let gt = posed_corners(gt_pose, gt_size);
    let pred = box_corners(pred_size);
    (0..SYMMETRY_TURNS).fold(0.0, |best: f64, i| {
        let theta = 2.0 * std::f64::consts::PI * i as f64 / SYMMETRY_TURNS as f64;
        let turned = pred_pose * rotation_y(theta);
        let iou = corners_iou(&transform_points(&turned, &pred), &gt, mode);
        if iou > best {
            iou
        } else {
            best
        }
    })
}

fn axis_bounds(c: &[Vector3<f64>; 8]) -> (Vec<f64>, Vec<f64>) {
    (0..3).map(|k| c.iter().map(|p| p[k]).fold((f64::INFINITY, f64::NEG_INFINITY), minmax)).unzip()
}

fn corner_bounds(c: &[Vector3<f64>; 8]) -> (Vec<f64>, Vec<f64>) {
    c.iter().map(|p| p.iter().copied().fold((f64::INFINITY, f64::NEG_INFINITY), minmax)).unzip()
}

/// Min/max that propagates NaN (like numpy's amin/amax).
fn minmax((lo, hi): (f64, f64), v: f64) -> (f64, f64) {
    if v.is_nan() || lo.is_nan() {
        (f64::NAN, f64::NAN)
    } else {
        (lo.min(v), hi.max(v))
    }
}

fn iou_from_bounds(amin: &[f64], amax: &[f64], bmin: &[f64], bmax: &[f64]) -> f64 {
    let overlap: Vec<f64> =
        (0..amin.len()).map(|k| amax[k].min(bmax[k]) - amin[k].max(bmin[k])).collect();
    if overlap.iter().chain(amin).chain(bmin).any(|v| v.is_nan()) {
        return f64::NAN;
    }
    let inter = if overlap.iter().any(|&o| o < 0.0) { 0.0 } else { overlap.iter().product() };
    let vol = |lo: &[f64], hi: &[f64]| lo.iter().zip(hi).map(|(l, h)| h - l).product::<f64>();
    let union = vol(amin, amax) + vol(bmin, bmax) - inter;
    inter / union
}
