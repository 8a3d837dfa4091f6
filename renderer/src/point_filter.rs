//! Statistical outlier removal as open3d's `remove_statistical_outlier(nb_neighbors = 50,
//! std_ratio = 1.0)`, which the reference applies to real data after segmentation (spec §4
//! step 6). The dataset builder applies the same filter to the training clouds of builds
//! with a sensor model, so that training and prediction see the same kind of cloud: one
//! definition here, used by both.
//!
//! open3d's rule, reproduced: for each point the mean Euclidean distance to its `k` nearest
//! points, the point itself counted among them (its k-d tree search returns it at distance
//! 0; fewer than `k` points give all of them); over the points whose mean is positive, the
//! mean `m` and the sample standard deviation `σ` (divided by n − 1) of those means; a point
//! is kept when its mean is positive and below `m + ratio · σ`. Distances are in f64, as
//! open3d's points are; the neighbours come from a k-d tree (kiddo).

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::num::NonZero;

/// Neighbours of open3d's call in the reference (`nb_neighbors`).
pub const OUTLIER_NEIGHBOURS: usize = 50;
/// Standard deviations above the mean (`std_ratio`).
pub const OUTLIER_STD_RATIO: f64 = 1.0;

/// Which points of `points` the filter keeps.
pub fn statistical_inliers(points: &[Vector3<f64>], neighbours: usize, ratio: f64) -> Vec<bool> {
    let k = neighbours.min(points.len());
    let Some(k_nz) = NonZero::new(k) else {
        return vec![false; points.len()];
    };
    let coords: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&coords);
    let means: Vec<f64> = coords
        .par_iter()
        .map(|p| {
            let found = tree.nearest_n::<SquaredEuclidean>(p, k_nz);
            found.iter().map(|n| n.distance.sqrt()).sum::<f64>() / k as f64
        })
        .collect();
    let valid: Vec<f64> = means.iter().copied().filter(|&m| m > 0.0).collect();
    if valid.len() < 2 {
        // open3d's σ is then 0/0: every comparison fails and nothing is kept.
        return vec![false; points.len()];
    }
    let n = valid.len() as f64;
    let mean = valid.iter().sum::<f64>() / n;
    let var = valid.iter().map(|m| (m - mean) * (m - mean)).sum::<f64>() / (n - 1.0);
    let threshold = mean + ratio * var.sqrt();
    means.iter().map(|&m| m > 0.0 && m < threshold).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn far_points_behind_an_object_are_dropped_and_the_object_kept() {
        // A 20 × 20 grid with 1 cm spacing and, 15 cm behind it, a sparse strip of 12 points
        // (the table pixels a loose mask lets in).
        let mut pts: Vec<Vector3<f64>> = (0..400)
            .map(|i| Vector3::new((i % 20) as f64 * 0.01, (i / 20) as f64 * 0.01, 0.0))
            .collect();
        pts.extend((0..12).map(|i| Vector3::new(i as f64 * 0.03, -0.05, -0.15)));
        let keep = statistical_inliers(&pts, OUTLIER_NEIGHBOURS, OUTLIER_STD_RATIO);
        assert!(keep[400..].iter().all(|k| !k), "every far point is dropped");
        let kept = keep[..400].iter().filter(|&&k| k).count();
        // Grid corners and edges have larger mean distances; most of the grid stays.
        assert!(kept > 300, "{kept} of 400 object points kept");
    }

    #[test]
    fn the_mean_includes_the_point_itself_and_std_uses_n_minus_1() {
        // Three points on a line at 0, 1, 3 with k = 2: means (0 + 1)/2, (0 + 1)/2, (0 + 2)/2
        // = 0.5, 0.5, 1.0; m = 2/3, σ = sqrt((1/36 + 1/36 + 4/36) / 2) = 0.2887; threshold
        // 0.955: the point at 3 goes.
        let pts = [0.0, 1.0, 3.0].map(|x| Vector3::new(x, 0.0, 0.0));
        assert_eq!(statistical_inliers(&pts, 2, 1.0), vec![true, true, false]);
        // With σ over n (0.2357) the threshold would be 0.902: the same; ratio 1.2 separates
        // them (n − 1: 1.013 keeps the point at 3; n: 0.949 would drop it).
        assert_eq!(statistical_inliers(&pts, 2, 1.2), vec![true, true, true]);
        // Duplicates (mean 0) are dropped and left out of the statistics, as open3d does.
        let dup = [Vector3::zeros(), Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0)];
        assert_eq!(statistical_inliers(&dup, 2, 1.0), vec![false; 3]);
    }
}
