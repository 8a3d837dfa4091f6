//! One-pixel erosion of labelled regions.

/// Label of a pixel without valid depth.
pub const INVALID: u16 = u16::MAX;

/// Interior pixels of labelled regions after a one-pixel erosion with a
/// 3x3 square: a pixel survives when it is valid and its eight neighbours
/// exist (pixels on the image border never survive) and carry the same
/// label. `labels` is row-major, `INVALID` where depth is missing.
pub fn erode(labels: &[u16], width: usize, height: usize) -> Vec<bool> {
    assert_eq!(labels.len(), width * height, "labels do not match the image size");
    let mut out = vec![false; labels.len()];
    if width < 3 || height < 3 {
        return out;
    }
    for y in 1..height - 1 {
        for x in 1..width - 1 {
            let i = y * width + x;
            let l = labels[i];
            if l == INVALID {
                continue;
            }
            out[i] = (y - 1..=y + 1)
                .all(|yy| labels[yy * width + x - 1..=yy * width + x + 1].iter().all(|&n| n == l));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erosion_keeps_only_pixels_whose_neighbourhood_shares_the_label() {
        // 6x5 image: label 1 in columns 0..4, label 2 in columns 4..6, one
        // invalid pixel at (1, 1).
        let (w, h) = (6, 5);
        let mut labels: Vec<u16> = (0..w * h).map(|i| if i % w < 4 { 1 } else { 2 }).collect();
        labels[w + 1] = INVALID;
        let e = erode(&labels, w, h);
        let kept: Vec<(usize, usize)> =
            (0..w * h).filter(|&i| e[i]).map(|i| (i % w, i / w)).collect();
        // Interior candidates are columns 1..=4, rows 1..=3. Columns 3 and 4
        // touch the other label; rows 1 and 2 of columns 1 and 2 touch the
        // invalid pixel.
        assert_eq!(kept, vec![(1, 3), (2, 3)]);
        assert!(erode(&[1; 4], 2, 2).iter().all(|&k| !k));
    }
}
