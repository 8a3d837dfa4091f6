//! A mesh's own appearance in GPU memory: per-vertex texture coordinates,
//! texture layers and material colours, and its textures as one mipmapped
//! texture array (every texture resized to a common size, at most
//! [`MAX_LAYER_SIDE`] per side, mip levels made on the CPU).

use super::{GpuContext, SurfaceBinding};
use crate::mesh::{Surface, Texture};
use wgpu::util::DeviceExt;

/// The largest side of a layer; larger textures are shrunk to it (a
/// 640×480 image shows a whole object in far fewer texels).
pub const MAX_LAYER_SIDE: u32 = 1024;

/// The most textures of one mesh (wgpu's guaranteed array layers); later
/// ones are drawn with their material colour alone.
const MAX_LAYERS: usize = 256;

/// What the textured pipelines bind for one mesh.
pub struct GpuSurface {
    pub(crate) attributes: wgpu::Buffer,
    pub(crate) bind_group: wgpu::BindGroup,
}

impl GpuSurface {
    pub fn upload(ctx: &GpuContext, binding: &SurfaceBinding, surface: &Surface) -> GpuSurface {
        let layers = surface.textures.len().min(MAX_LAYERS);
        let attributes: Vec<[f32; 8]> = surface
            .uvs
            .iter()
            .zip(&surface.vertex_material)
            .map(|(uv, &m)| {
                let material = surface.materials.get(m as usize);
                let texture = material.and_then(|m| m.texture).filter(|&t| t < layers);
                let layer = texture.map_or(-1.0, |t| t as f32);
                let [r, g, b] = material.and_then(|m| m.color).unwrap_or([1.0; 3]);
                let used = material.is_some_and(|m| m.color.is_some() || texture.is_some());
                [uv[0], uv[1], layer, 0.0, r, g, b, if used { 1.0 } else { 0.0 }]
            })
            .collect();
        let attributes = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh surface attributes"),
            contents: bytemuck::cast_slice(&attributes),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let view = texture_array(ctx, &surface.textures[..layers]);
        let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mesh surface"),
            layout: &binding.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&binding.sampler),
                },
            ],
        });
        GpuSurface { attributes, bind_group }
    }
}

/// The common layer size of `textures`: the largest width and height, at
/// most [`MAX_LAYER_SIDE`] (1 × 1 when there are none).
fn layer_size(textures: &[std::sync::Arc<Texture>]) -> (u32, u32) {
    let w = textures.iter().map(|t| t.width).max().unwrap_or(1).clamp(1, MAX_LAYER_SIDE);
    let h = textures.iter().map(|t| t.height).max().unwrap_or(1).clamp(1, MAX_LAYER_SIDE);
    (w, h)
}

/// Every mip level of one texture at the layer size, largest first.
fn mip_chain(t: &Texture, w: u32, h: u32, levels: u32) -> Vec<image::RgbaImage> {
    use image::imageops::{resize, FilterType};
    let base = image::RgbaImage::from_raw(t.width, t.height, t.rgba.clone())
        .unwrap_or_else(|| image::RgbaImage::new(1, 1));
    let mut chain = vec![if (t.width, t.height) == (w, h) {
        base
    } else {
        resize(&base, w, h, FilterType::Triangle)
    }];
    for level in 1..levels {
        let prev = &chain[level as usize - 1];
        let (lw, lh) = ((w >> level).max(1), (h >> level).max(1));
        chain.push(resize(prev, lw, lh, FilterType::Triangle));
    }
    chain
}

/// The textures as one mipmapped 2D array (a white 1 × 1 layer when
/// there are none).
fn texture_array(ctx: &GpuContext, textures: &[std::sync::Arc<Texture>]) -> wgpu::TextureView {
    let (w, h) = layer_size(textures);
    let levels = 32 - w.max(h).leading_zeros();
    let white = std::sync::Arc::new(Texture { width: 1, height: 1, rgba: vec![255; 4] });
    let sources = if textures.is_empty() { std::slice::from_ref(&white) } else { textures };
    // Data order for create_texture_with_data: layer-major, then mip level.
    let mut data = Vec::new();
    for t in sources {
        for level in mip_chain(t, w, h, levels) {
            data.extend_from_slice(level.as_raw());
        }
    }
    let texture = ctx.device.create_texture_with_data(
        &ctx.queue,
        &wgpu::TextureDescriptor {
            label: Some("mesh textures"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: sources.len() as u32,
            },
            mip_level_count: levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        &data,
    );
    texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}
