//! The headless wgpu renderer: device set-up, GPU-resident meshes, the
//! tiled render pass and pipelined read-back of depth, mask, NOCS and
//! colour images; meshes' own textures for the colour image.

mod context;
mod frame;
mod mesh_buffers;
mod pipeline;
mod renderer;
mod renderer_set;
mod surface_textures;
mod tiles;

pub use context::{GpuContext, RenderError};
pub use frame::{DrawItem, FrameRequest, Light, Material, Outputs, Shading};
pub use mesh_buffers::GpuMesh;
pub use pipeline::SurfaceBinding;
pub use renderer::{DepthRenderer, RenderStats};
pub use renderer_set::{renderers_for, MAX_SOFTWARE_RENDERERS};
pub use surface_textures::{GpuSurface, MAX_LAYER_SIDE};
pub use tiles::TileLayout;

/// The WGSL source of the render shaders (`shaders/render.wgsl`).
pub const RENDER_WGSL: &str = include_str!("../../../shaders/render.wgsl");
