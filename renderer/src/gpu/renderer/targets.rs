//! The render targets (one atlas of tiles per output image) and the per-batch
//! uniform and read-back buffers, with the read-back buffers' geometry.

use super::super::pipeline::{
    DrawUniform, Pipelines, COLOR_FORMAT, MASK_FORMAT, NOCS_FORMAT, ZBUF_FORMAT,
};
use super::super::{Outputs, TileLayout};

pub(super) const UNIFORM_SLOT: u64 = 256;

pub(super) struct Targets {
    pub(super) layout: TileLayout,
    /// Reversed-z depth buffer (near / z), read back as the depth image.
    pub(super) zbuf: wgpu::Texture,
    pub(super) mask: wgpu::Texture,
    pub(super) nocs: wgpu::Texture,
    pub(super) color: wgpu::Texture,
    /// Views of zbuf, mask, nocs, color.
    pub(super) views: [wgpu::TextureView; 4],
}

impl Targets {
    pub(super) fn new(device: &wgpu::Device, layout: TileLayout) -> Targets {
        let (w, h) = layout.atlas_size();
        let make = |label, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let rt = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let zbuf = make("zbuf", ZBUF_FORMAT, rt);
        let mask = make("mask", MASK_FORMAT, rt);
        let nocs = make("nocs", NOCS_FORMAT, rt);
        let color = make("color", COLOR_FORMAT, rt);
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let views = [view(&zbuf), view(&mask), view(&nocs), view(&color)];
        Targets { layout, zbuf, mask, nocs, color, views }
    }
}

/// The targets a pass with `outputs` reads back: 0 depth buffer (f32), 1 mask (u8),
/// 2 NOCS (RGBA8), 3 colour (RGBA8).
pub(super) fn read_targets(outputs: Outputs) -> impl Iterator<Item = usize> {
    [true, true, outputs.nocs, outputs.color]
        .into_iter()
        .enumerate()
        .filter_map(|(k, on)| on.then_some(k))
}

/// Bytes per pixel of read-back buffer `k` (see [`read_targets`]).
pub(super) fn bytes_per_pixel(k: usize) -> u32 {
    if k == 1 {
        1
    } else {
        4
    }
}

/// Atlas rows read back from target `k` for the first `tiles` tiles.
/// Depth textures can only be copied whole.
pub(super) fn rows_read(k: usize, layout: &TileLayout, tiles: u32) -> u32 {
    if k == 0 {
        layout.atlas_size().1
    } else {
        layout.rows_used(tiles)
    }
}

/// Bytes per row of a read-back buffer, padded to wgpu's copy alignment.
pub(super) fn padded_row(width: u32, bytes_per_pixel: u32) -> u32 {
    (width * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
        * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

/// One batch's worth of uniforms and read-back buffers; two of these are
/// in flight at once.
pub(super) struct Slot {
    pub(super) uniforms: wgpu::Buffer,
    pub(super) uniform_slots: u64,
    pub(super) bind_group: wgpu::BindGroup,
    pub(super) readback: [wgpu::Buffer; 4],
}

impl Slot {
    pub(super) fn new(
        device: &wgpu::Device,
        pipelines: &Pipelines,
        layout: TileLayout,
        uniform_slots: u64,
    ) -> Slot {
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("draw uniforms"),
            size: uniform_slots * UNIFORM_SLOT,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("draw uniforms"),
            layout: &pipelines.bind_group_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &uniforms,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<DrawUniform>() as u64),
                }),
            }],
        });
        let (w, h) = layout.atlas_size();
        let rb = |label, bpp| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: u64::from(padded_row(w, bpp)) * u64::from(h),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        Slot {
            uniforms,
            uniform_slots,
            bind_group,
            readback: [
                rb("depth readback", 4),
                rb("mask readback", 1),
                rb("nocs readback", 4),
                rb("color readback", 4),
            ],
        }
    }
}
