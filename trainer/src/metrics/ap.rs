//! VOC all-point average precision and accuracy (spec §5.7).

/// Indices of `scores` in descending score order; ties keep their input order (a stable
/// sort; the reference's numpy `argsort()[::-1]` has no defined tie order).
pub fn score_order(scores: &[f64]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..scores.len()).collect();
    idx.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]));
    idx
}

/// VOC all-point AP of predictions already in descending score order
/// (`matched[k]` = the k-th best prediction is a true positive) against `num_gt` GTs.
///
/// precision_k = TP_k/k and recall_k = TP_k/#GT are padded to `[0, …, 0]` and
/// `[0, …, 1]`, precision is made non-increasing from the right, and
/// AP = Σ (r_i − r_{i−1})·p_i over the indices where recall changes.
///
/// With no GT the recall is undefined: `None` if there are predictions, and `Some(0.0)`
/// for no predictions at all (the reference's padding gives exactly 0 there).
pub fn average_precision(matched: &[bool], num_gt: usize) -> Option<f64> {
    if num_gt == 0 && !matched.is_empty() {
        return None;
    }
    let n = matched.len();
    let mut precision = Vec::with_capacity(n + 2);
    let mut recall = Vec::with_capacity(n + 2);
    precision.push(0.0);
    recall.push(0.0);
    let mut tp = 0usize;
    for (k, &m) in matched.iter().enumerate() {
        tp += m as usize;
        precision.push(tp as f64 / (k + 1) as f64);
        recall.push(tp as f64 / num_gt as f64);
    }
    precision.push(0.0);
    recall.push(1.0);
    for i in (0..precision.len() - 1).rev() {
        precision[i] = precision[i].max(precision[i + 1]);
    }
    Some(
        (1..recall.len())
            .filter(|&i| recall[i] != recall[i - 1])
            .map(|i| (recall[i] - recall[i - 1]) * precision[i])
            .sum(),
    )
}

/// Accuracy = matched predictions / predictions (an unranked precision); `None` for no
/// predictions.
pub fn accuracy(matched: &[bool]) -> Option<f64> {
    (!matched.is_empty())
        .then(|| matched.iter().filter(|&&m| m).count() as f64 / matched.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_ranking() {
        // 3 GTs; predictions by score: TP, FP, TP, FP.
        // precision 1, 1/2, 2/3, 1/2; recall 1/3, 1/3, 2/3, 2/3.
        // Padded p = [0, 1, .5, .667, .5, 0], r = [0, 1/3, 1/3, 2/3, 2/3, 1];
        // right running max p = [1, 1, .667, .667, .5, 0].
        // Recall changes at i = 1, 3, 5: AP = 1/3·1 + 1/3·2/3 + 1/3·0 = 5/9.
        let ap = average_precision(&[true, false, true, false], 3).unwrap();
        assert!((ap - 5.0 / 9.0).abs() < 1e-12, "{ap}");
        assert_eq!(accuracy(&[true, false, true, false]), Some(0.5));
        assert_eq!(average_precision(&[true, true], 2), Some(1.0));
        assert_eq!(average_precision(&[], 4), Some(0.0));
        assert_eq!(average_precision(&[], 0), Some(0.0));
        assert_eq!(average_precision(&[false], 0), None);
        assert_eq!(accuracy(&[]), None);
        assert_eq!(score_order(&[0.1, 0.9, 0.5, 0.9]), vec![1, 3, 2, 0]);
    }
}
