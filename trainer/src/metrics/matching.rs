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

/// What the greedy scan does with one (prediction, GT) candidate.
enum Step {
    /// Match them and go on to the next prediction.
    Take,
    /// Try this prediction's next GT.
    Pass,
    /// Give up on this prediction.
    Stop,
}

impl Matches {
    /// The greedy scan both matchings share: each prediction in turn visits
    /// its GTs in `orders[i]`, skipping GTs already matched, and `step`
    /// decides on the others.
    fn greedy(orders: &[Vec<usize>], num_gt: usize, step: impl Fn(usize, usize) -> Step) -> Self {
        let mut m = Self { pred: vec![None; orders.len()], gt: vec![None; num_gt] };
        for (i, order) in orders.iter().enumerate() {
            for &j in order {
                if m.gt[j].is_some() {
                    continue;
                }
                match step(i, j) {
                    Step::Take => {
                        m.gt[j] = Some(i);
                        m.pred[i] = Some(j);
                        break;
                    }
                    Step::Pass => {}
                    Step::Stop => break,
                }
            }
        }
        m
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
            Matches::greedy(&orders, num_gt, |i, j| {
                let iou = f64::from(overlaps[i][j]);
                if iou < tau {
                    Step::Stop
                } else if iou > tau {
                    Step::Take
                } else {
                    Step::Pass
                }
            })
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
                    Matches::greedy(&orders, num_gt, |i, j| {
                        let e = errors[i][j];
                        if e.degrees <= max_deg && e.cm <= max_cm {
                            Step::Take
                        } else {
                            Step::Pass
                        }
                    })
                })
                .collect()
        })
        .collect()
}
