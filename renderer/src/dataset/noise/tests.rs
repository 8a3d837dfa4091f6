//! Tests of the sensor model.

use super::*;
use crate::dataset::config::DatasetConfig;

#[test]
fn axial_noise_matches_the_model_and_is_quantized() {
    let cfg = DatasetConfig::builtin();
    let mut m = NoiseKind::Kinect.model(&cfg.noise).unwrap();
    // Axial noise alone: no border band from the projector's view.
    m.stereo_baseline_m = 0.0;
    let (w, h) = (200u32, 200usize);
    let depth = vec![1.0f32; w as usize * h];
    let src = DepthSource::new(&depth, w, 577.5, Some(m), 3, 9);
    let img = src.image();
    // Quantized to whole millimetres.
    assert!(img
        .iter()
        .all(|&z| z == 0.0
            || ((f64::from(z) * 1000.0) - (f64::from(z) * 1000.0).round()).abs() < 1e-3));
    let valid: Vec<f64> = img.iter().filter(|&&z| z > 0.0).map(|&z| f64::from(z)).collect();
    let missing = 1.0 - valid.len() as f64 / img.len() as f64;
    // Only random dropout inside (the border has no depth edge).
    assert!((missing - m.missing).abs() < 0.003, "missing {missing}");
    let mean = valid.iter().sum::<f64>() / valid.len() as f64;
    let sd = (valid.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / valid.len() as f64).sqrt();
    let expected = m.axial_base_m + m.axial_quadratic_m * (1.0 - m.axial_offset_m).powi(2);
    assert!((mean - 1.0).abs() < 1e-4, "mean {mean}");
    // Quantization adds about q²/12 of variance.
    let with_q = (expected.powi(2) + 1e-6 / 12.0).sqrt();
    assert!((sd / with_q - 1.0).abs() < 0.05, "sd {sd} vs {with_q}");
    // Noise at 2 m is larger than at 1 m.
    let far = vec![2.0f32; w as usize * h];
    let img2 = DepthSource::new(&far, w, 577.5, Some(m), 3, 9).image();
    let v2: Vec<f64> = img2.iter().filter(|&&z| z > 0.0).map(|&z| f64::from(z)).collect();
    let sd2 = (v2.iter().map(|z| (z - 2.0).powi(2)).sum::<f64>() / v2.len() as f64).sqrt();
    assert!(sd2 > 2.0 * sd, "{sd2} vs {sd}");
}

#[test]
fn edges_drop_out_and_pixels_agree_with_the_whole_image() {
    let cfg = DatasetConfig::builtin();
    let mut m = NoiseKind::Realsense.model(&cfg.noise).unwrap();
    m.edge_dropout = 1.0;
    m.missing = 0.0;
    m.stereo_baseline_m = 0.0;
    // A near square (0.5 m) in front of a far wall (1.5 m).
    let w = 64usize;
    let depth: Vec<f32> = (0..w * w)
        .map(|i| if (16..48).contains(&(i % w)) && (16..48).contains(&(i / w)) { 0.5 } else { 1.5 })
        .collect();
    let src = DepthSource::new(&depth, w as u32, 577.5, Some(m), 1, 2);
    let img = src.image();
    assert_eq!(img[16 * w + 30], 0.0, "edge pixel of the square kept");
    assert_eq!(img[15 * w + 30], 0.0, "edge pixel of the wall kept");
    assert!(img[30 * w + 30] > 0.49 && img[30 * w + 30] < 0.51);
    for i in (0..w * w).step_by(37) {
        assert_eq!(src.at(i), img[i]);
    }
    // Out of range is missing; clean depth passes through untouched.
    let near = vec![0.1f32; 4];
    assert!(DepthSource::new(&near, 2, 577.5, Some(m), 1, 2).image().iter().all(|&z| z == 0.0));
    assert_eq!(DepthSource::new(&depth, w as u32, 577.5, None, 1, 2).image(), depth);
    assert_eq!("RealSense".parse::<NoiseKind>().unwrap(), NoiseKind::Realsense);
    assert!("lidar".parse::<NoiseKind>().is_err());
}

/// A wall at `z_back` with a box at `z_front` over columns 80..120, rows 20..40, of a
/// 160 × 60 image.
fn box_scene(z_front: f32, z_back: f32) -> Vec<f32> {
    (0..160 * 60)
        .map(|i| {
            let (u, v) = (i % 160, i / 160);
            if (80..120).contains(&u) && (20..40).contains(&v) {
                z_front
            } else {
                z_back
            }
        })
        .collect()
}

