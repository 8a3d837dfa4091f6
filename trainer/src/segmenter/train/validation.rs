//! The validation figures of an epoch: loss, point accuracy and mean object IoU.

use sarnet_renderer::dataset::format::DatasetReader;

use super::batches::{batch_of, draws, input};
use super::loss::cross_entropy_sum;
use super::options::SegTrainOptions;
use crate::model::error::Result;
use crate::model::weights::tensor_values;
use crate::segmenter::architecture::CLASSES;
use crate::segmenter::inference::object_mask;
use crate::segmenter::SegWeights;

/// Validation loss, point accuracy and mean object IoU of `weights` on `set`.
pub(super) fn validate(
    weights: &SegWeights,
    set: &DatasetReader,
    q: usize,
    opts: &SegTrainOptions,
) -> Result<(f64, f64, f64)> {
    let dev = opts.backend.device()?;
    let model = weights.to_model(&dev);
    let n = opts.points;
    let (mut loss, mut right, mut total, mut iou_sum) = (0.0f64, 0usize, 0usize, 0.0f64);
    let indices: Vec<usize> = (0..set.len()).collect();
    for (k, chunk) in indices.chunks(opts.micro_batch.max(1)).enumerate() {
        // Fixed subsets and draws (epoch u64::MAX), so epochs compare like for like.
        let b = batch_of(set, chunk, q, n, opts.seed, u64::MAX)?;
        let d = draws(opts.seed, u64::MAX, k, n);
        let logits = model.forward(&input(&b, 0..chunk.len(), n, &d, &dev));
        loss += f64::from(cross_entropy_sum(logits.clone(), &b.targets, &dev).into_scalar::<f32>());
        let values = tensor_values(logits);
        for (s, &c) in b.categories.iter().enumerate() {
            let object = object_mask(&values[s * n * CLASSES..(s + 1) * n * CLASSES], c);
            let (mut inter, mut union) = (0usize, 0usize);
            for (j, &pred) in object.iter().enumerate() {
                let truth = b.targets[s * n + j] % 2 == 1;
                right += usize::from(pred == truth);
                inter += usize::from(pred && truth);
                union += usize::from(pred || truth);
            }
            total += n;
            iou_sum += if union == 0 { 1.0 } else { inter as f64 / union as f64 };
        }
    }
    Ok((
        loss / total.max(1) as f64,
        right as f64 / total.max(1) as f64,
        iou_sum / set.len().max(1) as f64,
    ))
}
