//! Summary statistics of absolute depth differences.

use serde::{Deserialize, Serialize};

/// Mean, median, 99th percentile and maximum of a set of values (here
/// absolute depth differences in millimetres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DiffStats {
    pub mean: f64,
    pub median: f64,
    pub p99: f64,
    pub max: f64,
}

impl DiffStats {
    /// Statistics of `values` (reordered in place); None when empty.
    /// Percentiles interpolate linearly between order statistics (the
    /// default of numpy's `percentile`): the q-th percentile of n sorted
    /// values sits at rank q/100 · (n − 1).
    pub fn of(values: &mut [f64]) -> Option<DiffStats> {
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        Some(DiffStats {
            mean,
            median: percentile_sorted(values, 50.0),
            p99: percentile_sorted(values, 99.0),
            max: values[values.len() - 1],
        })
    }
}

/// The q-th percentile (0..=100) of sorted, non-empty values.
fn percentile_sorted(sorted: &[f64], q: f64) -> f64 {
    let rank = q / 100.0 * (sorted.len() - 1) as f64;
    let lo = rank.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    let t = rank - lo as f64;
    sorted[lo] + (sorted[hi] - sorted[lo]) * t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_like_numpy() {
        // numpy: np.percentile([0..=100], 99) = 99; of [1, 2, 3, 4] median 2.5,
        // p99 = 3.97.
        let mut v: Vec<f64> = (0..=100).rev().map(f64::from).collect();
        let s = DiffStats::of(&mut v).unwrap();
        assert_eq!((s.mean, s.median, s.p99, s.max), (50.0, 50.0, 99.0, 100.0));
        let s = DiffStats::of(&mut [4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!(s.median, 2.5);
        assert!((s.p99 - 3.97).abs() < 1e-12);
        assert_eq!(DiffStats::of(&mut [7.0]).unwrap().p99, 7.0);
        assert!(DiffStats::of(&mut []).is_none());
    }
}
