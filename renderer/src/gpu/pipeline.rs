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
/// outward winding, which look the same and draw faster); the colour ones
/// also for meshes with their own textures and material colours.
pub struct Pipelines {
    pub bind_group_layout: wgpu::BindGroupLayout,
    /// Indexed by [nocs + 2 color][closed as usize].
    pub variants: [[wgpu::RenderPipeline; 2]; 4],
    /// Colour passes of textured meshes, indexed by [nocs][closed as usize].
    pub textured: [[wgpu::RenderPipeline; 2]; 2],
    /// Group 1 of the textured pipelines: a mesh's texture array and the sampler.
    pub surface: SurfaceBinding,
}

/// How a textured mesh binds its textures ([`super::GpuSurface`]).
pub struct SurfaceBinding {
    pub layout: wgpu::BindGroupLayout,
    /// Bilinear within a level, linear between mip levels, repeating.
    pub sampler: wgpu::Sampler,
}

impl Pipelines {
    /// The pipeline for a pass with `outputs` and a mesh that is closed or
    /// not, and textured or not (which matters to colour passes only).
    pub fn get(&self, outputs: Outputs, closed: bool, textured: bool) -> &wgpu::RenderPipeline {
        if outputs.color && textured {
            return &self.textured[usize::from(outputs.nocs)][usize::from(closed)];
        }
        let kind = usize::from(outputs.nocs) + 2 * usize::from(outputs.color);
        &self.variants[kind][usize::from(closed)]
    }
}

/// Per-vertex data of textured meshes beside the positions: (u, v, layer,
/// 0) and the material colour (rgb, a = 1 to use it).
const SURFACE_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![1 => Float32x4, 2 => Float32x4];
const POSITION_ATTRIBUTES: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![0 => Float32x3];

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
        let surface = SurfaceBinding::new(device);
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render layout"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let textured_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("textured render layout"),
            bind_group_layouts: &[Some(&bind_group_layout), Some(&surface.layout)],
            immediate_size: 0,
        });
        let positions = Some(wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &POSITION_ATTRIBUTES,
        });
        let attributes = Some(wgpu::VertexBufferLayout {
            array_stride: 32,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &SURFACE_ATTRIBUTES,
        });
        let plain_buffers = [positions.clone()];
        let textured_buffers = [positions, attributes];
        let make =
            |vs: &str, fs: &str, targets: &[Option<wgpu::ColorTargetState>], closed: bool| {
                let textured = vs == "vs_textured";
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(fs),
                    layout: Some(if textured { &textured_layout } else { &layout }),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some(vs),
                        compilation_options: Default::default(),
                        buffers: if textured { &textured_buffers } else { &plain_buffers },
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
        let (vt, fct, ffct) = ("vs_textured", "fs_color_textured", "fs_full_color_textured");
        let textured = [
            [make(vt, fct, &color, false), make(vt, fct, &color, true)],
            [make(vt, ffct, &full_color, false), make(vt, ffct, &full_color, true)],
        ];
        Pipelines { bind_group_layout, variants, textured, surface }
    }
}

impl SurfaceBinding {
    fn new(device: &wgpu::Device) -> SurfaceBinding {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("surface textures"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("surface sampler"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        SurfaceBinding { layout, sampler }
    }
}
