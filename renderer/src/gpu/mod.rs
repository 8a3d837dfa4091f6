//! The headless wgpu renderer: device set-up, GPU-resident meshes, the
//! tiled render pass and pipelined read-back of depth, mask and NOCS maps.

mod context;
mod frame;
mod mesh_buffers;
mod pipeline;
mod renderer;
mod tiles;

pub use context::{GpuContext, RenderError};
pub use frame::{DrawItem, FrameRequest, Light, Material, Outputs, Shading};
pub use mesh_buffers::GpuMesh;
pub use renderer::{DepthRenderer, RenderStats};
pub use tiles::TileLayout;

/// The WGSL source of the render shaders (`shaders/render.wgsl`).
pub const RENDER_WGSL: &str = include_str!("../../../shaders/render.wgsl");
