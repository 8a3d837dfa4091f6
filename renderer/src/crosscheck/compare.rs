//! Comparing two depth maps (and, optionally, their instance masks): mask
//! agreement, pixels valid in only one, and depth differences over the
//! interior of the regions both agree on. The two sides are read and
//! labelled in `compare/depth_map.rs`.

use super::erode::erode;
use super::stats::DiffStats;
use serde::{Deserialize, Serialize};

mod depth_map;
pub use depth_map::{CompareError, DepthMap};

/// Pass limits of a comparison.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// Smallest acceptable mask IoU.
    pub min_iou: f64,
    /// Largest acceptable median |Δdepth| (mm) over compared pixels.
    pub max_median_mm: f64,
    /// Largest acceptable 99th percentile of |Δdepth| (mm).
    pub max_p99_mm: f64,
}

impl Default for Thresholds {
    /// The cross-check's CI limits: IoU ≥ 0.995, median ≤ 0.05 mm, p99 ≤ 1 mm.
    fn default() -> Self {
        Thresholds { min_iou: 0.995, max_median_mm: 0.05, max_p99_mm: 1.0 }
    }
}

/// Agreement of one object's masks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectAgreement {
    /// Mask value (object k has k + 1).
    pub id: u8,
    pub pixels_a: usize,
    pub pixels_b: usize,
    /// |A ∩ B| / |A ∪ B| of this id; 1 when neither shows it.
    pub iou: f64,
}

/// `report.json` of a comparison of A (e.g. sarnet) with B (e.g. Blender).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DepthReport {
    pub width: u32,
    pub height: u32,
    /// Whether instance masks were compared (else masks are "depth valid").
    pub masks: bool,
    /// Pixels where both show the same object, over pixels where either
    /// shows one (1 when neither does). Without masks: IoU of the valid-depth sets.
    pub mask_iou: f64,
    /// Per object id (masks only).
    pub objects: Vec<ObjectAgreement>,
    /// Share of all pixels with valid depth in A but not in B.
    pub valid_only_a: f64,
    /// Share of all pixels with valid depth in B but not in A.
    pub valid_only_b: f64,
    /// valid_only_a + valid_only_b.
    pub valid_in_one_only: f64,
    /// Pixels inside both masks after a one-pixel erosion of each: an
    /// object (not background) in A and in B, with valid depth and the same
    /// label in all eight neighbours. Without masks: valid depth instead of
    /// "an object".
    pub compared_pixels: usize,
    /// |depth_B − depth_A| in millimetres over the compared pixels; null if
    /// none. The thresholds apply to these.
    pub abs_diff_mm: Option<DiffStats>,
    /// Mean of depth_B − depth_A (mm) over the compared pixels: a bias.
    pub signed_mean_mm: Option<f64>,
    /// Like `compared_pixels` but over every pixel valid in both, scenery
    /// such as the support plane included (it has the background label).
    pub compared_pixels_all_valid: usize,
    /// |depth_B − depth_A| (mm) over those pixels. Far parts of a plane
    /// seen at a grazing angle change depth by metres per pixel, so the
    /// tiny sample-position differences of two renderers show there.
    pub abs_diff_mm_all_valid: Option<DiffStats>,
    pub thresholds: Thresholds,
    /// Whether every threshold holds.
    pub pass: bool,
    /// Which thresholds failed, in words.
    pub failures: Vec<String>,
}

/// What each pixel of the comparison was (for the difference image).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PixelClass {
    /// Neither has depth.
    Neither,
    /// Only A has depth.
    OnlyA,
    /// Only B has depth.
    OnlyB,
    /// Both have depth but the pixel is on a region boundary in A or B.
    Boundary,
    /// Compared: depth_B − depth_A in millimetres.
    Compared(f32),
}

/// A comparison: the report and the per-pixel classes.
#[derive(Debug, Clone)]
pub struct Comparison {
    pub report: DepthReport,
    pub pixels: Vec<PixelClass>,
}