/// The sensor model with every effect off but the stereo shadow and flying pixels.
fn geometry_only(stereo_baseline_m: f64, flying_pixels: f64) -> NoiseModel {
    let mut m = NoiseKind::Realsense.model(&DatasetConfig::builtin().noise).unwrap();
    m.axial_base_m = 0.0;
    m.axial_quadratic_m = 0.0;
    m.quantization_m = 0.0;
    m.missing = 0.0;
    m.edge_dropout = 0.0;
    m.stereo_baseline_m = stereo_baseline_m;
    m.flying_pixels = flying_pixels;
    m
}

#[test]
fn stereo_shadows_fall_left_of_foreground_edges_with_the_analytic_width() {
    let fx = 577.5;
    for (zf, zb, b) in [(0.6f32, 1.2f32, 0.05), (0.5, 0.9, 0.05), (0.7, 1.0, 0.075)] {
        let depth = box_scene(zf, zb);
        let img = DepthSource::new(&depth, 160, fx, Some(geometry_only(b, 0.0)), 0, 0).image();
        let width = fx * b * (1.0 / f64::from(zf) - 1.0 / f64::from(zb));
        let in_view_at = |u: usize, z: f32| u as f64 - fx * b / f64::from(z) >= -0.5;
        let border = fx * b / f64::from(zb);
        for v in 0..60 {
            let row = &img[v * 160..(v + 1) * 160];
            let holes: Vec<usize> = (0..160).filter(|&u| row[u] == 0.0).collect();
            // The left border band the second view does not cover: u − fx·b/z < −0.5
            // (at the nearest depth pair it reaches into the box).
            let in_view = |u: usize| u as f64 - fx * b / f64::from(depth[v * 160 + u]) >= -0.5;
            let band: Vec<usize> = (0..160).filter(|&u| !in_view(u)).collect();
            assert!(band.len() == (border - 0.5).ceil() as usize || (20..40).contains(&v));
            let mut expected = band;
            if (20..40).contains(&v) {
                // Background columns u < 80 whose second-view column reaches the box's:
                // 80 − u ≤ fx·b·(1/z_front − 1/z_back).
                expected.extend((0..80).filter(|&u| (80 - u) as f64 <= width));
                expected.sort_unstable();
                expected.dedup();
            }
            assert_eq!(holes, expected, "z {zf}/{zb}, b {b}, row {v}");
        }
        // The band's width is the formula's, to the pixel, on the left side only.
        let row = &img[30 * 160..31 * 160];
        let shadow = (0..80).rev().take_while(|&u| row[u] == 0.0).count();
        assert_eq!(shadow, width.floor() as usize, "z {zf}/{zb}: width {width:.2}");
        assert!(row[120..].iter().all(|&z| z == zb), "no hole right of the box");
        assert!((80..120).all(|u| row[u] == zf || !in_view_at(u, zf)), "the box is seen");
    }
}

#[test]
fn a_row_scan_shadows_exactly_the_pixels_a_closer_one_to_their_right_hides_when_resumed_too() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let fb = 577.5 * 0.05;
    // Rows of several lengths, with steps, gaps and invalid values.
    for len in [1, 5, 63, 64, 65, 200, 640] {
        let row: Vec<f32> = (0..len)
            .map(|_| match rng.random_range(0..10) {
                0 => 0.0,
                1 => f32::NAN,
                2 => f32::INFINITY,
                3..6 => rng.random_range(0.3..0.6),
                _ => rng.random_range(0.9..2.0),
            })
            .collect();
        // The definition: a valid pixel is hidden when a valid pixel right of it reaches its
        // second-view column, or when that column is left of the image.
        let x = |u: usize| u as f64 - fb / f64::from(row[u]);
        let valid = |u: usize| row[u] > 0.0 && row[u].is_finite();
        let expected: Vec<bool> = (0..len)
            .map(|u| valid(u) && (x(u) < -0.5 || (u + 1..len).any(|r| valid(r) && x(r) <= x(u))))
            .collect();
        // Whole, and resumed from where asking stopped, as a build asks.
        let mut whole = vec![false; len];
        stereo_shadow_scan(&row, fb, &mut whole, &mut RowScan::new(len), 0);
        assert_eq!(whole, expected, "row of {len}");
        let mut resumed = vec![false; len];
        let mut scan = RowScan::new(len);
        for to in [len * 2 / 3, len / 2, len / 2, len / 5, 0] {
            stereo_shadow_scan(&row, fb, &mut resumed, &mut scan, to);
            assert_eq!(resumed[to..], expected[to..], "row of {len} scanned to {to}");
        }
        assert!(whole.iter().any(|&s| s) || len < 64, "row of {len} has shadows");
    }
}

