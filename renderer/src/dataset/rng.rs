//! Random streams derived from (seed, image index, purpose, sub-index), so
//! every sample depends on its image alone, never on thread count,
//! sharding or the order work is done in.
//!
//! Numbers are built from raw 64-bit outputs (not rand's float sampling),
//! so the stream is fixed by ChaCha8 alone.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What a stream is used for; each purpose gets its own numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// Number of objects, their categories and models.
    Choose = 1,
    /// Camera pose, object positions, azimuths and scales.
    Place = 2,
    /// Depth-sensor noise (a per-pixel hash key).
    Noise = 3,
    /// The subset of pixels kept for one instance (sub = instance id).
    Subsample = 4,
    /// Surface sampling of template meshes (image = category index).
    Template = 5,
    /// The errors of an instance's simulated detector mask (sub = instance id).
    DetectorMask = 6,
    /// The subset of a detector mask's pixels kept as segmentation points (sub = instance id).
    SegmentationSubsample = 7,
    /// Lights and colours of an image's colour render (`dataset::appearance`).
    Appearance = 8,
}

/// A seeded stream of uniform numbers.
pub struct Stream(ChaCha8Rng);

impl Stream {
    /// The stream for (seed, image, purpose, sub).
    pub fn new(seed: u64, image: u64, purpose: Purpose, sub: u64) -> Stream {
        let mut key = [0u8; 32];
        for (i, v) in [seed, image, purpose as u64, sub].into_iter().enumerate() {
            key[8 * i..8 * i + 8].copy_from_slice(&v.to_le_bytes());
        }
        Stream(ChaCha8Rng::from_seed(key))
    }

    /// A raw 64-bit value.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi) (lo when lo == hi).
    pub fn uniform(&mut self, r: [f64; 2]) -> f64 {
        r[0] + (r[1] - r[0]) * self.unit()
    }

    /// Uniform integer in [0, n); n must be positive.
    pub fn below(&mut self, n: u64) -> u64 {
        assert!(n > 0);
        ((u128::from(self.0.next_u64()) * u128::from(n)) >> 64) as u64
    }

    /// Index drawn with probability proportional to `weights` (not all zero).
    pub fn weighted(&mut self, weights: &[f64]) -> usize {
        let total: f64 = weights.iter().sum();
        let mut x = self.unit() * total;
        for (i, &w) in weights.iter().enumerate() {
            if x < w {
                return i;
            }
            x -= w;
        }
        weights.iter().rposition(|&w| w > 0.0).unwrap_or(0)
    }
}

/// SplitMix64: a fast 64-bit mixer for counter-based hashing.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Uniform in [0, 1) from 53 bits of a hash.
pub fn hash_unit(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_depend_on_every_key_part_and_nothing_else() {
        let draw = |mut s: Stream| (0..4).map(|_| s.next_u64()).collect::<Vec<u64>>();
        let a = draw(Stream::new(1, 2, Purpose::Place, 0));
        assert_eq!(a, draw(Stream::new(1, 2, Purpose::Place, 0)));
        for other in [
            Stream::new(0, 2, Purpose::Place, 0),
            Stream::new(1, 3, Purpose::Place, 0),
            Stream::new(1, 2, Purpose::Choose, 0),
            Stream::new(1, 2, Purpose::Place, 1),
        ] {
            assert_ne!(draw(other), a);
        }
    }

    #[test]
    fn uniform_integer_and_weighted_draws_cover_their_ranges() {
        let mut s = Stream::new(7, 0, Purpose::Choose, 0);
        let mut counts = [0usize; 5];
        for _ in 0..5000 {
            counts[s.below(5) as usize] += 1;
        }
        assert!(counts.iter().all(|&c| (850..1150).contains(&c)), "{counts:?}");
        let mut w = [0usize; 3];
        for _ in 0..4000 {
            w[s.weighted(&[1.0, 0.0, 3.0])] += 1;
        }
        assert_eq!(w[1], 0);
        assert!((800..1200).contains(&w[0]), "{w:?}");
        for _ in 0..1000 {
            let u = s.uniform([0.25, 0.5]);
            assert!((0.25..0.5).contains(&u));
        }
    }
}
