//! Meshes uploaded to the GPU once and drawn many times.

use super::GpuContext;
use crate::mesh::TriMesh;
use wgpu::util::DeviceExt;

/// A mesh in GPU memory (positions as f32x3, 32-bit indices).
pub struct GpuMesh {
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) index_count: u32,
}

impl GpuMesh {
    /// Uploads a mesh.
    pub fn upload(ctx: &GpuContext, mesh: &TriMesh) -> GpuMesh {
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
        GpuMesh { vertices, indices, index_count: (mesh.indices.len() * 3) as u32 }
    }

    /// Number of triangles.
    pub fn triangles(&self) -> u32 {
        self.index_count / 3
    }
}
