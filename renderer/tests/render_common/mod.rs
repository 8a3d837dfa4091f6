//! Helpers of the tests that render through the GPU renderer: the renderer
//! itself and frames of one mesh.
#![allow(dead_code)]

use sarnet_renderer::frame::Frame;
use sarnet_renderer::gpu::{DepthRenderer, DrawItem, FrameRequest, GpuMesh, Outputs};
use sarnet_renderer::Intrinsics;

/// The renderer on whatever adapter is present; fails with the error.
pub fn renderer() -> DepthRenderer {
    DepthRenderer::new().unwrap_or_else(|e| panic!("no renderer: {e}"))
}

/// A frame of `mesh` alone, placed by `model` and drawn with `mask_id`;
/// with `nocs`, the mesh shows in the NOCS map, which is rendered too.
pub fn render_one(
    r: &mut DepthRenderer,
    k: Intrinsics,
    mesh: &GpuMesh,
    model: [[f64; 4]; 4],
    mask_id: u8,
    nocs: bool,
) -> Frame {
    let item = DrawItem { mesh, model, mask_id, nocs };
    let request = FrameRequest { intrinsics: k, items: vec![item], shading: None };
    r.render(&request, Outputs { nocs, color: false }).unwrap()
}
