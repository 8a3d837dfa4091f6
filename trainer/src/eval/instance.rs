//! One evaluated instance: ground truth, prediction and their errors.

use nalgebra::{Matrix4, Vector3};
use serde::Serialize;

use crate::data::Sample;
use crate::metrics::errors::pose_error;
use crate::pose::{PoseEstimate, RotationSource};
use sarnet_renderer::Category;

/// A 4x4 as nested rows.
pub type Rows4 = [[f64; 4]; 4];

/// One instance of an evaluation (a line of `instances.jsonl`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InstanceResult {
    /// Global sample index in the dataset.
    pub sample: usize,
    /// Image of the instance.
    pub image_index: u32,
    /// Mask id in that image.
    pub instance_id: u8,
    /// Category name.
    pub category: &'static str,
    /// Whether a mug's handle is visible.
    pub handle_visible: bool,
    /// Ground-truth pose, object to OpenCV camera, unit scale, metres.
    pub gt_pose_cv: Rows4,
    /// Ground-truth NOCS scale, metres.
    pub gt_nocs_scale: f64,
    /// Ground-truth extents of the NOCS-normalised model.
    pub gt_extents: [f64; 3],
    /// Predicted pose, object to OpenCV camera, unit scale, metres.
    pub pred_pose_cv: Rows4,
    /// Predicted metric extents.
    pub pred_size_m: [f64; 3],
    /// How the rotation was found.
    pub rotation_source: RotationSource,
    /// Rotation error, degrees (y axis only for bottle, bowl, can and handle-hidden mugs).
    pub rotation_error_deg: f64,
    /// Translation error, cm.
    pub translation_error_cm: f64,
    /// Largest per-axis size error relative to the true extent, percent.
    pub size_error_percent: f64,
}

impl InstanceResult {
    /// Pairs an estimate with its ground truth and computes the errors.
    pub fn new(sample: usize, class: Category, truth: &Sample, estimate: &PoseEstimate) -> Self {
        let handle_visible = truth.handle_visible != 0;
        let gt = Matrix4::from_fn(|r, c| f64::from(truth.pose_cv[r][c]));
        let pred = estimate.pose_cv();
        let e = pose_error(&pred, &gt, class.is_y_symmetric_instance(handle_visible))
            .expect("both poses have the bottom row [0 0 0 1]");
        let gt_size = Vector3::from(truth.extents.map(f64::from)) * truth.nocs_scale as f64;
        let size_error_percent = (0..3)
            .map(|a| (estimate.size_m[a] - gt_size[a]).abs() / gt_size[a].max(1e-9) * 100.0)
            .fold(0.0, f64::max);
        InstanceResult {
            sample,
            image_index: truth.image_index,
            instance_id: truth.instance_id,
            category: class.name(),
            handle_visible,
            gt_pose_cv: to_rows(&gt),
            gt_nocs_scale: truth.nocs_scale as f64,
            gt_extents: truth.extents.map(f64::from),
            pred_pose_cv: to_rows(&pred),
            pred_size_m: estimate.size_m.into(),
            rotation_source: estimate.rotation_source,
            rotation_error_deg: e.degrees,
            translation_error_cm: e.cm,
            size_error_percent,
        }
    }

    /// The NOCS class.
    pub fn class(&self) -> Category {
        Category::ALL.into_iter().find(|c| c.name() == self.category).expect("built from a class")
    }

    /// The ground-truth pose with the NOCS scale inside the 3x3 (`gt_RTs`).
    pub fn gt_rt_scaled(&self) -> Rows4 {
        let mut rows = self.gt_pose_cv;
        for row in rows.iter_mut().take(3) {
            for v in row.iter_mut().take(3) {
                *v *= self.gt_nocs_scale;
            }
        }
        rows
    }
}

/// A 4x4 matrix as nested rows.
pub fn to_rows(m: &Matrix4<f64>) -> Rows4 {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}
