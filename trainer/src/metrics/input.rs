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
//! field and, for list elements, the element index.

use super::{Error, Result};
use nalgebra::Matrix3;
use sarnet_renderer::Category;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;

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
    #[serde(default, deserialize_with = "de_flags")]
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

/// Reads and parses an evaluation input file (see [`parse_records`]).
pub fn load_records(path: &Path) -> Result<Vec<ImageRecord>> {
    use sarnet_renderer::{atomic_file::without_path, input_file::read_text};
    let text =
        read_text(path).map_err(|e| crate::model::error::Error::io(path)(without_path(path, e)))?;
    parse_records(&text).map_err(|e| Error::Input { path: path.to_path_buf(), source: Box::new(e) })
}

/// Parses and validates a JSON list of [`ImageRecord`]s.
pub fn parse_records(json: &str) -> Result<Vec<ImageRecord>> {
    let top: Value = serde_json::from_str(json).map_err(|source| Error::Json { source })?;
    let Value::Array(items) = top else {
        return Err(Error::Format(format!(
            "expected a JSON list of per-image records, found {}",
            kind(&top)
        )));
    };
    items.into_iter().enumerate().map(|(i, v)| parse_record(i, v)).collect()
}

fn parse_record(record: usize, value: Value) -> Result<ImageRecord> {
    let Value::Object(mut obj) = value else {
        return Err(Error::Record {
            record,
            message: format!("expected an object, found {}", kind(&value)),
        });
    };
    let mut take = |name: &str, required: bool| -> Result<Option<Vec<Value>>> {
        match obj.remove(name) {
            None | Some(Value::Null) if !required => Ok(None),
            None => Err(Error::Field {
                record,
                field: name.to_string(),
                message: "missing".to_string(),
            }),
            Some(Value::Array(a)) => Ok(Some(a)),
            Some(other) => Err(Error::Field {
                record,
                field: name.to_string(),
                message: format!("expected a list, found {}", kind(&other)),
            }),
        }
    };
    let mut list = |name: &'static str| take(name, true).map(|v| (name, v.unwrap_or_default()));
    let gt_ids = list("gt_class_ids")?;
    let gt_rts = list("gt_RTs")?;
    let gt_scales = list("gt_scales")?;
    let pred_ids = list("pred_class_ids")?;
    let pred_rts = list("pred_RTs")?;
    let pred_scales = list("pred_scales")?;
    let pred_scores = list("pred_scores")?;
    let vis = take("gt_handle_visibility", false)?;
    if vis.as_ref().is_some_and(|v| v.is_empty()) && !gt_ids.1.is_empty() {
        return Err(Error::Field {
            record,
            field: "gt_handle_visibility".to_string(),
            message: format!(
                "is an empty list for {} GT instances; give one flag each, or leave the field out \
                 (all handles visible)",
                gt_ids.1.len()
            ),
        });
    }
    let vis = vis.unwrap_or_default();

    let mut rec = ImageRecord {
        gt_class_ids: elements(record, gt_ids)?,
        gt_rts: elements(record, gt_rts)?,
        gt_scales: elements(record, gt_scales)?,
        gt_handle_visibility: vis
            .into_iter()
            .enumerate()
            .map(|(i, v)| flag(record, i, v))
            .collect::<Result<_>>()?,
        pred_class_ids: elements(record, pred_ids)?,
        pred_rts: elements(record, pred_rts)?,
        pred_scales: elements(record, pred_scales)?,
        pred_scores: elements(record, pred_scores)?,
    };
    rec.validate(record)?;
    Ok(rec)
}

fn elements<T: for<'de> Deserialize<'de>>(
    record: usize,
    (name, values): (&str, Vec<Value>),
) -> Result<Vec<T>> {
    values
        .into_iter()
        .enumerate()
        .map(|(i, v)| {
            serde_json::from_value(v).map_err(|e| Error::Field {
                record,
                field: format!("{name}[{i}]"),
                message: e.to_string(),
            })
        })
        .collect()
}

fn flag(record: usize, i: usize, v: Value) -> Result<bool> {
    match v {
        Value::Bool(b) => Ok(b),
        Value::Number(n) if n.as_f64().is_some() => Ok(n.as_f64() != Some(0.0)),
        other => Err(Error::Field {
            record,
            field: format!("gt_handle_visibility[{i}]"),
            message: format!("expected 0/1 or a boolean, found {}", kind(&other)),
        }),
    }
}

