//! Meshes uploaded to the GPU once and drawn many times.

use super::{GpuContext, GpuSurface, SurfaceBinding};
use crate::mesh::TriMesh;
use wgpu::util::DeviceExt;

/// A mesh in GPU memory (positions as f32x3, 32-bit indices).
pub struct GpuMesh {
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) index_count: u32,
    pub(crate) closed: bool,
    /// The mesh's own textures and material colours, when its file gives any.
    pub(crate) surface: Option<GpuSurface>,
}

impl GpuMesh {
    /// Uploads a mesh. `closed` promises a closed mesh wound
    /// counter-clockwise seen from outside (as the procedural meshes are):
    /// its back faces are culled, which draws faster and looks the same
    /// from any viewpoint outside it. A visible [`TriMesh::surface`] is
    /// uploaded too (bound with `binding`).
    pub fn upload_with(
        ctx: &GpuContext,
        binding: &SurfaceBinding,
        mesh: &TriMesh,
        closed: bool,
    ) -> GpuMesh {
        let vertices = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh vertices"),
            contents: bytemuck::cast_slice(&mesh.positions),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh indices"),
            contents: bytemuck::cast_slice(&mesh.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        // Loaders and TriMesh::append keep one entry per vertex; a merged surface whose
        // materials give nothing is drawn as an untextured mesh.
        let surface = mesh.surface.as_ref().filter(|s| s.is_visible()).map(|s| {
            assert_eq!(s.uvs.len(), mesh.positions.len(), "one surface entry a vertex");
            GpuSurface::upload(ctx, binding, s)
        });
        GpuMesh { vertices, indices, index_count: (mesh.indices.len() * 3) as u32, closed, surface }
    }

    /// Whether back faces are culled.
    pub fn closed(&self) -> bool {
        self.closed
    }

    /// Number of triangles.
    pub fn triangles(&self) -> u32 {
        self.index_count / 3
    }
}
