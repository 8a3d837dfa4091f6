//! One optimisation step: forward (teacher forcing), losses, backward and Adam, with the
//! batch optionally split into micro-batches whose gradients are accumulated.
//!
//! Every loss of spec §3.5 is a mean over equally sized samples, so the batch loss is
//! `Σ_c (b_c / B) · loss_c` over micro-batches `c` of `b_c` samples, and so is its gradient:
//! the step is the full-batch step up to float rounding. Smaller micro-batches keep the
//! activations small (cache-friendly, and below the allocator's fresh-pages threshold on
//! the CPU), which makes the CPU backend faster.

use burn::tensor::Device;

use super::adam::{Adam, LayerGrads};
use super::loader::HostBatch;
use crate::model::loss::losses;
use crate::model::network::{CoarseShape, SarNet};

/// Default samples per micro-batch on the CPU backend.
pub const DEFAULT_MICRO_BATCH: usize = 8;

/// Runs one training step on `batch` in micro-batches of at most `micro` samples and returns
/// the updated model and the batch's five losses `[total, sa, sc, oc, os]` (before the step).
pub fn train_step(
    model: SarNet,
    adam: &mut Adam,
    batch: &HostBatch,
    micro: usize,
    lr: f64,
    device: &Device,
) -> (SarNet, [f32; 5]) {
    let b = batch.len();
    let micro = micro.clamp(1, b.max(1));
    let mut grads: Option<Vec<LayerGrads>> = None;
    let mut values = [0.0f32; 5];
    let mut start = 0;
    while start < b {
        let end = (start + micro).min(b);
        let part;
        let chunk = if start == 0 && end == b {
            batch
        } else {
            part = batch.slice(start, end);
            &part
        };
        let input = chunk.input(device);
        let targets = chunk.targets(device);
        let out = model.forward(&input, CoarseShape::GroundTruth(targets.sc.clone()));
        let loss = losses(&out, &targets);
        let share = (end - start) as f32 / b as f32;
        for (v, l) in values.iter_mut().zip(loss.values()) {
            *v += l * share;
        }
        let backward = if end - start == b {
            loss.total.backward()
        } else {
            loss.total.mul_scalar(share).backward()
        };
        let chunk_grads = LayerGrads::from_backward(&model, &backward);
        match grads.as_mut() {
            None => grads = Some(chunk_grads),
            Some(all) => LayerGrads::accumulate(all, chunk_grads),
        }
        start = end;
    }
    let grads = grads.expect("a batch has at least one sample");
    (adam.step_with(model, &grads, lr), values)
}
