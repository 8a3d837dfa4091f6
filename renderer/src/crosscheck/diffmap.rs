//! The difference image of a comparison (`diff.png`, RGB8).
//!
//! Colours: compared pixels go from white (no difference) to red where B is
//! deeper than A and to blue where B is nearer, saturating at `scale_mm`;
//! grey marks region boundaries (valid in both, not compared), green depth
//! only in A, magenta depth only in B, black neither.

use super::compare::PixelClass;

/// Colour of boundary pixels.
pub const BOUNDARY: [u8; 3] = [128, 128, 128];
/// Colour of pixels with depth only in A.
pub const ONLY_A: [u8; 3] = [0, 200, 0];
/// Colour of pixels with depth only in B.
pub const ONLY_B: [u8; 3] = [200, 0, 200];
/// Colour of pixels without depth in either.
pub const NEITHER: [u8; 3] = [0, 0, 0];

/// The colour of one pixel class.
pub fn colour(class: PixelClass, scale_mm: f32) -> [u8; 3] {
    match class {
        PixelClass::Neither => NEITHER,
        PixelClass::OnlyA => ONLY_A,
        PixelClass::OnlyB => ONLY_B,
        PixelClass::Boundary => BOUNDARY,
        PixelClass::Compared(d) => {
            let t = if scale_mm > 0.0 { (d.abs() / scale_mm).min(1.0) } else { 1.0 };
            let fade = (255.0 * (1.0 - t)).round() as u8;
            if d >= 0.0 {
                [255, fade, fade]
            } else {
                [fade, fade, 255]
            }
        }
    }
}

/// RGB8 bytes of the whole image, row-major.
pub fn render(pixels: &[PixelClass], scale_mm: f32) -> Vec<u8> {
    pixels.iter().flat_map(|&c| colour(c, scale_mm)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_follow_the_legend() {
        assert_eq!(colour(PixelClass::Compared(0.0), 1.0), [255, 255, 255]);
        assert_eq!(colour(PixelClass::Compared(0.5), 1.0), [255, 128, 128]);
        assert_eq!(colour(PixelClass::Compared(-3.0), 1.0), [0, 0, 255]);
        assert_eq!(colour(PixelClass::OnlyB, 1.0), ONLY_B);
        assert_eq!(
            render(&[PixelClass::Neither, PixelClass::Boundary], 1.0),
            vec![0, 0, 0, 128, 128, 128]
        );
    }
}
