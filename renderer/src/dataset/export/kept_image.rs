//! What a kept image (`--keep-images`) holds that an export needs: its
//! instances' mask boxes and valid-depth pixel counts, read from
//! `_mask.png` and `_depth.png`, and the rule SPD's and DPDN's
//! preprocessing apply to decide whether an image is usable.

use crate::dataset::DatasetError;
use crate::frame::MASK_BACKGROUND;
use crate::image_io::{read_png, PngImage};
use std::path::{Path, PathBuf};

/// SPD's limits: an image with an object box wider or taller than this is dropped whole.
pub const MAX_BOX: (u32, u32) = (600, 440);
/// SPD's limit: instances with fewer mask pixels of depth > 0 are dropped.
pub const MIN_VALID_PIXELS: u64 = 64;

/// One instance of a kept image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InstanceBox {
    pub instance_id: u8,
    /// (y1, x1, y2, x2), y2 and x2 one past the last row and column (NOCS's convention).
    pub bbox: [u32; 4],
    /// Mask pixels with depth > 0.
    pub valid_pixels: u64,
}

/// The file `suffix` of a stem (`DIR/images/00000/0000` + `_mask.png`); the exports'
/// own stems too.
pub fn kept_file(stem: &Path, suffix: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

fn read(stem: &Path, suffix: &str, channels: u32) -> Result<PngImage, DatasetError> {
    let path = kept_file(stem, suffix);
    let img = read_png(&path, None).map_err(|e| DatasetError::io(&path, e))?;
    if img.channels != channels || img.bit_depth != 8 {
        return Err(DatasetError::invalid(
            &path,
            format!(
                "expected an 8-bit {channels}-channel PNG, found {} channels of {} bits",
                img.channels, img.bit_depth
            ),
        ));
    }
    Ok(img)
}

/// The kept mask (ids) and the kept depth in millimetres (256·G + R) of image `stem`.
pub fn read_mask_and_depth(stem: &Path) -> Result<(PngImage, Vec<u16>), DatasetError> {
    let mask = read(stem, "_mask.png", 1)?;
    let depth = read(stem, "_depth.png", 3)?;
    if (mask.width, mask.height) != (depth.width, depth.height) {
        return Err(DatasetError::invalid(
            &kept_file(stem, "_depth.png"),
            format!(
                "is {}x{} but the mask is {}x{}",
                depth.width, depth.height, mask.width, mask.height
            ),
        ));
    }
    let mm = depth.samples.chunks_exact(3).map(|p| 256 * p[1] + p[0]).collect();
    Ok((mask, mm))
}

/// The instances of an image, in id order.
pub fn instances(mask: &PngImage, depth_mm: &[u16]) -> Vec<InstanceBox> {
    let w = mask.width as usize;
    let mut found: Vec<Option<InstanceBox>> = vec![None; 256];
    for (i, (&m, &d)) in mask.samples.iter().zip(depth_mm).enumerate() {
        let id = m as u8;
        if id == MASK_BACKGROUND {
            continue;
        }
        let (x, y) = ((i % w) as u32, (i / w) as u32);
        let b = found[usize::from(id)].get_or_insert(InstanceBox {
            instance_id: id,
            bbox: [y, x, y + 1, x + 1],
            valid_pixels: 0,
        });
        b.bbox = [b.bbox[0].min(y), b.bbox[1].min(x), b.bbox[2].max(y + 1), b.bbox[3].max(x + 1)];
        b.valid_pixels += u64::from(d > 0);
    }
    found.into_iter().flatten().collect()
}

/// Whether SPD's `process_data` keeps the image: no box over [`MAX_BOX`] and at least one
/// instance with [`MIN_VALID_PIXELS`].
pub fn usable(instances: &[InstanceBox]) -> bool {
    let too_large = instances
        .iter()
        .any(|b| b.bbox[3] - b.bbox[1] > MAX_BOX.0 || b.bbox[2] - b.bbox[0] > MAX_BOX.1);
    !too_large && instances.iter().any(|b| b.valid_pixels >= MIN_VALID_PIXELS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_count_valid_pixels_and_follow_the_rule() {
        // 4x2 image: instance 1 at (0,0),(1,0) with one valid depth; instance 2 at (3,1).
        let mask = PngImage {
            width: 4,
            height: 2,
            channels: 1,
            bit_depth: 8,
            samples: vec![1, 1, 255, 255, 255, 255, 255, 2],
        };
        let depth = [500, 0, 0, 0, 0, 0, 0, 700];
        let b = instances(&mask, &depth);
        assert_eq!(b.len(), 2);
        assert_eq!(b[0], InstanceBox { instance_id: 1, bbox: [0, 0, 1, 2], valid_pixels: 1 });
        assert_eq!(b[1].bbox, [1, 3, 2, 4]);
        assert!(!usable(&b));
        let many = [InstanceBox { instance_id: 1, bbox: [0, 0, 10, 10], valid_pixels: 64 }];
        assert!(usable(&many));
        let wide =
            [many[0], InstanceBox { instance_id: 2, bbox: [0, 0, 10, 601], valid_pixels: 1 }];
        assert!(!usable(&wide));
    }
}
