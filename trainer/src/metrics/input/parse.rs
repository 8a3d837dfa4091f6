//! Reading the evaluation input: the JSON list parsed record by record and field by
//! field, so that every error names the record, the field and the element.

use super::super::{Error, Result};
use super::ImageRecord;
use serde::Deserialize;
use serde_json::Value;
use std::path::Path;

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

pub(super) fn de_flags<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Vec<bool>, D::Error> {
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
