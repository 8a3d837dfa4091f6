//! SPD/SAR-Net's RANSAC wrapper around [`umeyama`] (spec §4 step 10), seeded.
//!
//! Per iteration `i = 0, 1, …` (at most [`RansacParams::max_iterations`]):
//! 1. draw [`RansacParams::sample_size`] indices uniformly **with replacement** and fit
//!    Umeyama on them (a degenerate sample is a hypothesis with no inliers);
//! 2. inliers are the points with `‖target − (sR·source + t)‖ < s · f · D`, where
//!    `D = 2·max‖source − mean(source)‖` is the source diameter and `f` =
//!    [`RansacParams::inlier_fraction`] (0.1);
//! 3. keep the hypothesis with the strictly largest inlier ratio `r`;
//! 4. stop once `1 − (1 − r⁵)^i > confidence` (0.99), with the 0-based `i`, so at least
//!    two iterations run.
//!
//! If the best ratio is below [`RansacParams::min_inlier_ratio`] (0.1) the result is
//! `None` (the caller then uses the identity rotation, spec §7.12); otherwise Umeyama is
//! refitted on the best inlier set. Unlike the reference, the random draws come from an
//! explicit RNG, so a seed reproduces the result exactly.

use super::umeyama::{umeyama, Similarity};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// RANSAC settings; [`Default`] gives the reference values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RansacParams {
    /// Maximum number of hypotheses (128).
    pub max_iterations: usize,
    /// Indices drawn per hypothesis, with replacement (5).
    pub sample_size: usize,
    /// Inlier threshold as a fraction of the source diameter, before scaling by the
    /// hypothesis scale (0.1).
    pub inlier_fraction: f64,
    /// Early-stop confidence (0.99).
    pub confidence: f64,
    /// Best inlier ratio below which the fit fails (0.1).
    pub min_inlier_ratio: f64,
}

impl Default for RansacParams {
    fn default() -> Self {
        Self {
            max_iterations: 128,
            sample_size: 5,
            inlier_fraction: 0.1,
            confidence: 0.99,
            min_inlier_ratio: 0.1,
        }
    }
}

/// A successful RANSAC fit.
#[derive(Debug, Clone, PartialEq)]
pub struct RansacFit {
    /// Umeyama refit on the inliers of the best hypothesis.
    pub similarity: Similarity,
    /// Inlier ratio of the best hypothesis (in `[min_inlier_ratio, 1]`).
    pub inlier_ratio: f64,
    /// Indices of the best hypothesis' inliers, ascending.
    pub inliers: Vec<usize>,
    /// Number of hypotheses evaluated.
    pub iterations: usize,
}

/// Robustly fits `target ≈ s·R·source + t` with RANSAC, drawing from `rng`.
///
/// Returns `None` (never panics) when the inputs are empty, of different lengths, when
/// the best inlier ratio is below `params.min_inlier_ratio`, or when the final refit on
/// the inliers is degenerate (see [`umeyama`]): e.g. all points equal or collinear.
pub fn ransac_similarity<R: Rng + ?Sized>(
    source: &[Vector3<f64>],
    target: &[Vector3<f64>],
    params: &RansacParams,
    rng: &mut R,
) -> Option<RansacFit> {
    let n = source.len();
    if n == 0 || target.len() != n || params.sample_size == 0 {
        return None;
    }
    let mean = source.iter().sum::<Vector3<f64>>() / n as f64;
    let diameter = 2.0 * source.iter().map(|p| (p - mean).norm()).fold(0.0, f64::max);
    let base_threshold = params.inlier_fraction * diameter;

    let mut best_ratio = 0.0_f64;
    let mut best_inliers: Vec<usize> = Vec::new();
    let mut iterations = 0;
    let mut sample_src = Vec::with_capacity(params.sample_size);
    let mut sample_dst = Vec::with_capacity(params.sample_size);
    for i in 0..params.max_iterations {
        iterations = i + 1;
        sample_src.clear();
        sample_dst.clear();
        for _ in 0..params.sample_size {
            let k = rng.random_range(0..n);
            sample_src.push(source[k]);
            sample_dst.push(target[k]);
        }
        if let Some(h) = umeyama(&sample_src, &sample_dst) {
            let threshold = h.scale * base_threshold;
            let inliers: Vec<usize> =
                (0..n).filter(|&k| (target[k] - h.apply(&source[k])).norm() < threshold).collect();
            let ratio = inliers.len() as f64 / n as f64;
            if ratio > best_ratio {
                best_ratio = ratio;
                best_inliers = inliers;
            }
        }
        let reached = 1.0 - (1.0 - best_ratio.powi(5)).powi(i as i32);
        if reached > params.confidence {
            break;
        }
    }
    if best_ratio < params.min_inlier_ratio || best_inliers.is_empty() {
        return None;
    }
    let src: Vec<_> = best_inliers.iter().map(|&k| source[k]).collect();
    let dst: Vec<_> = best_inliers.iter().map(|&k| target[k]).collect();
    let similarity = umeyama(&src, &dst)?;
    Some(RansacFit { similarity, inlier_ratio: best_ratio, inliers: best_inliers, iterations })
}

/// [`ransac_similarity`] with the default parameters and a ChaCha8 RNG seeded by `seed`.
pub fn ransac_similarity_seeded(
    source: &[Vector3<f64>],
    target: &[Vector3<f64>],
    seed: u64,
) -> Option<RansacFit> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    ransac_similarity(source, target, &RansacParams::default(), &mut rng)
}
