//! One side of a comparison: a depth map and, optionally, its instance mask,
//! read from files and labelled per pixel for the comparison.

use super::super::erode::INVALID;
use crate::frame::MASK_BACKGROUND;
use crate::image_io;
use std::path::{Path, PathBuf};

/// A depth map read for comparison could not be used; names the file.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

/// One side of a comparison: depth in metres (0 or non-finite = no hit) and
/// optionally the instance mask (object k = k + 1, 255 background).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMap {
    pub width: u32,
    pub height: u32,
    pub depth: Vec<f32>,
    pub mask: Option<Vec<u8>>,
}

impl DepthMap {
    /// Reads `depth.exr` (channel `Z` of any part) and, if given, an 8-bit
    /// single-channel mask PNG of the same size.
    pub fn read(depth: &Path, mask: Option<&Path>) -> Result<DepthMap, CompareError> {
        let d = image_io::read_depth_exr(depth, None)?;
        let mask = match mask {
            None => None,
            Some(p) => {
                let png = image_io::read_png(p, None)?;
                if png.channels != 1 || png.samples.iter().any(|&s| s > 255) {
                    return Err(CompareError::Invalid {
                        path: p.to_path_buf(),
                        message: format!(
                            "a mask must be an 8-bit single-channel PNG (got {} channels)",
                            png.channels
                        ),
                    });
                }
                if (png.width, png.height) != (d.width, d.height) {
                    return Err(CompareError::Invalid {
                        path: p.to_path_buf(),
                        message: format!(
                            "mask is {}x{} but its depth map {} is {}x{}",
                            png.width,
                            png.height,
                            depth.display(),
                            d.width,
                            d.height
                        ),
                    });
                }
                Some(png.samples.iter().map(|&s| s as u8).collect())
            }
        };
        Ok(DepthMap { width: d.width, height: d.height, depth: d.depth, mask })
    }

    pub(super) fn valid(&self, i: usize) -> bool {
        let d = self.depth[i];
        d.is_finite() && d > 0.0
    }

    /// Per-pixel labels for erosion: the mask value (or 0 without a mask)
    /// where depth is valid, INVALID elsewhere.
    pub(super) fn labels(&self) -> Vec<u16> {
        (0..self.depth.len())
            .map(|i| {
                if !self.valid(i) {
                    INVALID
                } else {
                    self.mask.as_ref().map_or(0, |m| u16::from(m[i]))
                }
            })
            .collect()
    }

    /// Foreground (object) id of pixel i: the mask value when it is an
    /// object, or 0 for "valid depth" when there is no mask; None otherwise.
    pub(super) fn foreground(&self, i: usize) -> Option<u8> {
        match &self.mask {
            Some(m) => (m[i] != MASK_BACKGROUND).then_some(m[i]),
            None => self.valid(i).then_some(0),
        }
    }
}
