//! Render pipelines and the per-draw uniform block.

use super::{Outputs, Shading, RENDER_WGSL};

/// Near clipping plane in metres: geometry closer than this to the camera
/// is not drawn.
pub const NEAR: f32 = 0.01;

pub const MASK_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Uint;
pub const NOCS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
pub const ZBUF_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The `Draw` uniform of render.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct DrawUniform {
    pub model: [[f32; 4]; 4],
    pub proj: [f32; 4],
    pub params: [f32; 4],
    pub ids: [u32; 4],
    pub albedo: [f32; 4],
    pub light0: [f32; 4],
    pub light1: [f32; 4],
    pub shading: [f32; 4],
}

impl DrawUniform {
    /// From a row-major f64 model matrix (to column-major f32), with the lights of
    /// `shading` and the material of its item `item`.
    pub fn new(
        model: &[[f64; 4]; 4],
        proj: [f32; 4],
        nocs: bool,
        mask_id: u8,
        shading: &Shading,
        item: usize,
    ) -> DrawUniform {
        let mut cols = [[0f32; 4]; 4];
        for (c, col) in cols.iter_mut().enumerate() {
            for (r, v) in col.iter_mut().enumerate() {
                *v = model[r][c] as f32;
            }
        }
        let m = shading.material(item);
        let light = |l: &super::Light| [l.towards[0], l.towards[1], l.towards[2], l.intensity];
        DrawUniform {
            model: cols,
            proj,
            params: [NEAR, if nocs { 1.0 } else { 0.0 }, 0.0, 0.0],
            ids: [u32::from(mask_id), 0, 0, 0],
            albedo: [m.albedo[0], m.albedo[1], m.albedo[2], m.specular],
            light0: light(&shading.lights[0]),
            light1: light(&shading.lights[1]),
            shading: [shading.ambient, shading.shininess, 0.0, 0.0],
        }
    }
}

/// The pipelines: with and without the NOCS and colour targets, each drawing both
/// faces (meshes from the wild) or culling back faces (closed meshes with
/// outward winding, which look the same and draw faster).
pub struct Pipelines {
    pub bind_group_layout: wgpu::BindGroupLayout,
    /// Indexed by [nocs + 2 color][closed as usize].
    pub variants: [[wgpu::RenderPipeline; 2]; 4],
}

impl Pipelines {
    /// The pipeline for a pass with `outputs` and a mesh that is closed or not.
    pub fn get(&self, outputs: Outputs, closed: bool) -> &wgpu::RenderPipeline {
        let kind = usize::from(outputs.nocs) + 2 * usize::from(outputs.color);
        &self.variants[kind][usize::from(closed)]
    }
}

impl Pipelines {
    pub fn new(device: &wgpu::Device) -> Pipelines {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render.wgsl"),
            source: wgpu::ShaderSource::Wgsl(RENDER_WGSL.into()),
        });
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("draw uniform"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(
                        std::mem::size_of::<DrawUniform>() as u64
                    ),
                },
                count: None,
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render layout"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let make =
            |vs: &str, fs: &str, targets: &[Option<wgpu::ColorTargetState>], closed: bool| {
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(fs),
                    layout: Some(&layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some(vs),
                        compilation_options: Default::default(),
                        buffers: &[Some(wgpu::VertexBufferLayout {
                            array_stride: 12,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &wgpu::vertex_attr_array![0 => Float32x3],
                        })],
                    },
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        // Meshes from the wild are not consistently wound: draw
                        // both faces unless the mesh is closed and outward facing
                        // (procedural, or detected: mesh::is_closed_outward).
                        cull_mode: closed.then_some(wgpu::Face::Back),
                        ..Default::default()
                    },
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: ZBUF_FORMAT,
                        depth_write_enabled: Some(true),
                        // Reversed z: nearer is larger.
                        depth_compare: Some(wgpu::CompareFunction::Greater),
                        stencil: Default::default(),
                        bias: Default::default(),
                    }),
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &module,
                        entry_point: Some(fs),
                        compilation_options: Default::default(),
                        targets,
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            };
        let t = |format| {
            Some(wgpu::ColorTargetState { format, blend: None, write_mask: wgpu::ColorWrites::ALL })
        };
        let dm = [t(MASK_FORMAT)];
        let full = [t(MASK_FORMAT), t(NOCS_FORMAT)];
        let color = [t(MASK_FORMAT), t(COLOR_FORMAT)];
        let full_color = [t(MASK_FORMAT), t(NOCS_FORMAT), t(COLOR_FORMAT)];
        let (vd, fd, vf, ff) = ("vs_depth_mask", "fs_depth_mask", "vs_full", "fs_full");
        let (vc, fc, ffc) = ("vs_color", "fs_color", "fs_full_color");
        let variants = [
            [make(vd, fd, &dm, false), make(vd, fd, &dm, true)],
            [make(vf, ff, &full, false), make(vf, ff, &full, true)],
            [make(vc, fc, &color, false), make(vc, fc, &color, true)],
            [make(vf, ffc, &full_color, false), make(vf, ffc, &full_color, true)],
        ];
        Pipelines { bind_group_layout, variants }
    }
}
