//! The evaluation input: a JSON list of per-image records (spec §5.1, §4 step 13).
//!
//! Each record holds the GT and the predictions of one image:
//!
//! | field | type | meaning |
//! |---|---|---|
//! | `gt_class_ids` | `[int]` | NOCS class ids 1..6 (bottle, bowl, camera, can, laptop, mug) |
//! | `gt_RTs` | `[4x4]` | object → CV camera, with the NOCS scale inside the 3x3 |
//! | `gt_scales` | `[[3]]` | normalised extents (NOCS frame, diagonal 1) |
//! | `gt_handle_visibility` | `[int or bool]` | 0 = mug handle not visible; optional, missing or empty = all visible |
//! | `pred_class_ids` | `[int]` | NOCS class ids 1..6 |
//! | `pred_RTs` | `[4x4]` | unit-scale rotation + metric translation (CV frame) |
//! | `pred_scales` | `[[3]]` | metric extents along the object axes |
//! | `pred_scores` | `[float]` | detection scores |
//!
//! Other fields (e.g. an image path) are ignored. Errors name the record index, the
//! field and, for list elements, the element index. This file is the record and its
//! checks; reading the JSON with those error locations is in `input/parse.rs`.

use super::{Error, Result};
use nalgebra::Matrix3;
use sarnet_renderer::Category;
use serde::{Deserialize, Serialize};

mod parse;
pub use parse::{load_records, parse_records};

/// A 4x4 pose as nested rows.
pub type Pose4 = [[f64; 4]; 4];

/// One image's GT and predictions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageRecord {
    /// GT NOCS class ids (1..6).
    pub gt_class_ids: Vec<u32>,
    /// GT poses: `[sR | t; 0 0 0 1]`, NOCS scale inside the 3x3.
    #[serde(rename = "gt_RTs")]
    pub gt_rts: Vec<Pose4>,
    /// GT normalised extents.
    pub gt_scales: Vec<[f64; 3]>,
    /// GT handle visibility (`false` = mug handle not visible). Same length as the GT
    /// lists after [`ImageRecord::validate`] (a missing list means all visible).
    /// Deserialises from booleans or numbers (0 = not visible).
    #[serde(default, deserialize_with = "parse::de_flags")]
    pub gt_handle_visibility: Vec<bool>,
    /// Predicted NOCS class ids (1..6).
    pub pred_class_ids: Vec<u32>,
    /// Predicted poses: `[R | t; 0 0 0 1]` with unit-scale `R` and metric `t`.
    #[serde(rename = "pred_RTs")]
    pub pred_rts: Vec<Pose4>,
    /// Predicted metric extents.
    pub pred_scales: Vec<[f64; 3]>,
    /// Detection scores.
    pub pred_scores: Vec<f64>,
}

