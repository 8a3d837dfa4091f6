//! The depth renderer: targets and pipelines created once, frames rendered
//! in tiled batches with two batches in flight.

use super::pipeline::{
    DrawUniform, Pipelines, COLOR_FORMAT, MASK_FORMAT, NEAR, NOCS_FORMAT, ZBUF_FORMAT,
};
use super::{FrameRequest, GpuContext, GpuMesh, Outputs, RenderError, Shading, TileLayout};
use crate::frame::{Frame, MASK_BACKGROUND};
use crate::mesh::TriMesh;
use std::time::{Duration, Instant};

/// Most images rendered as tiles of one target in one pass.
const MAX_TILES: u32 = 16;
const UNIFORM_SLOT: u64 = 256;

/// Timing of a `render_batch` call.
#[derive(Debug, Clone, Copy, Default)]
pub struct RenderStats {
    pub frames: usize,
    pub batches: usize,
    /// Wall time of the whole call.
    pub total: Duration,
    /// Time the CPU spent blocked waiting for the GPU.
    pub gpu_wait: Duration,
    /// Time spent mapping read-back buffers and unpacking tiles.
    pub readback: Duration,
}

struct Targets {
    layout: TileLayout,
    /// Reversed-z depth buffer (near / z), read back as the depth image.
    zbuf: wgpu::Texture,
    mask: wgpu::Texture,
    nocs: wgpu::Texture,
    color: wgpu::Texture,
    /// Views of zbuf, mask, nocs, color.
    views: [wgpu::TextureView; 4],
}

