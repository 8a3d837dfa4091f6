//! A rendered image as the renderer returns it and the dataset code reads
//! it: metric depth, instance mask and, when asked for, the NOCS map and the colour image.

/// Mask value of pixels that show no object (the NOCS convention).
pub const MASK_BACKGROUND: u8 = 255;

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
    /// RGB8 colour image (lit and shaded, gamma-encoded), when asked for.
    pub color: Option<Vec<u8>>,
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
