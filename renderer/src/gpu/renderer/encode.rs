//! Encoding one pass: the frames' draw uniforms, the render pass over their
//! tiles and the copies of the targets into a slot's read-back buffers.

use super::super::pipeline::DrawUniform;
use super::super::{FrameRequest, Outputs, RenderError, Shading};
use super::targets::{bytes_per_pixel, padded_row, read_targets, rows_read, UNIFORM_SLOT};
use super::{DepthRenderer, InFlight};
use crate::frame::MASK_BACKGROUND;

impl DepthRenderer {
    /// Encodes and submits one pass over up to one atlas of frames.
    pub(super) fn submit(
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
}
