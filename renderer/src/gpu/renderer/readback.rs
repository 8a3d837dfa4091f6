//! Read-back: a submitted batch's mapped buffers unpacked into one frame a
//! tile (depth from the reversed-z buffer, mask, NOCS and colour as RGB8).

use super::super::pipeline::NEAR;
use super::super::RenderError;
use super::targets::{bytes_per_pixel, padded_row, read_targets, rows_read};
use super::{DepthRenderer, InFlight, RenderStats};
use crate::frame::Frame;
use std::time::Instant;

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

impl DepthRenderer {
    /// Waits for a batch, unpacks its tiles into frames and hands them on.
    pub(super) fn finish<E: From<RenderError>>(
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