impl Targets {
    fn new(device: &wgpu::Device, layout: TileLayout) -> Targets {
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
fn read_targets(outputs: Outputs) -> impl Iterator<Item = usize> {
    [true, true, outputs.nocs, outputs.color]
        .into_iter()
        .enumerate()
        .filter_map(|(k, on)| on.then_some(k))
}

/// Bytes per pixel of read-back buffer `k` (see [`read_targets`]).
fn bytes_per_pixel(k: usize) -> u32 {
    if k == 1 {
        1
    } else {
        4
    }
}

/// Atlas rows read back from target `k` for the first `tiles` tiles.
/// Depth textures can only be copied whole.
fn rows_read(k: usize, layout: &TileLayout, tiles: u32) -> u32 {
    if k == 0 {
        layout.atlas_size().1
    } else {
        layout.rows_used(tiles)
    }
}

/// Camera z in metres from a reversed-z depth-buffer value (near / z);
/// 0 where nothing was drawn.
#[inline]
fn depth_from_zbuf(d: f32) -> f32 {
    if d > 0.0 {
        NEAR / d
    } else {
        0.0
    }
}

/// Bytes per row of a read-back buffer, padded to wgpu's copy alignment.
fn padded_row(width: u32, bytes_per_pixel: u32) -> u32 {
    (width * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
        * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

/// One batch's worth of uniforms and read-back buffers; two of these are
/// in flight at once.
struct Slot {
    uniforms: wgpu::Buffer,
    uniform_slots: u64,
    bind_group: wgpu::BindGroup,
    readback: [wgpu::Buffer; 4],
}

impl Slot {
    fn new(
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

/// A batch submitted to the GPU whose read-back is pending.
struct InFlight {
    slot: usize,
    first: usize,
    /// Tile of the batch's first frame.
    tile0: u32,
    count: u32,
    outputs: Outputs,
    /// The colour image's background of each frame.
    backgrounds: Vec<[u8; 3]>,
    submission: wgpu::SubmissionIndex,
}

/// Headless renderer of depth, instance masks and NOCS maps. Device,
/// pipelines, targets and buffers are created once and reused.
pub struct DepthRenderer {
    ctx: GpuContext,
    pipelines: Pipelines,
    targets: Option<Targets>,
    slots: Vec<Slot>,
}

impl DepthRenderer {
    /// Opens the GPU (see `GpuContext::new`) and builds the pipelines.
    pub fn new() -> Result<DepthRenderer, RenderError> {
        Self::with_context(GpuContext::new()?)
    }

    /// Builds a renderer on an existing context.
    pub fn with_context(ctx: GpuContext) -> Result<DepthRenderer, RenderError> {
        let pipelines = Pipelines::new(&ctx.device);
        ctx.take_error()?;
        Ok(DepthRenderer { ctx, pipelines, targets: None, slots: Vec::new() })
    }

    /// The GPU context.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// Uploads a mesh for drawing, both faces drawn.
    pub fn upload(&self, mesh: &TriMesh) -> GpuMesh {
        self.upload_with(mesh, false)
    }

    /// Uploads a closed, outward-wound mesh (see `GpuMesh::upload_with`).
    pub fn upload_closed(&self, mesh: &TriMesh) -> GpuMesh {
        self.upload_with(mesh, true)
    }

    /// [`DepthRenderer::upload_closed`] when `closed`, else [`DepthRenderer::upload`].
    pub fn upload_with(&self, mesh: &TriMesh, closed: bool) -> GpuMesh {
        GpuMesh::upload_with(&self.ctx, &self.pipelines.surface, mesh, closed)
    }

    /// Renders one frame.
    pub fn render(
        &mut self,
        request: &FrameRequest,
        outputs: Outputs,
    ) -> Result<Frame, RenderError> {
        let mut out = None;
        self.render_batch(std::slice::from_ref(request), outputs, |_, f| {
            out = Some(f);
            Ok(())
        })?;
        out.ok_or_else(|| RenderError::Gpu("no frame produced".into()))
    }

    /// Renders many frames, handing each to `sink` in order. Frames are
    /// drawn as tiles of one target, up to 16 a pass, with the next pass
    /// rendering while the previous one is read back. All requests must
    /// share one image size. Same as `render_indexed(0, …)`.
    pub fn render_batch<E>(
        &mut self,
        requests: &[FrameRequest],
        outputs: Outputs,
        sink: impl FnMut(usize, Frame) -> Result<(), E>,
    ) -> Result<RenderStats, E>
    where
        E: From<RenderError>,
    {
        self.render_indexed(0, requests, outputs, sink)
    }

    /// Renders frames whose global indices start at `first_index`: frame
    /// with global index g is drawn in tile g mod (tiles per pass).
    ///
    /// Why: the rasterizer snaps vertices to a sub-pixel grid after adding
    /// the tile's offset in float, so the same frame drawn in another tile
    /// can differ in the last bits (µm in depth, rarely an edge pixel).
    /// Tying the tile to the global index makes the bytes of a frame
    /// depend only on the frame, however the work is split into calls.
    /// `sink` gets indices relative to `requests`.
    pub fn render_indexed<E>(
        &mut self,
        first_index: u64,
        requests: &[FrameRequest],
        outputs: Outputs,
        mut sink: impl FnMut(usize, Frame) -> Result<(), E>,
    ) -> Result<RenderStats, E>
    where
        E: From<RenderError>,
    {
        let start = Instant::now();
        let mut stats = RenderStats { frames: requests.len(), ..Default::default() };
        let Some(first) = requests.first() else {
            return Ok(stats);
        };
        let (w, h) = (first.intrinsics.width, first.intrinsics.height);
        self.prepare(requests, w, h)?;
        let layout = self
            .targets
            .as_ref()
            .map(|t| t.layout)
            .ok_or_else(|| RenderError::Gpu("no targets".into()))?;
        let cap = layout.capacity();
        let mut pending: Option<InFlight> = None;
        let mut result = Ok(());
        let mut tile0 = (first_index % u64::from(cap)) as u32;
        let mut pos = 0usize;
        let mut b = 0usize;
        while pos < requests.len() {
            let take = ((cap - tile0) as usize).min(requests.len() - pos);
            let chunk = &requests[pos..pos + take];
            let flight = self.submit(b % 2, pos, tile0, chunk, outputs, true);
            pos += take;
            tile0 = 0;
            b += 1;
            let flight = match flight {
                Ok(f) => f,
                Err(e) => {
                    result = Err(E::from(e));
                    break;
                }
            };
            stats.batches += 1;
            if let Some(prev) = pending.replace(flight) {
                result = self.finish(prev, &mut stats, &mut sink);
                if result.is_err() {
                    break;
                }
            }
        }
        if let Some(prev) = pending.take() {
            if result.is_ok() {
                result = self.finish(prev, &mut stats, &mut sink);
            } else {
                // Leave no buffer mapped, so the renderer stays usable.
                self.discard(prev);
            }
        }
        result?;
        stats.total = start.elapsed();
        Ok(stats)
    }

    /// Waits for a batch whose frames are not wanted and unmaps its buffers.
    fn discard(&self, f: InFlight) {
        let _ = self.wait(Some(f.submission));
        for k in read_targets(f.outputs) {
            self.slots[f.slot].readback[k].unmap();
        }
    }

    /// Renders the frames without reading them back and waits for the GPU:
    /// the pure draw cost, for benchmarks.
    pub fn draw_only(
        &mut self,
        requests: &[FrameRequest],
        outputs: Outputs,
    ) -> Result<Duration, RenderError> {
        let start = Instant::now();
        let Some(first) = requests.first() else {
            return Ok(Duration::ZERO);
        };
        self.prepare(requests, first.intrinsics.width, first.intrinsics.height)?;
        let per_pass = self.targets.as_ref().map_or(1, |t| t.layout.capacity() as usize);
        let mut last = None;
        for (b, chunk) in requests.chunks(per_pass).enumerate() {
            // Alternate slots so uniforms are never rewritten while in use.
            last = Some(self.submit(b % 2, 0, 0, chunk, outputs, false)?.submission);
            if b % 2 == 1 {
                self.wait(last.clone())?;
            }
        }
        self.wait(last)?;
        Ok(start.elapsed())
    }

    /// Validates the requests and makes sure targets and slots fit them.
    fn prepare(&mut self, requests: &[FrameRequest], w: u32, h: u32) -> Result<(), RenderError> {
        let mut max_items = 0usize;
        for (i, r) in requests.iter().enumerate() {
            r.intrinsics.validate().map_err(|e| RenderError::Request(format!("frame {i}: {e}")))?;
            if (r.intrinsics.width, r.intrinsics.height) != (w, h) {
                return Err(RenderError::Request(format!(
                    "frame {i} is {}x{} but the batch is {w}x{h}",
                    r.intrinsics.width, r.intrinsics.height
                )));
            }
            max_items = max_items.max(r.items.len());
        }
        let max_dim = self.ctx.limits.max_texture_dimension_2d.min(8192);
        let layout = TileLayout::new(w, h, MAX_TILES, max_dim);
        if self.targets.as_ref().map(|t| t.layout) != Some(layout) {
            self.targets = Some(Targets::new(&self.ctx.device, layout));
            self.slots.clear();
        }
        let need = (u64::from(layout.capacity()) * max_items as u64).max(16);
        if self.slots.first().is_none_or(|s| s.uniform_slots < need) {
            let slots = need.next_power_of_two();
            self.slots = (0..2)
                .map(|_| Slot::new(&self.ctx.device, &self.pipelines, layout, slots))
                .collect();
        }
        Ok(())
    }

    /// Encodes and submits one pass over up to one atlas of frames.
    fn submit(
        &mut self,
        slot_index: usize,
        first: usize,
        tile0: u32,
        chunk: &[FrameRequest],
        outputs: Outputs,
        readback: bool,
    ) -> Result<InFlight, RenderError> {
        let targets = self.targets.as_ref().ok_or_else(|| RenderError::Gpu("no targets".into()))?;
        let layout = targets.layout;
        let slot = &self.slots[slot_index];
        let mut uniforms = Vec::new();
        let neutral = Shading::neutral();
        for r in chunk {
            let proj = r.intrinsics.clip_constants();
            let shading = r.shading.as_ref().unwrap_or(&neutral);
            for (i, item) in r.items.iter().enumerate() {
                let nocs = item.nocs && outputs.nocs;
                let u = DrawUniform::new(&item.model, proj, nocs, item.mask_id, shading, i);
                let mut bytes = [0u8; UNIFORM_SLOT as usize];
                bytes[..std::mem::size_of::<DrawUniform>()].copy_from_slice(bytemuck::bytes_of(&u));
                uniforms.extend_from_slice(&bytes);
            }
        }
        if !uniforms.is_empty() {
            self.ctx.queue.write_buffer(&slot.uniforms, 0, &uniforms);
        }
        let mut encoder = self.ctx.device.create_command_encoder(&Default::default());
        {
            let clear = |v: f64| wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color { r: v, g: 0.0, b: 0.0, a: 0.0 }),
                store: wgpu::StoreOp::Store,
            };
            let attach = |view, v| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: clear(v),
                })
            };
            let mut colors = vec![attach(&targets.views[1], f64::from(MASK_BACKGROUND))];
            if outputs.nocs {
                colors.push(attach(&targets.views[2], 0.0));
            }
            if outputs.color {
                colors.push(attach(&targets.views[3], 0.0));
            }
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("frames"),
                color_attachments: &colors,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.views[0],
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let mut bound: Option<(bool, bool)> = None;
            let mut draw = 0u64;
            for (i, r) in chunk.iter().enumerate() {
                let (x, y) = layout.origin(tile0 + i as u32);
                pass.set_viewport(
                    x as f32,
                    y as f32,
                    layout.width as f32,
                    layout.height as f32,
                    0.0,
                    1.0,
                );
                pass.set_scissor_rect(x, y, layout.width, layout.height);
                for item in &r.items {
                    let surface = item.mesh.surface.as_ref().filter(|_| outputs.color);
                    let key = (item.mesh.closed, surface.is_some());
                    if bound != Some(key) {
                        pass.set_pipeline(self.pipelines.get(outputs, key.0, key.1));
                        bound = Some(key);
                    }
                    pass.set_bind_group(0, &slot.bind_group, &[(draw * UNIFORM_SLOT) as u32]);
                    if let Some(s) = surface {
                        pass.set_bind_group(1, &s.bind_group, &[]);
                        pass.set_vertex_buffer(1, s.attributes.slice(..));
                    }
                    pass.set_vertex_buffer(0, item.mesh.vertices.slice(..));
                    pass.set_index_buffer(item.mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..item.mesh.index_count, 0, 0..1);
                    draw += 1;
                }
            }
        }
        let count = chunk.len() as u32;
        if readback {
            let (aw, _) = layout.atlas_size();
            let textures = [
                (&targets.zbuf, wgpu::TextureAspect::DepthOnly),
                (&targets.mask, wgpu::TextureAspect::All),
                (&targets.nocs, wgpu::TextureAspect::All),
                (&targets.color, wgpu::TextureAspect::All),
            ];
            for k in read_targets(outputs) {
                let (tex, aspect) = textures[k];
                encoder.copy_texture_to_buffer(
                    wgpu::TexelCopyTextureInfo {
                        texture: tex,
                        mip_level: 0,
                        origin: wgpu::Origin3d::ZERO,
                        aspect,
                    },
                    wgpu::TexelCopyBufferInfo {
                        buffer: &slot.readback[k],
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(padded_row(aw, bytes_per_pixel(k))),
                            rows_per_image: None,
                        },
                    },
                    wgpu::Extent3d {
                        width: aw,
                        height: rows_read(k, &layout, tile0 + count),
                        depth_or_array_layers: 1,
                    },
                );
            }
        }
        let submission = self.ctx.queue.submit([encoder.finish()]);
        self.ctx.take_error()?;
        if readback {
            let (aw, _) = layout.atlas_size();
            for k in read_targets(outputs) {
                let buf = &slot.readback[k];
                let len = u64::from(padded_row(aw, bytes_per_pixel(k)))
                    * u64::from(rows_read(k, &layout, tile0 + count));
                buf.slice(..len).map_async(wgpu::MapMode::Read, |_| {});
            }
        }
        let backgrounds = chunk
            .iter()
            .map(|r| r.shading.as_ref().map_or(neutral.background, |s| s.background))
            .collect();
        Ok(InFlight { slot: slot_index, first, tile0, count, outputs, backgrounds, submission })
    }

