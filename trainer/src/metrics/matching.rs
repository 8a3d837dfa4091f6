//! Greedy IoU matching (spec §5.4) and pose matching (spec §5.6) within one image and
//! one class.
//!
//! Both take predictions **already in descending score order** (see
//! [`super::ap::score_order`]) and return, per threshold, the GT index matched by each
//! prediction and the prediction index matched by each GT (`None` = unmatched). The
//! evaluator calls them per class, so the reference's class-equality test is always true
//! and is not repeated here.

use super::errors::PoseError;

/// Matches of one threshold: `pred[i]` is the GT matched by prediction i, `gt[j]` the
/// prediction matched by GT j.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Matches {
    /// Per prediction (score order): the matched GT index.
    pub pred: Vec<Option<usize>>,
    /// Per GT: the matched prediction index (in score order).
    pub gt: Vec<Option<usize>>,
}

impl Matches {
    fn new(num_pred: usize, num_gt: usize) -> Self {
        Self {
            pred: vec![None; num_pred],
            gt: vec![None; num_gt],
        }
    }
}

/// IoU matching (spec §5.4) for each threshold τ of `thresholds`.
///
/// `overlaps[i][j]` is the IoU of prediction i (score order) with GT j, stored as `f32`
/// like the reference (so an IoU within f32 rounding of τ compares as equal). For each
/// prediction in turn the GTs are visited by descending IoU (ties: lower index first),
/// GTs with IoU < 0 (no pose) or NaN are dropped up front, then:
/// already-matched GTs are skipped, the scan **stops** at the first IoU < τ, and a match
/// needs IoU **> τ** strictly (an IoU equal to τ moves on to the next GT).
pub fn iou_matches(overlaps: &[Vec<f32>], num_gt: usize, thresholds: &[f64]) -> Vec<Matches> {
    let orders: Vec<Vec<usize>> = overlaps
        .iter()
        .map(|row| {
            let mut js: Vec<usize> = (0..num_gt).filter(|&j| row[j] >= 0.0).collect();
            js.sort_by(|&a, &b| row[b].total_cmp(&row[a]));
            js
        })
        .collect();
    thresholds
        .iter()
        .map(|&tau| {
            let mut m = Matches::new(overlaps.len(), num_gt);
            for (i, order) in orders.iter().enumerate() {
                for &j in order {
                    if m.gt[j].is_some() {
                        continue;
                    }
                    let iou = f64::from(overlaps[i][j]);
                    if iou < tau {
                        break;
                    }
                    if iou > tau {
                        m.gt[j] = Some(i);
                        m.pred[i] = Some(j);
                        break;
                    }
                }
            }
            m
        })
        .collect()
}

/// Pose matching (spec §5.6) for every (degree, cm) threshold pair; the result is
/// indexed `[degree index][cm index]`.
///
/// `errors[i][j]` is the error of prediction i (score order) against GT j. For each
/// prediction the GTs are visited in ascending `degrees + cm` (ties: lower index
/// first); matched GTs are skipped, and a GT qualifies when `degrees ≤ D` and `cm ≤ C`.
/// A GT that does not qualify is passed over (`continue`), not a stop.
pub fn pose_matches(
    errors: &[Vec<PoseError>],
    num_gt: usize,
    degree_thresholds: &[f64],
    cm_thresholds: &[f64],
) -> Vec<Vec<Matches>> {
    let orders: Vec<Vec<usize>> = errors
        .iter()
        .map(|row| {
            let mut js: Vec<usize> = (0..num_gt).collect();
            js.sort_by(|&a, &b| {
                (row[a].degrees + row[a].cm).total_cmp(&(row[b].degrees + row[b].cm))
            });
            js
        })
        .collect();
    degree_thresholds
        .iter()
        .map(|&max_deg| {
            cm_thresholds
                .iter()
                .map(|&max_cm| {
                    let mut m = Matches::new(errors.len(), num_gt);
                    for (i, order) in orders.iter().enumerate() {
                        for &j in order {
                            if m.gt[j].is_some() {
                                continue;
                            }
                            let e = errors[i][j];
                            if !(e.degrees <= max_deg && e.cm <= max_cm) {
                                continue;
                            }
                            m.gt[j] = Some(i);
                            m.pred[i] = Some(j);
                            break;
                        }
                    }
                    m
                })
                .collect()
        })
        .collect()
}
