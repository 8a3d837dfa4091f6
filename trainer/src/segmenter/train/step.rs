//! One batch's gradients for `train-segmenter`: its micro-batches' forward and backward
//! passes, on one thread per core on the CPU (as SAR-Net's step, `train/step.rs`), each
//! thread with its own copy of the weights. The parts are returned in micro-batch order, so
//! the caller's sums, and so the step, do not depend on the number of threads.

use burn::tensor::Device;

use super::batches::{input, Batch};
use super::loss::{cross_entropy_sum, host_grads};
use crate::segmenter::graph::PoolDraws;
use crate::segmenter::SegWeights;
use crate::train::step::{cpu_threads, micro_batch_ranges, round_robin};

/// A micro-batch's scaled loss and its host gradients, per parameter.
pub(super) type Part = (f32, Vec<Vec<f32>>);

/// The loss (times `scale`) and gradients of samples `start..end` of `b`, for each
/// micro-batch of at most `micro` samples of the batch's `samples`, in order.
#[allow(clippy::too_many_arguments)]
pub(super) fn micro_batch_parts(
    weights: &SegWeights,
    b: &Batch,
    samples: usize,
    micro: usize,
    n: usize,
    d: &PoolDraws,
    scale: f64,
    dev: &Device,
) -> Vec<Part> {
    let ranges = micro_batch_ranges(samples, micro);
    let run = |model: &crate::segmenter::Gcn3d, (start, end): (usize, usize)| -> Part {
        let logits = model.forward(&input(b, start..end, n, d, dev));
        let loss = cross_entropy_sum(logits, &b.targets[start * n..end * n], dev).mul_scalar(scale);
        let value = loss.clone().into_scalar::<f32>();
        (value, host_grads(model, &loss.backward()))
    };
    let threads = cpu_threads(dev, ranges.len());
    if threads <= 1 {
        let model = weights.to_model(dev);
        return ranges.iter().map(|&r| run(&model, r)).collect();
    }
    round_robin(
        threads,
        ranges.len(),
        |_| weights.to_model(dev),
        |model, _, i| run(model, ranges[i]),
    )
}