impl ImageRecord {
    /// Checks list lengths and class ids, and fills a missing `gt_handle_visibility`
    /// with `true`. `record` is the index used in error messages.
    pub fn validate(&mut self, record: usize) -> Result<()> {
        let n_gt = self.gt_class_ids.len();
        let n_pred = self.pred_class_ids.len();
        if self.gt_handle_visibility.is_empty() {
            self.gt_handle_visibility = vec![true; n_gt];
        }
        let lens = [
            ("gt_RTs", self.gt_rts.len(), "gt_class_ids", n_gt),
            ("gt_scales", self.gt_scales.len(), "gt_class_ids", n_gt),
            ("gt_handle_visibility", self.gt_handle_visibility.len(), "gt_class_ids", n_gt),
            ("pred_RTs", self.pred_rts.len(), "pred_class_ids", n_pred),
            ("pred_scales", self.pred_scales.len(), "pred_class_ids", n_pred),
            ("pred_scores", self.pred_scores.len(), "pred_class_ids", n_pred),
        ];
        for (field, len, other, want) in lens {
            if len != want {
                return Err(Error::Field {
                    record,
                    field: field.to_string(),
                    message: format!("has {len} entries but `{other}` has {want}"),
                });
            }
        }
        for (field, poses) in [("gt_RTs", &self.gt_rts), ("pred_RTs", &self.pred_rts)] {
            for (i, p) in poses.iter().enumerate() {
                // The reference evaluator's record of a failed prediction: scored as a
                // prediction that matches nothing.
                if field == "pred_RTs" && is_failure_marker(p, &self.pred_scales[i]) {
                    continue;
                }
                if let Some(message) = pose_problem(p) {
                    return Err(Error::Field { record, field: format!("{field}[{i}]"), message });
                }
            }
        }
        for (field, scales) in [("gt_scales", &self.gt_scales), ("pred_scales", &self.pred_scales)]
        {
            for (i, s) in scales.iter().enumerate() {
                let positive = field == "pred_scales" || s.iter().all(|v| *v > 0.0);
                if !s.iter().all(|v| v.is_finite() && *v >= 0.0) || !positive {
                    return Err(Error::Field {
                        record,
                        field: format!("{field}[{i}]"),
                        message: format!(
                            "{s:?}: extents must be finite and not negative (GT extents positive)"
                        ),
                    });
                }
            }
        }
        if let Some(i) = self.pred_scores.iter().position(|s| !s.is_finite()) {
            return Err(Error::Field {
                record,
                field: format!("pred_scores[{i}]"),
                message: format!("{} is not a finite score", self.pred_scores[i]),
            });
        }
        for (field, ids) in
            [("gt_class_ids", &self.gt_class_ids), ("pred_class_ids", &self.pred_class_ids)]
        {
            if let Some((i, id)) =
                ids.iter().enumerate().find(|(_, &id)| Category::from_nocs_class_id(id).is_none())
            {
                return Err(Error::Field {
                    record,
                    field: format!("{field}[{i}]"),
                    message: format!("class id {id} is not one of 1..6"),
                });
            }
        }
        Ok(())
    }
}

/// Whether a prediction is the reference's record of a failure: an all-zero pose with
/// all-zero extents. It is kept and scored as a prediction that matches nothing (as the
/// reference scores it); any other degenerate pose is refused.
pub fn is_failure_marker(pose: &Pose4, scales: &[f64; 3]) -> bool {
    pose.iter().flatten().all(|&v| v == 0.0) && scales.iter().all(|&v| v == 0.0)
}

/// Tolerance of [`pose_problem`]'s orthogonality check (after the scale is divided out).
const POSE_ORTHOGONALITY_TOL: f64 = 1e-2;

/// Why `p` is not a pose `[sR | t; 0 0 0 1]` with s > 0 and R a rotation (what the NOCS
/// metrics assume), or None. An all-zero matrix is refused here; the one exception, a
/// prediction's failure record, is let through by the caller ([`is_failure_marker`]).
fn pose_problem(p: &Pose4) -> Option<String> {
    if p.iter().flatten().any(|v| !v.is_finite()) {
        return Some("has a non-finite entry".into());
    }
    if p.iter().flatten().all(|&v| v == 0.0) {
        return Some(
            "is all zeros (only a prediction whose extents are all zero too may be: the \
             reference's record of a failed prediction)"
                .into(),
        );
    }
    if p[3] != [0.0, 0.0, 0.0, 1.0] {
        return Some(format!("bottom row is {:?}, expected [0, 0, 0, 1]", p[3]));
    }
    let m = Matrix3::from_fn(|i, j| p[i][j]);
    let det = m.determinant();
    if !(det > 1e-12) {
        return Some(format!(
            "the 3x3 part has determinant {det:e}: a scale must be positive and a rotation \
             proper (no reflection, not degenerate)"
        ));
    }
    let scale = det.cbrt();
    let err = (m.transpose() * m / (scale * scale) - Matrix3::identity()).abs().max();
    (err > POSE_ORTHOGONALITY_TOL).then(|| {
        format!(
            "the 3x3 part is not a scaled rotation (|RᵀR − I| = {err:.4} after dividing out the \
             scale {scale:.4})"
        )
    })
}