fn de_flags<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Vec<bool>, D::Error> {
    let values = Option::<Vec<Value>>::deserialize(d)?.unwrap_or_default();
    values
        .into_iter()
        .enumerate()
        .map(|(i, v)| flag(0, i, v).map_err(|e| serde::de::Error::custom(e.to_string())))
        .collect()
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ID: &str = "[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]";

    fn record(extra: &str) -> String {
        format!(
            r#"{{"gt_class_ids":[6],"gt_RTs":[{ID}],"gt_scales":[[1,1,1]],{extra}
               "pred_class_ids":[6],"pred_RTs":[{ID}],"pred_scales":[[0.1,0.1,0.1]],"pred_scores":[0.9]}}"#
        )
    }

    #[test]
    fn parses_records_and_defaults_visibility() {
        let json = format!("[{}, {}]", record(r#""gt_handle_visibility":[0],"#), record(""));
        let recs = parse_records(&json).unwrap();
        assert_eq!(recs.len(), 2);
        assert_eq!(recs[0].gt_handle_visibility, vec![false]);
        assert_eq!(recs[1].gt_handle_visibility, vec![true]);
        assert_eq!(recs[0].gt_rts[0][3], [0.0, 0.0, 0.0, 1.0]);
        let vis_bool = format!("[{}]", record(r#""gt_handle_visibility":[true],"#));
        assert_eq!(parse_records(&vis_bool).unwrap()[0].gt_handle_visibility, vec![true]);
        // Plain serde accepts 0/1 too.
        let direct: ImageRecord =
            serde_json::from_str(&record(r#""gt_handle_visibility":[0],"#)).unwrap();
        assert_eq!(direct.gt_handle_visibility, vec![false]);
    }

    #[test]
    fn errors_name_record_and_field() {
        let bad_rt = format!(
            "[{}, {}]",
            record(""),
            record("").replace(r#""gt_RTs":[[[1,0,0,0],"#, r#""gt_RTs":[[[1,0,0],"#)
        );
        let msg = parse_records(&bad_rt).unwrap_err().to_string();
        assert!(msg.contains("record 1") && msg.contains("gt_RTs[0]"), "{msg}");

        let missing = format!("[{}]", record("").replace(r#""pred_scores":[0.9]"#, r#""x":1"#));
        let msg = parse_records(&missing).unwrap_err().to_string();
        assert!(
            msg.contains("record 0") && msg.contains("pred_scores") && msg.contains("missing"),
            "{msg}"
        );

        let bad_class = format!(
            "[{}]",
            record("").replace(r#""pred_class_ids":[6]"#, r#""pred_class_ids":[7]"#)
        );
        let msg = parse_records(&bad_class).unwrap_err().to_string();
        assert!(msg.contains("pred_class_ids[0]"), "{msg}");

        let bad_len = format!(
            "[{}]",
            record("").replace(r#""pred_scores":[0.9]"#, r#""pred_scores":[0.9, 0.1]"#)
        );
        let msg = parse_records(&bad_len).unwrap_err().to_string();
        assert!(msg.contains("pred_scores") && msg.contains("2 entries"), "{msg}");

        assert!(parse_records("{}").unwrap_err().to_string().contains("list"));
        assert!(parse_records("[1]").unwrap_err().to_string().contains("record 0"));
        assert!(parse_records("[").is_err());
    }

    /// Degenerate poses, scales and flags are refused by field (#12 rows).
    #[test]
    fn degenerate_poses_and_scales_are_refused() {
        let pred = |rt: &str| {
            format!(
                "[{}]",
                record("")
                    .replace(&format!(r#""pred_RTs":[{ID}]"#), &format!(r#""pred_RTs":[{rt}]"#))
            )
        };
        let cases = [
            (pred("[[0,0,0,0],[0,0,0,0],[0,0,0,0],[0,0,0,0]]"), "pred_RTs[0]", "all zeros"),
            (
                format!(
                    "[{}]",
                    record("").replace(
                        &format!(r#""gt_RTs":[{ID}]"#),
                        r#""gt_RTs":[[[0,0,0,0],[0,0,0,0],[0,0,0,0],[0,0,0,0]]]"#
                    )
                ),
                "gt_RTs[0]",
                "all zeros",
            ),
            (pred("[[-1,0,0,0],[0,-1,0,0],[0,0,-1,0],[0,0,0,1]]"), "pred_RTs[0]", "determinant -1"),
            (
                pred("[[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]"),
                "pred_RTs[0]",
                "not a scaled rotation",
            ),
            (pred("[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,1,1]]"), "pred_RTs[0]", "bottom row"),
            (
                format!(
                    "[{}]",
                    record("").replace(r#""gt_scales":[[1,1,1]]"#, r#""gt_scales":[[1,0,1]]"#)
                ),
                "gt_scales[0]",
                "finite and not negative",
            ),
            (
                format!("[{}]", record("").replace("[[0.1,0.1,0.1]]", "[[0.1,-0.1,0.1]]")),
                "pred_scales[0]",
                "not negative",
            ),
            (
                format!("[{}]", record(r#""gt_handle_visibility":[],"#)),
                "gt_handle_visibility",
                "empty list",
            ),
        ];
        for (json, field, needle) in cases {
            let msg = parse_records(&json).unwrap_err().to_string();
            assert!(
                msg.contains("record 0") && msg.contains(field) && msg.contains(needle),
                "{msg}"
            );
        }
        // The reference's failure record (zero pose, zero extents) is read.
        let failed = pred("[[0,0,0,0],[0,0,0,0],[0,0,0,0],[0,0,0,0]]")
            .replace("[[0.1,0.1,0.1]]", "[[0,0,0]]");
        assert_eq!(parse_records(&failed).unwrap().len(), 1);
        // A scaled GT rotation is a pose.
        let scaled = record("").replace(
            &format!(r#""gt_RTs":[{ID}]"#),
            r#""gt_RTs":[[[0,-0.3,0,0],[0.3,0,0,0],[0,0,0.3,1],[0,0,0,1]]]"#,
        );
        assert_eq!(parse_records(&format!("[{scaled}]")).unwrap().len(), 1);
    }
}