#[test]
fn flying_pixels_lie_between_foreground_and_background_at_edges_only() {
    let depth = box_scene(0.6, 1.2);
    let img = DepthSource::new(&depth, 160, 577.5, Some(geometry_only(0.0, 1.0)), 4, 5).image();
    let mut mixed = 0;
    for (i, (&z, &clean)) in img.iter().zip(&depth).enumerate() {
        let (u, v) = (i % 160, i / 160);
        let edge_col = (79..=80).contains(&u) || (119..=120).contains(&u);
        let edge_row = (19..=20).contains(&v) || (39..=40).contains(&v);
        let at_edge = (edge_col && (19..=40).contains(&v)) || (edge_row && (79..=120).contains(&u));
        if z != clean {
            assert!(at_edge, "pixel ({u}, {v}) changed away from any edge");
            assert!((0.6..=1.2).contains(&z), "pixel ({u}, {v}) at {z} m");
            mixed += 1;
        }
    }
    // Every edge pixel of the box (both sides of its outline) is mixed.
    assert!(mixed >= 2 * (2 * 40 + 2 * 20) - 8, "{mixed} mixed pixels");
    let none = DepthSource::new(&depth, 160, 577.5, Some(geometry_only(0.0, 0.0)), 4, 5).image();
    assert_eq!(none, depth);
}

/// `has_depth` tells the measured pixels without their noise draw where the checks decide,
/// and agrees with `at` everywhere: every error of the RealSense model on (shadows, missing
/// pixels, edge dropout, mixed pixels), and a wall so near that the axial noise takes some
/// pixels to zero or below, so the draw decides there.
#[test]
fn whether_a_pixel_has_depth_agrees_with_its_depth() {
    let cfg = DatasetConfig::builtin();
    let realsense = NoiseKind::Realsense.model(&cfg.noise).unwrap();
    // No second imager for the wall: at 4 mm its border band would cover the image.
    let mut near = realsense;
    (near.min_range_m, near.axial_base_m, near.axial_quadratic_m) = (0.0, 0.002, 0.0);
    near.stereo_baseline_m = 0.0;
    let boxes = box_scene(0.6, 1.2);
    let wall = vec![0.004f32; 160 * 60];
    for (depth, m) in [(&boxes, realsense), (&wall, near)] {
        let image = DepthSource::new(depth, 160, 577.5, Some(m), 5, 7).image();
        let src = DepthSource::new(depth, 160, 577.5, Some(m), 5, 7);
        let measured: Vec<bool> = (0..depth.len()).map(|i| src.has_depth(i)).collect();
        let expected: Vec<bool> = image.iter().map(|&z| z > 0.0).collect();
        assert_eq!(measured, expected);
        // Asked after, the depths are the whole image's (the memo's "measured" mark is no value).
        assert!((0..depth.len()).all(|i| src.at(i) == image[i]));
        let dropped = expected.iter().filter(|&&k| !k).count();
        assert!(dropped > 100 && dropped < depth.len() / 2, "{dropped} dropped");
    }
    // On the near wall the draw decides every pixel the missing-pixel hash keeps: 4 mm less
    // 6.7 σ is below zero, and Φ(−1.75), about 4 %, of them fall to 0.5 mm or less.
    let src = DepthSource::new(&wall, 160, 577.5, Some(near), 5, 7);
    let key = src.noise.as_ref().unwrap().1;
    let checks: Vec<Option<bool>> =
        (0..wall.len()).map(|i| src.sensor_checks(&near, key, i)).collect();
    assert!(checks.iter().all(|c| *c != Some(true)));
    let undecided = checks.iter().filter(|c| c.is_none()).count();
    let lost = (0..wall.len()).filter(|&i| checks[i].is_none() && !src.has_depth(i)).count();
    let share = lost as f64 / undecided as f64;
    assert!((share - 0.040).abs() < 0.01, "{lost} of {undecided}");
}
