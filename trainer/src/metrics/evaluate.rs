//! Per-class aggregation of the NOCS evaluation (spec §5.2–§5.7).
//!
//! For every image and class: predictions are put in score order, the IoU matrix is
//! built with [`evaluation_iou`] (stored as f32), IoU matching runs at every IoU
//! threshold, and, with [`EvalOptions::use_matches_for_pose`], only the predictions and
//! GTs matched at IoU > [`EvalOptions::iou_pose_threshold`] enter pose matching. Match
//! flags and scores are then concatenated over images and scored per class with
//! [`average_precision`] and [`accuracy`]; "mean" is the plain average over classes.
//!
//! Classes with no GT in the whole input: the reference yields NaN there. Here such a
//! class has no curves (reported as `null`) and is left out of the mean. A class with GT
//! but nothing to score for an accuracy (no predictions, or none matched at IoU > 0.1
//! for pose accuracy) gets accuracy 0, and AP 0 when nothing was predicted, so a method
//! that misses a class is not rewarded by a smaller mean.

use super::ap::{accuracy, average_precision, score_order};
use super::boxes::{evaluation_iou, IouMode};
use super::errors::{pose_error, PoseError};
use super::input::{is_failure_marker, load_records, ImageRecord, Pose4};
use super::matching::{iou_matches, pose_matches};
use super::{Error, Result, Thresholds};
use nalgebra::Matrix4;
use sarnet_renderer::Category;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Evaluation settings. [`Default`] is SAR-Net's protocol.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EvalOptions {
    /// Fixed (SAR-Net, default) or the original NOCS IoU (`nocs_iou`).
    pub iou_mode: IouMode,
    /// IoU above which predictions and GTs enter pose matching (0.1).
    pub iou_pose_threshold: f64,
    /// Restrict pose matching to IoU-matched pairs (true, the NOCS protocol).
    pub use_matches_for_pose: bool,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self { iou_mode: IouMode::Fixed, iou_pose_threshold: 0.1, use_matches_for_pose: true }
    }
}

/// AP and accuracy curves of one class (or the mean), as fractions in `[0, 1]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Curves {
    /// AP per IoU threshold.
    pub iou_ap: Vec<f64>,
    /// Accuracy per IoU threshold.
    pub iou_acc: Vec<f64>,
    /// AP per `[degree index][cm index]`.
    pub pose_ap: Vec<Vec<f64>>,
    /// Accuracy per `[degree index][cm index]`.
    pub pose_acc: Vec<Vec<f64>>,
}

/// The result of one class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassResult {
    /// The class.
    pub class: Category,
    /// GT instances (the IoU recall denominator).
    pub num_gt: usize,
    /// Predictions.
    pub num_pred: usize,
    /// GTs entering pose matching (the pose recall denominator).
    pub num_pose_gt: usize,
    /// Predictions entering pose matching.
    pub num_pose_pred: usize,
    /// `None` when the class has no GT in the input.
    pub curves: Option<Curves>,
}

/// The full evaluation: per-class curves and their mean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalResult {
    /// Options used.
    pub options: EvalOptions,
    /// Thresholds the curves are indexed by.
    pub thresholds: Thresholds,
    /// One entry per class, in [`Category::ALL`] order.
    pub classes: Vec<ClassResult>,
    /// Mean over the classes that have curves; `None` if none has.
    pub mean: Option<Curves>,
    /// Number of image records evaluated.
    pub num_images: usize,
}

impl EvalResult {
    /// The result of one class.
    pub fn class(&self, class: Category) -> &ClassResult {
        &self.classes[class.index()]
    }

    /// Curves of a class, or of the mean for `None`.
    pub fn curves(&self, class: Option<Category>) -> Option<&Curves> {
        match class {
            Some(c) => self.class(c).curves.as_ref(),
            None => self.mean.as_ref(),
        }
    }
}

/// Reads `input` (see [`super::input`]) and evaluates it.
pub fn evaluate_file(input: &Path, opts: &EvalOptions) -> Result<EvalResult> {
    let records = load_records(input)?;
    evaluate(&records, opts)
}