/// Compares A with B; the two must have the same size and both or neither
/// must have a mask.
pub fn compare(a: &DepthMap, b: &DepthMap, thresholds: Thresholds) -> Result<Comparison, String> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(format!(
            "image sizes differ: {}x{} and {}x{}",
            a.width, a.height, b.width, b.height
        ));
    }
    if a.mask.is_some() != b.mask.is_some() {
        return Err("give a mask for both depth maps or for neither".into());
    }
    let (w, h) = (a.width as usize, a.height as usize);
    let n = w * h;
    if a.depth.len() != n || b.depth.len() != n {
        return Err(format!(
            "depth maps hold {} and {} values for {w}x{h} pixels",
            a.depth.len(),
            b.depth.len()
        ));
    }
    let (ia, ib) = (erode(&a.labels(), w, h), erode(&b.labels(), w, h));
    let mut pixels = Vec::with_capacity(n);
    let (mut abs, mut abs_all) = (Vec::new(), Vec::new());
    let (mut only_a, mut only_b, mut signed) = (0usize, 0usize, 0.0f64);
    for i in 0..n {
        let class = match (a.valid(i), b.valid(i)) {
            (false, false) => PixelClass::Neither,
            (true, false) => {
                only_a += 1;
                PixelClass::OnlyA
            }
            (false, true) => {
                only_b += 1;
                PixelClass::OnlyB
            }
            (true, true) if ia[i] && ib[i] => {
                let d = (f64::from(b.depth[i]) - f64::from(a.depth[i])) * 1000.0;
                abs_all.push(d.abs());
                if a.foreground(i).is_some() && b.foreground(i).is_some() {
                    abs.push(d.abs());
                    signed += d;
                }
                PixelClass::Compared(d as f32)
            }
            (true, true) => PixelClass::Boundary,
        };
        pixels.push(class);
    }
    let (compared, compared_all) = (abs.len(), abs_all.len());
    let stats = DiffStats::of(&mut abs);
    let stats_all = DiffStats::of(&mut abs_all);
    let (mask_iou, objects) = mask_agreement(a, b);
    let mut failures = Vec::new();
    if mask_iou < thresholds.min_iou {
        failures.push(format!("mask IoU {mask_iou:.5} < {}", thresholds.min_iou));
    }
    match &stats {
        None => failures.push("no object pixel is inside both eroded masks".into()),
        Some(s) => {
            if s.median > thresholds.max_median_mm {
                failures.push(format!(
                    "median |Δ| {:.4} mm > {} mm",
                    s.median, thresholds.max_median_mm
                ));
            }
            if s.p99 > thresholds.max_p99_mm {
                failures.push(format!("p99 |Δ| {:.4} mm > {} mm", s.p99, thresholds.max_p99_mm));
            }
        }
    }
    let share = |c: usize| c as f64 / n.max(1) as f64;
    let report = DepthReport {
        width: a.width,
        height: a.height,
        masks: a.mask.is_some(),
        mask_iou,
        objects,
        valid_only_a: share(only_a),
        valid_only_b: share(only_b),
        valid_in_one_only: share(only_a + only_b),
        compared_pixels: compared,
        abs_diff_mm: stats,
        signed_mean_mm: (compared > 0).then(|| signed / compared as f64),
        compared_pixels_all_valid: compared_all,
        abs_diff_mm_all_valid: stats_all,
        thresholds,
        pass: failures.is_empty(),
        failures,
    };
    Ok(Comparison { report, pixels })
}

