//! The gap cut: after the segmenter, drop the points beyond the first empty shell around the
//! cloud. The paper's pipeline (spec §4) has no such stage; the README's "Evaluation and
//! prediction" gives this deviation with its figures. It is here because a segmenter keeps a
//! few points it should not, and a few far ones are enough to wreck both normalisations: the
//! second one's radius grows with the farthest point, so the object shrinks in SAR-Net's
//! input and its size and centre follow.
//!
//! The rule: `c` is the coordinate-wise median of the points and `d_i = |p_i − c|`; with the
//! distances sorted, `m` is the median one. Going outwards from the median, the first step
//! between consecutive distances wider than [`GAP_RATIO`] · `m` is a shell that holds no
//! point, and every point beyond it goes. A visible surface fills its distances densely, so
//! a clean silhouette, elongated or not, has no such shell and keeps every point; at least
//! half the points are always kept. Deterministic, and `O(n log n)`.
//!
//! The ratio was chosen on the demo's training set (1,000 instances, simulated detector
//! masks, the demo's SAR-Net): within 10° and 5 cm, 61.0 % without the cut, 67.2 / 66.9 /
//! 66.1 / 65.6 % at ratios 0.35 / 0.5 / 0.75 / 1.0 with a segmenter trained for 34 min. On
//! the detector masks' true object points (a perfect segmenter's output) 0.35 trimmed 12 of
//! those 1,000 instances and 0.5 trimmed 7.

use nalgebra::Vector3;

/// Width of the empty shell that cuts, as a share of the median distance from the median.
pub const GAP_RATIO: f64 = 0.5;

/// Which points of `points` the gap cut keeps (all of them for fewer than two points).
pub fn gap_cut_inliers(points: &[Vector3<f64>], ratio: f64) -> Vec<bool> {
    let n = points.len();
    if n < 2 {
        return vec![true; n];
    }
    let median_of = |k: usize| {
        let mut v: Vec<f64> = points.iter().map(|p| p[k]).collect();
        let (_, m, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
        *m
    };
    let centre = Vector3::new(median_of(0), median_of(1), median_of(2));
    let distances: Vec<f64> = points.iter().map(|p| (p - centre).norm()).collect();
    let mut sorted = distances.clone();
    sorted.sort_by(f64::total_cmp);
    let gap = ratio * sorted[n / 2];
    if gap <= 0.0 {
        // Half the points or more sit on the median: no scale to measure a gap by.
        return vec![true; n];
    }
    let limit =
        sorted[n / 2..].windows(2).find(|w| w[1] - w[0] > gap).map_or(f64::INFINITY, |w| w[0]);
    distances.iter().map(|&d| d <= limit).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The visible half of a cylinder of radius 3 cm and length `length`, on a 1 mm grid of
    /// arc and height.
    fn half_cylinder(length: f64) -> Vec<Vector3<f64>> {
        let (r, steps) = (0.03, (length / 0.001) as usize);
        let arcs = (std::f64::consts::PI * r / 0.001) as usize;
        (0..steps)
            .flat_map(|i| {
                (0..arcs).map(move |j| {
                    let a = std::f64::consts::PI * j as f64 / arcs as f64;
                    Vector3::new(r * a.cos(), i as f64 * 0.001, r * a.sin())
                })
            })
            .collect()
    }

    #[test]
    fn clean_surfaces_keep_every_point() {
        // A bottle seen from the side is 4 to 8 times as long as it is wide.
        for length in [0.05, 0.12, 0.25] {
            let cloud = half_cylinder(length);
            let kept = gap_cut_inliers(&cloud, GAP_RATIO);
            assert_eq!(kept.iter().filter(|&&k| k).count(), cloud.len(), "length {length}");
        }
    }

    #[test]
    fn far_points_beyond_an_empty_shell_go() {
        let mut cloud = half_cylinder(0.12);
        let n = cloud.len();
        // Five background points 40 cm behind, and one 2 cm past the surface, which stays.
        cloud.extend((0..5).map(|i| Vector3::new(0.01 * i as f64, 0.06, 0.45)));
        cloud.push(Vector3::new(0.0, 0.06, 0.05));
        let kept = gap_cut_inliers(&cloud, GAP_RATIO);
        assert_eq!(kept.iter().filter(|&&k| k).count(), n + 1);
        assert!(kept[..n].iter().all(|&k| k) && kept[n + 5]);
        assert!(kept[n..n + 5].iter().all(|&k| !k));
    }

    #[test]
    fn degenerate_clouds_are_kept_whole() {
        assert!(gap_cut_inliers(&[], GAP_RATIO).is_empty());
        assert_eq!(gap_cut_inliers(&[Vector3::zeros()], GAP_RATIO), vec![true]);
        let mut same = vec![Vector3::new(1.0, 2.0, 3.0); 10];
        same.push(Vector3::new(5.0, 2.0, 3.0));
        assert_eq!(gap_cut_inliers(&same, GAP_RATIO), vec![true; 11]);
    }
}
