//! What a frame request holds (the rendered [`Frame`] is `crate::frame`).

use super::GpuMesh;
use crate::camera::Intrinsics;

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
