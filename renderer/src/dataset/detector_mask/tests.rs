//! Tests of the simulated detector masks.

use super::*;
use crate::dataset::config::DatasetConfig;
use crate::dataset::rng::Purpose;

/// A 40 × 30 px object (id 1) with a handle 4 px thick and 20 px long, on a background,
/// with a second object (id 2) touching the handle on the right, in a 120 × 80 image.
fn scene() -> Vec<u8> {
    let (w, h) = (120, 80);
    (0..w * h)
        .map(|i| {
            let (u, v) = (i % w, i / w);
            let body = (30..70).contains(&u) && (20..50).contains(&v);
            let handle = (70..90).contains(&u) && (30..34).contains(&v);
            if body || handle {
                1
            } else if (90..110).contains(&u) && (10..60).contains(&v) {
                2
            } else {
                MASK_BACKGROUND
            }
        })
        .collect()
}

fn off() -> DetectorMaskConfig {
    let mut c = DatasetConfig::builtin().detector_mask;
    c.offset_px = [0.0, 0.0];
    c.jitter_px = [0.0, 0.0];
    for p in [
        &mut c.thin_part_probability,
        &mut c.bleed_probability,
        &mut c.occluder_probability,
        &mut c.box_cut_probability,
    ] {
        *p = 0.0;
    }
    c
}

fn run(c: &DetectorMaskConfig, sub: u64) -> (Vec<u32>, DetectorErrors) {
    let ids = scene();
    simulate(&ids, 120, 1, c, &mut Stream::new(3, 4, Purpose::DetectorMask, sub))
}

fn count_true(ids: &[u8], px: &[u32], id: u8) -> usize {
    px.iter().filter(|&&i| ids[i as usize] == id).count()
}

#[test]
fn the_outline_moves_as_both_distance_transforms_say_even_when_one_is_skipped() {
    let (w, h) = (120, 80);
    let m: Vec<bool> = scene().iter().map(|&x| x == 1).collect();
    let outside = distance_to(&m, w, h);
    let inside = distance_to(&m.iter().map(|b| !b).collect::<Vec<_>>(), w, h);
    let field = smooth_field(w, h, 7.0, &mut Stream::new(1, 2, Purpose::DetectorMask, 3));
    // Thresholds all above −1 and none above +1, and either side of them.
    for (offset, jitter) in
        [(0.0, 0.5), (0.5, 0.4), (-0.5, 0.4), (1.0, 0.0), (-1.0, 0.0), (3.0, 2.0), (-2.0, 1.5)]
    {
        let t: Vec<f64> = field.iter().map(|&n| offset + jitter * n).collect();
        let want: Vec<bool> = (0..w * h)
            .map(|i| {
                let d = if m[i] { -f64::from(inside[i]) } else { f64::from(outside[i]) };
                d / f64::from(ORTHO) < t[i]
            })
            .collect();
        let got = below_signed_distance(&m, w, h, &t);
        assert_eq!(got, want, "offset {offset}, jitter {jitter}");
        let kept = got.iter().filter(|&&k| k).count();
        let area = m.iter().filter(|&&k| k).count();
        assert!(kept != area || (-1.0..=1.0).contains(&offset), "offset {offset} moves it");
    }
}

#[test]
fn first_and_last_find_what_a_plain_search_finds() {
    // Rows shorter and longer than a chunk, the id at either end, inside one chunk or
    // across chunks, and absent.
    for len in [1usize, 63, 64, 65, 200, 640] {
        for (a, b) in [(0, 0), (0, len - 1), (len / 2, len / 2), (len / 3, len - 1)] {
            let mut row = vec![7u8; len];
            row[a] = 3;
            row[b] = 3;
            assert_eq!(first_and_last(&row, 3), Some((a, b)), "len {len}, {a}..{b}");
            assert_eq!(first_and_last(&row, 4), None);
        }
    }
}

#[test]
fn with_every_error_off_the_mask_is_the_rendered_one() {
    let ids = scene();
    let (px, _) = run(&off(), 0);
    let truth: Vec<u32> = (0..ids.len() as u32).filter(|&i| ids[i as usize] == 1).collect();
    assert_eq!(px, truth);
}

#[test]
fn each_error_does_what_it_says() {
    let ids = scene();
    let truth = ids.iter().filter(|&&m| m == 1).count();
    // Dilation by 3 px: more pixels, all within 3 px of the object.
    let mut c = off();
    c.offset_px = [3.0, 3.0];
    let (px, e) = run(&c, 0);
    assert_eq!(e.offset_px, 3.0);
    assert!(px.len() > truth + 100 && count_true(&ids, &px, 1) == truth);
    assert!(count_true(&ids, &px, 2) > 0, "dilation reaches the neighbour");
    // Erosion by 2 px: a subset.
    c.offset_px = [-2.0, -2.0];
    let (px, _) = run(&c, 0);
    assert!(px.len() < truth && px.iter().all(|&i| ids[i as usize] == 1));
    // The opening loses the 2-px handle but keeps the body.
    let mut c = off();
    c.thin_part_probability = 1.0;
    c.thin_part_px = [2.0, 2.0];
    let (px, _) = run(&c, 0);
    let handle = px.iter().filter(|&&i| (72..88).contains(&(i % 120))).count();
    assert_eq!(handle, 0, "handle pixels kept");
    assert!(px.len() > 1000);
    // Bleeding straight down by 6 px adds the 6 rows below the body.
    let mut c = off();
    c.bleed_probability = 1.0;
    c.bleed_px = [6.0, 6.0];
    c.bleed_spread_deg = 0.0;
    let (px, _) = run(&c, 0);
    let below = px.iter().filter(|&&i| (50..56).contains(&(i / 120))).count();
    assert_eq!(below, 6 * 40);
    // Occluders within 25 px: the neighbour's pixels near the mask come in.
    let mut c = off();
    c.occluder_probability = 1.0;
    c.occluder_px = [25.0, 25.0];
    let (px, _) = run(&c, 0);
    assert!(count_true(&ids, &px, 2) > 100 && count_true(&ids, &px, MASK_BACKGROUND) == 0);
    // A box cut of 5 px removes a 5-px strip from one side.
    let mut c = off();
    c.box_cut_probability = 1.0;
    c.box_cut_px = [5.0, 5.0];
    let (px, _) = run(&c, 0);
    assert!(px.len() < truth && px.len() >= truth - 5 * 40 - 20);
}

#[test]
fn the_default_ranges_give_varied_seeded_masks() {
    let c = DatasetConfig::builtin().detector_mask;
    let ids = scene();
    let truth = ids.iter().filter(|&&m| m == 1).count();
    let runs: Vec<(Vec<u32>, DetectorErrors)> = (0..20).map(|s| run(&c, s)).collect();
    assert_eq!(runs[3], run(&c, 3), "seeded");
    let iou = |px: &[u32]| {
        let inter = count_true(&ids, px, 1) as f64;
        inter / (truth as f64 + px.len() as f64 - inter)
    };
    let ious: Vec<f64> = runs.iter().map(|(px, _)| iou(px)).collect();
    let (lo, hi) = ious.iter().fold((1.0f64, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    // Like a real detector: mostly right, never exactly, sometimes clearly off.
    assert!(hi < 1.0 && lo > 0.5 && hi - lo > 0.05, "IoU {lo:.3}..{hi:.3}");
}
