//! The training loss (cross-entropy over the 12 labels) and its gradients in host layout.

use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Tensor, TensorData};

use crate::model::weights::{tensor_values, transpose};
use crate::segmenter::architecture::{CLASSES, GRAPH_CONVS, HEAD};
use crate::segmenter::network::Gcn3d;

/// `Σ −log softmax(logits)[target]` of `[m, n, 12]` logits, one tensor element.
pub(super) fn cross_entropy_sum(logits: Tensor<3>, targets: &[usize], dev: &Device) -> Tensor<1> {
    let [m, n, _] = logits.dims();
    let mut hot = vec![0.0f32; m * n * CLASSES];
    for (i, &t) in targets.iter().enumerate() {
        hot[i * CLASSES + t] = 1.0;
    }
    let hot = Tensor::<3>::from_data(TensorData::new(hot, [m, n, CLASSES]), dev);
    (log_softmax(logits, 2) * hot).sum().neg()
}

/// The gradients of every tensor of [`crate::segmenter::architecture::params`], host layout.
pub(super) fn host_grads(model: &Gcn3d, grads: &burn::tensor::Gradients) -> Vec<Vec<f32>> {
    let g = |t: Tensor<2>| t.grad(grads).map(tensor_values);
    let g1 = |t: Tensor<1>| t.grad(grads).map(tensor_values);
    let shape = |n: usize| vec![0.0f32; n];
    let mut out = vec![g(model.surface.val()).unwrap_or_else(|| shape(3 * 128))];
    for (c, &(d_in, d_out)) in model.convs.iter().zip(&GRAPH_CONVS) {
        out.push(g(c.weights.val()).unwrap_or_else(|| shape(d_in * 2 * d_out)));
        out.push(g1(c.bias.val()).unwrap_or_else(|| shape(2 * d_out)));
        out.push(g(c.directions.val()).unwrap_or_else(|| shape(3 * d_out)));
    }
    for (l, &(_, d_in, d_out)) in model.head.iter().zip(&HEAD) {
        let w = g(l.weight.val()).unwrap_or_else(|| shape(d_in * d_out));
        out.push(transpose(&w, d_in, d_out));
        let b = l.bias.as_ref().and_then(|b| g1(b.val()));
        out.push(b.unwrap_or_else(|| shape(d_out)));
    }
    out
}
