//! What a frame request holds and what a rendered frame returns.

use super::GpuMesh;
use crate::camera::Intrinsics;

/// Mask value of pixels that show no object (the NOCS convention).
pub const MASK_BACKGROUND: u8 = 255;

/// One mesh drawn in a frame.
#[derive(Clone, Copy)]
pub struct DrawItem<'a> {
    pub mesh: &'a GpuMesh,
    /// Mesh vertices (NOCS frame) to OpenCV camera, metres, including the
    /// NOCS scale: p_cam = model · [p, 1]. Row-major.
    pub model: [[f64; 4]; 4],
    /// Mask value written by this mesh: object k has k + 1;
    /// MASK_BACKGROUND for scenery such as the support plane.
    pub mask_id: u8,
    /// Whether the NOCS map shows this mesh (false for scenery).
    pub nocs: bool,
}

/// One image to render.
#[derive(Clone)]
pub struct FrameRequest<'a> {
    pub intrinsics: Intrinsics,
    pub items: Vec<DrawItem<'a>>,
}

/// Which images to produce besides depth and mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Outputs {
    /// The NOCS coordinate map (canonical xyz + 0.5 as RGB8).
    pub nocs: bool,
}

/// A rendered image, row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Metres along the optical axis; 0 where nothing was hit.
    pub depth: Vec<f32>,
    /// Object k has k + 1; MASK_BACKGROUND elsewhere.
    pub mask: Vec<u8>,
    /// RGB8 NOCS map (3 bytes a pixel), when asked for.
    pub nocs: Option<Vec<u8>>,
}

impl Frame {
    /// Number of pixels whose mask equals `id`.
    pub fn count_mask(&self, id: u8) -> usize {
        self.mask.iter().filter(|&&m| m == id).count()
    }

    /// Depth at column u, row v.
    pub fn depth_at(&self, u: u32, v: u32) -> f32 {
        self.depth[(v * self.width + u) as usize]
    }

    /// Mask at column u, row v.
    pub fn mask_at(&self, u: u32, v: u32) -> u8 {
        self.mask[(v * self.width + u) as usize]
    }
}
