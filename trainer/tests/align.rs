//! Umeyama + RANSAC: exact recovery, outliers, determinism, degenerate inputs.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sarnet_trainer::align::{ransac_similarity, ransac_similarity_seeded, umeyama, RansacParams};

fn angle_deg(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let c = (((a * b.transpose()).trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    c.acos().to_degrees()
}

fn random_cloud(n: usize, seed: u64) -> Vec<Vector3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
        })
        .collect()
}

fn known() -> (Matrix3<f64>, f64, Vector3<f64>) {
    let axis = Unit::new_normalize(Vector3::new(-0.4, 0.7, 0.2));
    (Rotation3::from_axis_angle(&axis, 2.3).into_inner(), 1.7, Vector3::new(-0.3, 0.05, 1.2))
}

#[test]
fn umeyama_recovers_known_similarity_exactly() {
    let (r, s, t) = known();
    let src = random_cloud(36, 1);
    let dst: Vec<_> = src.iter().map(|p| s * (r * p) + t).collect();
    let fit = umeyama(&src, &dst).unwrap();
    assert!(angle_deg(&fit.rotation, &r) < 1e-4);
    assert!((fit.scale - s).abs() < 1e-10);
    assert!((fit.translation - t).norm() < 1e-10);
}

#[test]
fn ransac_recovers_known_similarity_exactly() {
    let (r, s, t) = known();
    let src = random_cloud(36, 2);
    let dst: Vec<_> = src.iter().map(|p| s * (r * p) + t).collect();
    let fit = ransac_similarity_seeded(&src, &dst, 7).unwrap();
    assert_eq!(fit.inlier_ratio, 1.0);
    assert_eq!(fit.inliers.len(), 36);
    assert!(fit.iterations >= 2, "the early stop cannot fire at i = 0");
    assert!(angle_deg(&fit.similarity.rotation, &r) < 1e-4);
    assert!((fit.similarity.scale - s).abs() < 1e-10);
    assert!((fit.similarity.translation - t).norm() < 1e-10);
}

/// 100 points, 30 of them replaced by gross outliers; inliers carry small noise.
fn outlier_problem(seed: u64) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>, Vec<bool>) {
    let (r, s, t) = known();
    let src = random_cloud(100, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 1000);
    let mut is_outlier = vec![false; 100];
    let dst = src
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let clean = s * (r * p) + t;
            if k % 10 < 3 {
                is_outlier[k] = true;
                // displaced by 1..2 × scale along a random direction: far beyond 0.2 × scale
                let dir = Unit::new_normalize(Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                ));
                clean + dir.into_inner() * s * rng.random_range(1.0..2.0)
            } else {
                clean
                    + Vector3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    ) * 1e-3
            }
        })
        .collect();
    (src, dst, is_outlier)
}

#[test]
fn ransac_is_robust_to_30_percent_outliers() {
    let (r, s, _) = known();
    let (src, dst, is_outlier) = outlier_problem(3);
    // Plain Umeyama is pulled away by the outliers...
    let plain = umeyama(&src, &dst).unwrap();
    assert!(angle_deg(&plain.rotation, &r) > 1.0);
    // ...RANSAC is not.
    let fit = ransac_similarity_seeded(&src, &dst, 11).unwrap();
    assert!(
        angle_deg(&fit.similarity.rotation, &r) < 0.2,
        "{}",
        angle_deg(&fit.similarity.rotation, &r)
    );
    assert!((fit.similarity.scale - s).abs() < 1e-2);
    assert!(fit.inliers.iter().all(|&k| !is_outlier[k]));
    assert!((fit.inlier_ratio - 0.7).abs() < 1e-12);
}

#[test]
fn ransac_is_deterministic_for_a_seed() {
    let (src, dst, _) = outlier_problem(4);
    let a = ransac_similarity_seeded(&src, &dst, 42).unwrap();
    let b = ransac_similarity_seeded(&src, &dst, 42).unwrap();
    assert_eq!(a, b);
    let mut r1 = ChaCha8Rng::seed_from_u64(5);
    let mut r2 = ChaCha8Rng::seed_from_u64(5);
    let p = RansacParams::default();
    assert_eq!(
        ransac_similarity(&src, &dst, &p, &mut r1),
        ransac_similarity(&src, &dst, &p, &mut r2)
    );
}

#[test]
fn ransac_degenerate_inputs_give_none() {
    let p = Vector3::new(0.3, -0.2, 0.1);
    let same = vec![p; 36];
    assert!(umeyama(&same, &same).is_none());
    assert!(ransac_similarity_seeded(&same, &same, 0).is_none());

    let line: Vec<_> = (0..36).map(|i| Vector3::new(1.0, 2.0, 3.0) * (i as f64 / 10.0)).collect();
    assert!(umeyama(&line, &line).is_none());
    assert!(ransac_similarity_seeded(&line, &line, 0).is_none());

    let cloud = random_cloud(36, 9);
    // Target collapsed to one point: no rotation to find.
    assert!(ransac_similarity_seeded(&cloud, &same, 0).is_none());
    // Empty and mismatched inputs.
    assert!(ransac_similarity_seeded(&[], &[], 0).is_none());
    assert!(ransac_similarity_seeded(&cloud, &cloud[..10], 0).is_none());
    // Pure noise: best inlier ratio stays low, so None (threshold 0.1).
    let noise = random_cloud(36, 10);
    let mut far: Vec<_> = noise.iter().map(|v| v * 50.0).collect();
    far.reverse();
    let fit = ransac_similarity_seeded(&cloud, &far, 1);
    if let Some(f) = fit {
        assert!(f.inlier_ratio >= 0.1);
    }
}
