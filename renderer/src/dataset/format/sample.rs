//! The record of one training sample (SARNET_SPEC.md §2.3) as a shard
//! stores it, and the reasons an instance gives no sample.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Why an instance gave no sample (`as usize` is its index in [`SkipReason::ALL`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SkipReason {
    /// No room on the table: the object was not rendered.
    Unplaced,
    /// Not a single pixel of the object is visible.
    NotVisible,
    /// Fewer than `instance.min_pixels` pixels with depth.
    TooFewPixels,
    /// The mask's bounding box exceeds `instance.max_bbox_px`.
    BboxTooLarge,
}

impl SkipReason {
    /// All reasons.
    pub const ALL: [SkipReason; 4] = [
        SkipReason::Unplaced,
        SkipReason::NotVisible,
        SkipReason::TooFewPixels,
        SkipReason::BboxTooLarge,
    ];

    /// The name used in manifests.
    pub fn name(self) -> &'static str {
        match self {
            SkipReason::Unplaced => "unplaced",
            SkipReason::NotVisible => "not_visible",
            SkipReason::TooFewPixels => "too_few_pixels",
            SkipReason::BboxTooLarge => "bbox_too_large",
        }
    }
}

/// Skip counts by reason (every reason present, in a fixed order).
pub type SkipCounts = BTreeMap<String, u64>;

/// Zero counts for every reason.
pub fn empty_skip_counts() -> SkipCounts {
    SkipReason::ALL.iter().map(|r| (r.name().to_string(), 0)).collect()
}

/// One training sample, as stored (see `dataset::shard` for the tensors).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Normalized observed points, frame P.
    pub points: Vec<[f32; 3]>,
    /// Symmetric partners, frame P.
    pub sym_points: Vec<[f32; 3]>,
    /// R = F·R_cv: object to GL camera.
    pub rotation: [[f32; 3]; 3],
    /// OC = (t_GL − c)/s.
    pub center: [f32; 3],
    /// OS = nocs_scale · extents / s.
    pub size: [f32; 3],
    /// c, GL metres.
    pub centroid: [f32; 3],
    /// s, metres.
    pub radius: f32,
    pub category: u8,
    pub nocs_scale: f32,
    pub extents: [f32; 3],
    /// Object to OpenCV camera, metres, unit scale, row-major.
    pub pose_cv: [[f32; 4]; 4],
    pub handle_visible: u8,
    pub num_valid: i32,
    pub image_index: u32,
    pub instance_id: u8,
    /// The segmenter's training fields, in sets built with `--segmentation`.
    pub segmentation: Option<SegmentationSample>,
}

/// The 3D-GCN training fields of one instance: the back-projected points of
/// a simulated detector mask and which of them are the object.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentationSample {
    /// The detector mask's points (GL frame) normalised by their own centroid
    /// and max radius, as the reference feeds the segmenter.
    pub points: Vec<[f32; 3]>,
    /// Per point: 1 when its pixel belongs to this instance in the rendered
    /// mask and has valid depth, else 0.
    pub labels: Vec<u8>,
    /// Centroid of the detector mask's points, GL metres.
    pub centroid: [f32; 3],
    /// Their max radius about it, metres.
    pub radius: f32,
}