/// Overall IoU (same id in both over either foreground) and per-object IoUs.
fn mask_agreement(a: &DepthMap, b: &DepthMap) -> (f64, Vec<ObjectAgreement>) {
    let (mut inter, mut union) = (0usize, 0usize);
    let mut count_a = [0usize; 256];
    let mut count_b = [0usize; 256];
    let mut both = [0usize; 256];
    for i in 0..a.depth.len() {
        let (fa, fb) = (a.foreground(i), b.foreground(i));
        if fa.is_some() || fb.is_some() {
            union += 1;
        }
        if let Some(x) = fa {
            count_a[x as usize] += 1;
        }
        if let Some(x) = fb {
            count_b[x as usize] += 1;
        }
        if let (Some(x), Some(y)) = (fa, fb) {
            if x == y {
                inter += 1;
                both[x as usize] += 1;
            }
        }
    }
    let iou = |i: usize, u: usize| if u == 0 { 1.0 } else { i as f64 / u as f64 };
    let objects = if a.mask.is_some() {
        (0..256)
            .filter(|&k| count_a[k] + count_b[k] > 0)
            .map(|k| ObjectAgreement {
                id: k as u8,
                pixels_a: count_a[k],
                pixels_b: count_b[k],
                iou: iou(both[k], count_a[k] + count_b[k] - both[k]),
            })
            .collect()
    } else {
        Vec::new()
    };
    (iou(inter, union), objects)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(
        w: u32,
        h: u32,
        depth: impl Fn(u32, u32) -> f32,
        mask: Option<&dyn Fn(u32, u32) -> u8>,
    ) -> DepthMap {
        let px = |f: &dyn Fn(u32, u32) -> f32| {
            (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).map(|(x, y)| f(x, y)).collect()
        };
        DepthMap {
            width: w,
            height: h,
            depth: px(&depth),
            mask: mask.map(|m| (0..h).flat_map(|y| (0..w).map(move |x| m(x, y))).collect()),
        }
    }

    #[test]
    fn identical_maps_agree_exactly() {
        let a = map(
            20,
            10,
            |x, _| if x < 15 { 0.5 + x as f32 * 0.01 } else { 0.0 },
            Some(&|x, _| if x < 8 { 1 } else { 255 }),
        );
        let c = compare(&a, &a, Thresholds::default()).unwrap();
        let r = &c.report;
        assert_eq!(r.mask_iou, 1.0);
        assert_eq!((r.valid_only_a, r.valid_in_one_only), (0.0, 0.0));
        let s = r.abs_diff_mm.unwrap();
        assert_eq!((s.mean, s.max), (0.0, 0.0));
        // Rows 1..=8 are interior; columns 1..=6 (object 1) and 9..=13 (the
        // valid background up to column 14) survive the erosion.
        assert_eq!(r.compared_pixels, 8 * 6);
        assert_eq!(r.compared_pixels_all_valid, 8 * (6 + 5));
        assert!(r.pass);
        assert_eq!(
            r.objects,
            vec![ObjectAgreement { id: 1, pixels_a: 80, pixels_b: 80, iou: 1.0 }]
        );
    }

    #[test]
    fn differences_and_masks_give_the_expected_numbers() {
        // B is A plus 0.1 mm in columns 0..2 and 2 mm in column 12 (on the
        // background), and shows object 1 one column wider; B lacks depth in
        // the last column.
        let a = map(16, 8, |_, _| 0.8, Some(&|x, _| if x < 6 { 1 } else { 255 }));
        let b = map(
            16,
            8,
            |x, _| match x {
                15 => 0.0,
                12 => 0.802,
                x if x < 2 => 0.8001,
                _ => 0.8,
            },
            Some(&|x, _| if x < 7 { 1 } else { 255 }),
        );
        let c = compare(&a, &b, Thresholds::default()).unwrap();
        let r = &c.report;
        assert!((r.mask_iou - 6.0 / 7.0).abs() < 1e-12);
        assert_eq!(r.objects[0].pixels_b, 56);
        assert!((r.valid_only_a - 8.0 / 128.0).abs() < 1e-12);
        assert_eq!(r.valid_only_b, 0.0);
        // Interior rows 1..=6; in A object columns 1..=4 and background
        // 7..=14, in B object 1..=5 and background 8..=13 (column 15 is
        // invalid in B). Objects in both: columns 1..=4; all valid: also 8..=13.
        assert_eq!(r.compared_pixels, 6 * 4);
        assert_eq!(r.compared_pixels_all_valid, 6 * (4 + 6));
        // Objects: 6 pixels at 0.1 mm (column 1), 18 at 0.
        let s = r.abs_diff_mm.unwrap();
        assert!((s.max - 0.1).abs() < 1e-4 && s.median.abs() < 1e-4, "{s:?}");
        assert!((s.mean - 6.0 * 0.1 / 24.0).abs() < 1e-4, "{s:?}");
        assert!((r.signed_mean_mm.unwrap() - s.mean).abs() < 1e-9);
        // All valid: plus 6 pixels at 2 mm and 30 at 0.
        let s = r.abs_diff_mm_all_valid.unwrap();
        assert!((s.max - 2.0).abs() < 1e-4 && (s.p99 - 2.0).abs() < 1e-4, "{s:?}");
        assert!((s.mean - (6.0 * 0.1 + 6.0 * 2.0) / 60.0).abs() < 1e-4, "{s:?}");
        // Only the IoU fails: the 2 mm are on the background.
        assert!(!r.pass);
        assert_eq!(r.failures.len(), 1);
        assert!(r.failures[0].contains("IoU"), "{:?}", r.failures);
        assert_eq!(c.pixels[15], PixelClass::OnlyA);
        assert_eq!(c.pixels[16 + 6], PixelClass::Boundary);
        match c.pixels[16 + 12] {
            PixelClass::Compared(d) => assert!((d - 2.0).abs() < 1e-3),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn mismatched_inputs_are_refused() {
        let a = map(4, 4, |_, _| 1.0, None);
        let b = map(5, 4, |_, _| 1.0, None);
        assert!(compare(&a, &b, Thresholds::default()).unwrap_err().contains("sizes differ"));
        let c = map(4, 4, |_, _| 1.0, Some(&|_, _| 1));
        assert!(compare(&a, &c, Thresholds::default()).unwrap_err().contains("mask"));
        // Without masks IoU is that of the valid sets.
        let d = map(4, 4, |x, _| if x == 0 { 0.0 } else { 1.0 }, None);
        assert_eq!(compare(&a, &d, Thresholds::default()).unwrap().report.mask_iou, 0.75);
    }
}