    fn wait(&self, submission: Option<wgpu::SubmissionIndex>) -> Result<(), RenderError> {
        self.ctx
            .device
            .poll(wgpu::PollType::Wait { submission_index: submission, timeout: None })
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        self.ctx.take_error()
    }

    /// Waits for a batch, unpacks its tiles into frames and hands them on.
    fn finish<E: From<RenderError>>(
        &self,
        f: InFlight,
        stats: &mut RenderStats,
        sink: &mut impl FnMut(usize, Frame) -> Result<(), E>,
    ) -> Result<(), E> {
        let t0 = Instant::now();
        self.wait(Some(f.submission))?;
        let t1 = Instant::now();
        stats.gpu_wait += t1 - t0;
        let layout =
            self.targets.as_ref().ok_or_else(|| RenderError::Gpu("no targets".into()))?.layout;
        let slot = &self.slots[f.slot];
        let (aw, _) = layout.atlas_size();
        let mut frames: Vec<Frame> = Vec::with_capacity(f.count as usize);
        {
            let mut views = [None, None, None, None];
            for k in read_targets(f.outputs) {
                let len = u64::from(padded_row(aw, bytes_per_pixel(k)))
                    * u64::from(rows_read(k, &layout, f.tile0 + f.count));
                let view = slot.readback[k]
                    .slice(..len)
                    .get_mapped_range()
                    .map_err(|e| RenderError::Gpu(format!("read-back map failed: {e}")))?;
                views[k] = Some(view);
            }
            let missing = || RenderError::Gpu("a read-back buffer was not mapped".into());
            let zview = views[0].as_ref().ok_or_else(missing)?;
            let mview = views[1].as_ref().ok_or_else(missing)?;
            let (w, h) = (layout.width as usize, layout.height as usize);
            // Mapped ranges start at offset 0 of their buffer, which is aligned.
            let zbuf: &[f32] = bytemuck::try_cast_slice(&zview[..]).map_err(|e| {
                RenderError::Gpu(format!("depth read-back is not f32-aligned: {e}"))
            })?;
            for i in 0..f.count {
                let (ox, oy) = layout.origin(f.tile0 + i);
                let (ox, oy) = (ox as usize, oy as usize);
                // Filled row by row below: no zeroing pass over memory about to be written.
                let mut depth: Vec<f32> = Vec::with_capacity(w * h);
                let mut mask: Vec<u8> = Vec::with_capacity(w * h);
                let mut nocs = f.outputs.nocs.then(|| vec![0u8; w * h * 3]);
                let mut color = f.outputs.color.then(|| vec![0u8; w * h * 3]);
                let drow = padded_row(aw, 4) as usize;
                let mrow = padded_row(aw, 1) as usize;
                for y in 0..h {
                    let row = (oy + y) * drow / 4 + ox;
                    depth.extend(zbuf[row..row + w].iter().map(|&d| depth_from_zbuf(d)));
                    mask.extend_from_slice(&mview[(oy + y) * mrow + ox..(oy + y) * mrow + ox + w]);
                    // RGBA8 rows to RGB8, row by row; the colour image takes the frame's
                    // background where nothing was drawn (depth 0), in the same pass.
                    let rgba = |k: usize| {
                        views[k]
                            .as_ref()
                            .map(|v| &v[(oy + y) * drow + ox * 4..(oy + y) * drow + (ox + w) * 4])
                    };
                    if let (Some(out), Some(src)) = (nocs.as_mut(), rgba(2)) {
                        let dst = &mut out[y * w * 3..(y + 1) * w * 3];
                        for (d, s) in dst.chunks_exact_mut(3).zip(src.chunks_exact(4)) {
                            d.copy_from_slice(&s[..3]);
                        }
                    }
                    if let (Some(out), Some(src)) = (color.as_mut(), rgba(3)) {
                        let background = &f.backgrounds[i as usize];
                        let dst = &mut out[y * w * 3..(y + 1) * w * 3];
                        let zrow = &depth[y * w..(y + 1) * w];
                        for ((d, s), &z) in
                            dst.chunks_exact_mut(3).zip(src.chunks_exact(4)).zip(zrow)
                        {
                            d.copy_from_slice(if z == 0.0 { background } else { &s[..3] });
                        }
                    }
                }
                frames.push(Frame {
                    width: layout.width,
                    height: layout.height,
                    depth,
                    mask,
                    nocs,
                    color,
                });
            }
        }
        for k in read_targets(f.outputs) {
            slot.readback[k].unmap();
        }
        stats.readback += t1.elapsed();
        for (i, frame) in frames.into_iter().enumerate() {
            sink(f.first + i, frame)?;
        }
        Ok(())
    }
}
