//! The depth renderer: targets and pipelines created once, frames rendered
//! in tiled batches with two batches in flight. What a pass draws is encoded
//! in [`encode`], its tiles unpacked into frames in [`readback`]; the
//! textures and buffers both use are in [`targets`].

mod encode;
mod readback;
mod targets;

use super::pipeline::Pipelines;
use super::{FrameRequest, GpuContext, GpuMesh, Outputs, RenderError, TileLayout};
use crate::frame::Frame;
use crate::mesh::TriMesh;
use std::time::{Duration, Instant};
use targets::{read_targets, Slot, Targets};

/// Most images rendered as tiles of one target in one pass.
const MAX_TILES: u32 = 16;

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

    fn wait(&self, submission: Option<wgpu::SubmissionIndex>) -> Result<(), RenderError> {
        self.ctx
            .device
            .poll(wgpu::PollType::Wait { submission_index: submission, timeout: None })
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        self.ctx.take_error()
    }
}