/// Evaluates validated records (see [`ImageRecord::validate`]).
pub fn evaluate(records: &[ImageRecord], opts: &EvalOptions) -> Result<EvalResult> {
    let thresholds = Thresholds::nocs();
    let mut accs: Vec<ClassAcc> =
        Category::ALL.iter().map(|_| ClassAcc::new(&thresholds)).collect();
    for (r, rec) in records.iter().enumerate() {
        check_lengths(r, rec)?;
        for class in Category::ALL {
            accumulate(r, rec, class, opts, &thresholds, &mut accs[class.index()])?;
        }
    }
    let classes: Vec<ClassResult> = Category::ALL
        .iter()
        .zip(accs)
        .map(|(&class, acc)| acc.finish(class, &thresholds))
        .collect();
    let mean = mean_curves(classes.iter().filter_map(|c| c.curves.as_ref()));
    Ok(EvalResult { options: *opts, thresholds, classes, mean, num_images: records.len() })
}

/// Match flags and scores of one class, concatenated over images.
struct ClassAcc {
    num_gt: usize,
    scores: Vec<f64>,
    /// `[IoU threshold][prediction]`.
    iou_matched: Vec<Vec<bool>>,
    num_pose_gt: usize,
    pose_scores: Vec<f64>,
    /// `[degree index · n_cm + cm index][prediction]`.
    pose_matched: Vec<Vec<bool>>,
}

impl ClassAcc {
    fn new(t: &Thresholds) -> Self {
        Self {
            num_gt: 0,
            scores: Vec::new(),
            iou_matched: vec![Vec::new(); t.iou.len()],
            num_pose_gt: 0,
            pose_scores: Vec::new(),
            pose_matched: vec![Vec::new(); t.degrees.len() * t.cm.len()],
        }
    }

    fn finish(self, class: Category, t: &Thresholds) -> ClassResult {
        let curves = (self.num_gt > 0).then(|| {
            let score = |order: &[usize], flags: &[bool], num_gt: usize| {
                let sorted: Vec<bool> = order.iter().map(|&k| flags[k]).collect();
                (
                    average_precision(&sorted, num_gt).unwrap_or(0.0),
                    accuracy(&sorted).unwrap_or(0.0),
                )
            };
            let order = score_order(&self.scores);
            let (iou_ap, iou_acc) =
                self.iou_matched.iter().map(|f| score(&order, f, self.num_gt)).unzip();
            let order = score_order(&self.pose_scores);
            let n_cm = t.cm.len();
            let (mut pose_ap, mut pose_acc) = (Vec::new(), Vec::new());
            for d in 0..t.degrees.len() {
                let (ap, acc): (Vec<f64>, Vec<f64>) = (0..n_cm)
                    .map(|c| score(&order, &self.pose_matched[d * n_cm + c], self.num_pose_gt))
                    .unzip();
                pose_ap.push(ap);
                pose_acc.push(acc);
            }
            Curves { iou_ap, iou_acc, pose_ap, pose_acc }
        });
        ClassResult {
            class,
            num_gt: self.num_gt,
            num_pred: self.scores.len(),
            num_pose_gt: self.num_pose_gt,
            num_pose_pred: self.pose_scores.len(),
            curves,
        }
    }
}

fn check_lengths(r: usize, rec: &ImageRecord) -> Result<()> {
    let n_gt = rec.gt_class_ids.len();
    let n_pred = rec.pred_class_ids.len();
    let ok = rec.gt_rts.len() == n_gt
        && rec.gt_scales.len() == n_gt
        && rec.gt_handle_visibility.len() == n_gt
        && rec.pred_rts.len() == n_pred
        && rec.pred_scales.len() == n_pred
        && rec.pred_scores.len() == n_pred;
    if ok {
        Ok(())
    } else {
        Err(Error::Record {
            record: r,
            message: "list lengths differ (call ImageRecord::validate first)".to_string(),
        })
    }
}

fn matrix(p: &Pose4) -> Matrix4<f64> {
    Matrix4::from_fn(|r, c| p[r][c])
}

