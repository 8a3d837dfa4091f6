//! Seeded randomness of training: epoch shuffles and per-sample point subsets.
//!
//! Every draw comes from a ChaCha8 stream keyed by `(seed, purpose, epoch, sample)`, so it
//! depends on nothing else: not on thread count, batch order or whether the run was resumed.
//! The run's RNG state is therefore just its seed and the epoch it is at.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What a stream is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
enum Purpose {
    Shuffle = 1,
    Points = 2,
}

fn stream(seed: u64, purpose: Purpose, epoch: u64, sample: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    for (i, v) in [seed, purpose as u64, epoch, sample].into_iter().enumerate() {
        key[8 * i..8 * i + 8].copy_from_slice(&v.to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}

/// Uniform integer in `[0, n)`, `n > 0` (multiply-shift; bias below 2^-32 for our sizes).
fn below(rng: &mut ChaCha8Rng, n: usize) -> usize {
    ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize
}

/// The order in which epoch `epoch` visits samples `0..len` (a seeded Fisher–Yates shuffle).
pub fn epoch_order(seed: u64, epoch: u64, len: usize) -> Vec<usize> {
    let mut rng = stream(seed, Purpose::Shuffle, epoch, 0);
    let mut order: Vec<usize> = (0..len).collect();
    for i in (1..len).rev() {
        order.swap(i, below(&mut rng, i + 1));
    }
    order
}

/// `count` distinct indices out of `0..stored` for sample `sample`, in draw order (a partial
/// Fisher–Yates shuffle). The subset is fixed per sample, as in the reference loader
/// (`np.random.seed(index)`), unless `resample` is set; then it is redrawn every epoch.
///
/// # Panics
/// If `count > stored` (the loader checks this first).
pub fn point_subset(
    seed: u64,
    epoch: u64,
    sample: usize,
    stored: usize,
    count: usize,
    resample: bool,
) -> Vec<usize> {
    assert!(count <= stored, "cannot draw {count} of {stored} points");
    let key_epoch = if resample { epoch } else { u64::MAX };
    let mut rng = stream(seed, Purpose::Points, key_epoch, sample as u64);
    let mut idx: Vec<usize> = (0..stored).collect();
    for i in 0..count {
        let j = i + below(&mut rng, stored - i);
        idx.swap(i, j);
    }
    idx.truncate(count);
    idx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shuffles_are_permutations_fixed_by_seed_and_epoch() {
        let a = epoch_order(5, 0, 100);
        assert_eq!(a, epoch_order(5, 0, 100));
        assert_ne!(a, epoch_order(5, 1, 100));
        assert_ne!(a, epoch_order(6, 0, 100));
        let mut sorted = a.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..100).collect::<Vec<_>>());
    }

    #[test]
    fn point_subsets_are_fixed_per_sample_unless_resampled() {
        let a = point_subset(1, 0, 7, 2048, 1024, false);
        assert_eq!(a, point_subset(1, 9, 7, 2048, 1024, false));
        assert_ne!(a, point_subset(1, 0, 8, 2048, 1024, false));
        let r0 = point_subset(1, 0, 7, 2048, 1024, true);
        assert_ne!(r0, point_subset(1, 1, 7, 2048, 1024, true));
        let mut sorted = a.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 1024);
        assert!(sorted.iter().all(|&i| i < 2048));
    }
}
