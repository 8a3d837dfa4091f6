//! Which pixels of an instance become its stored points, and their GL back-projection: shared
//! by the training sample ([`super::extract`]) and the segmentation points
//! ([`super::segmentation_points`]), so both draw and place points the same way.

use nalgebra::Vector3;

use super::rng::Stream;
use crate::frames::back_project_gl;
use crate::Intrinsics;

/// The stored point order: a random subset of distinct pixels when there
/// are more than `n`, else all of them wrap-padded to `n`. Returns indices
/// into `count` pixels and the number of distinct ones.
pub fn choose_points(count: usize, n: usize, rng: &mut Stream) -> (Vec<usize>, usize) {
    if count > n {
        // Partial Fisher–Yates: the first n of a random permutation.
        let mut idx: Vec<usize> = (0..count).collect();
        for i in 0..n {
            let j = i + rng.below((count - i) as u64) as usize;
            idx.swap(i, j);
        }
        idx.truncate(n);
        (idx, n)
    } else {
        ((0..n).map(|i| i % count).collect(), count)
    }
}

/// The GL points of pixels `valid[j]` at the depth `depth_of` gives them, for each `j` of
/// `order` (only the chosen pixels' depths are asked for).
pub fn back_project_chosen(
    width: u32,
    k: &Intrinsics,
    valid: &[u32],
    depth_of: impl Fn(u32) -> f32,
    order: &[usize],
) -> Vec<Vector3<f64>> {
    order
        .iter()
        .map(|&j| {
            let i = valid[j];
            let z = f64::from(depth_of(i));
            back_project_gl(k, f64::from(i % width), f64::from(i / width), z)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::rng::Purpose;

    #[test]
    fn subsets_are_distinct_and_padding_wraps() {
        let mut rng = Stream::new(0, 0, Purpose::Subsample, 1);
        let (idx, distinct) = choose_points(5000, 2048, &mut rng);
        assert_eq!((idx.len(), distinct), (2048, 2048));
        let set: std::collections::BTreeSet<usize> = idx.iter().copied().collect();
        assert_eq!(set.len(), 2048);
        assert!(idx.iter().all(|&i| i < 5000));
        let (idx, distinct) = choose_points(700, 2048, &mut rng);
        assert_eq!((idx.len(), distinct), (2048, 700));
        assert_eq!(&idx[..3], &[0, 1, 2]);
        assert_eq!(idx[700], 0);
        assert_eq!(idx[2047], 2047 % 700);
    }
}