fn accumulate(
    r: usize,
    rec: &ImageRecord,
    class: Category,
    opts: &EvalOptions,
    t: &Thresholds,
    acc: &mut ClassAcc,
) -> Result<()> {
    let id = class.nocs_class_id();
    let gts: Vec<usize> =
        (0..rec.gt_class_ids.len()).filter(|&j| rec.gt_class_ids[j] == id).collect();
    let preds_unsorted: Vec<usize> =
        (0..rec.pred_class_ids.len()).filter(|&i| rec.pred_class_ids[i] == id).collect();
    let scores: Vec<f64> = preds_unsorted.iter().map(|&i| rec.pred_scores[i]).collect();
    let preds: Vec<usize> = score_order(&scores).into_iter().map(|k| preds_unsorted[k]).collect();
    acc.num_gt += gts.len();

    let gt_pose: Vec<Matrix4<f64>> = gts.iter().map(|&j| matrix(&rec.gt_rts[j])).collect();
    let pred_pose: Vec<Matrix4<f64>> = preds.iter().map(|&i| matrix(&rec.pred_rts[i])).collect();
    let symmetric: Vec<bool> =
        gts.iter().map(|&j| class.is_y_symmetric_instance(rec.gt_handle_visibility[j])).collect();
    let overlaps: Vec<Vec<f32>> = preds
        .iter()
        .enumerate()
        .map(|(a, &i)| {
            gts.iter()
                .enumerate()
                .map(|(b, &j)| {
                    evaluation_iou(
                        &pred_pose[a],
                        &rec.pred_scales[i],
                        &gt_pose[b],
                        &rec.gt_scales[j],
                        symmetric[b],
                        opts.iou_mode,
                    ) as f32
                })
                .collect()
        })
        .collect();

    let iou = iou_matches(&overlaps, gts.len(), &t.iou);
    for (k, m) in iou.iter().enumerate() {
        acc.iou_matched[k].extend(m.pred.iter().map(Option::is_some));
    }
    acc.scores.extend(preds.iter().map(|&i| rec.pred_scores[i]));

    // Pose matching set.
    let (keep_pred, keep_gt): (Vec<usize>, Vec<usize>) = if opts.use_matches_for_pose {
        let m = iou_matches(&overlaps, gts.len(), &[opts.iou_pose_threshold]).remove(0);
        (
            (0..preds.len()).filter(|&a| m.pred[a].is_some()).collect(),
            (0..gts.len()).filter(|&b| m.gt[b].is_some()).collect(),
        )
    } else {
        ((0..preds.len()).collect(), (0..gts.len()).collect())
    };
    acc.num_pose_gt += keep_gt.len();
    acc.pose_scores.extend(keep_pred.iter().map(|&a| rec.pred_scores[preds[a]]));
    let mut errors: Vec<Vec<PoseError>> = Vec::with_capacity(keep_pred.len());
    for &a in &keep_pred {
        let mut row = Vec::with_capacity(keep_gt.len());
        for &b in &keep_gt {
            let i = preds[a];
            let e = if is_failure_marker(&rec.pred_rts[i], &rec.pred_scales[i]) {
                // Matches no threshold (NaN never compares true).
                PoseError { degrees: f64::NAN, cm: f64::NAN }
            } else {
                pose_error(&pred_pose[a], &gt_pose[b], symmetric[b])
                    .map_err(|source| Error::Pose { record: r, pred: i, gt: gts[b], source })?
            };
            row.push(e);
        }
        errors.push(row);
    }
    let pose = pose_matches(&errors, keep_gt.len(), &t.degrees, &t.cm);
    let n_cm = t.cm.len();
    for (d, per_cm) in pose.iter().enumerate() {
        for (c, m) in per_cm.iter().enumerate() {
            acc.pose_matched[d * n_cm + c].extend(m.pred.iter().map(Option::is_some));
        }
    }
    Ok(())
}

fn mean_curves<'a>(curves: impl Iterator<Item = &'a Curves>) -> Option<Curves> {
    let all: Vec<&Curves> = curves.collect();
    let first = *all.first()?;
    let n = all.len() as f64;
    let mean1 = |get: &dyn Fn(&Curves) -> &Vec<f64>| -> Vec<f64> {
        (0..get(first).len()).map(|k| all.iter().map(|c| get(c)[k]).sum::<f64>() / n).collect()
    };
    let mean2 = |get: &dyn Fn(&Curves) -> &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
        (0..get(first).len())
            .map(|d| {
                (0..get(first)[d].len())
                    .map(|c| all.iter().map(|x| get(x)[d][c]).sum::<f64>() / n)
                    .collect()
            })
            .collect()
    };
    Some(Curves {
        iou_ap: mean1(&|c| &c.iou_ap),
        iou_acc: mean1(&|c| &c.iou_acc),
        pose_ap: mean2(&|c| &c.pose_ap),
        pose_acc: mean2(&|c| &c.pose_acc),
    })
}
