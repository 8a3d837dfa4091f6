//! The reference crop window (SARNET_SPEC.md §4 step 1): the square of
//! the image whose pixels of a mask are used, for prediction and for the
//! segmentation points of training data alike.

/// Largest crop window side in pixels.
pub const MAX_WINDOW: usize = 440;

/// The reference crop window of a bounding box: a square of side
/// `(max(h, w) / 40 + 1) · 40` (at most 440 and the image), centred on the box and shifted
/// inside the image. Returns (row, column, side).
pub fn crop_window(
    bbox: (usize, usize, usize, usize),
    width: usize,
    height: usize,
) -> (usize, usize, usize) {
    let (r0, c0, r1, c1) = bbox;
    let (h, w) = (r1 - r0 + 1, c1 - c0 + 1);
    let side = ((h.max(w) / 40 + 1) * 40).min(MAX_WINDOW).min(width).min(height);
    let place = |centre: usize, extent: usize| -> usize {
        (centre as i64 - side as i64 / 2).clamp(0, (extent - side) as i64) as usize
    };
    (place((r0 + r1) / 2, height), place((c0 + c1) / 2, width), side)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_window_matches_the_reference_rule() {
        // 100x60 box at rows 100..199, cols 300..359: side (100/40+1)*40 = 120.
        assert_eq!(crop_window((100, 300, 199, 359), 640, 480), (89, 269, 120));
        // At the border the window is shifted inside the image.
        assert_eq!(crop_window((0, 0, 9, 9), 640, 480), (0, 0, 40));
        // Huge boxes are capped at 440.
        assert_eq!(crop_window((0, 0, 479, 639), 640, 480).2, 440);
    }
}
