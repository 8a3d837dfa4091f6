//! Building blocks shared by the SAR-Net sub-networks (spec §3).
//!
//! Every PyTorch `Conv1d(a, b, 1)` of the reference is a per-point linear layer. Here points
//! are rows: activations are `[B, N, C]` and a layer is a burn [`Linear`] whose weight is
//! `[C_in, C_out]`, so each layer is one batched matrix product on every backend.

use burn::module::Param;
use burn::nn::Linear;
use burn::tensor::activation::relu;
use burn::tensor::module::linear;
use burn::tensor::{Device, Tensor, TensorData};

/// Epsilon of PyTorch's `InstanceNorm1d` (and of burn's `InstanceNorm`).
pub const INSTANCE_NORM_EPS: f64 = 1e-5;

/// Number of object categories; every head has `3 * CATEGORIES` outputs (spec §3.3).
pub const CATEGORIES: usize = sarnet_renderer::Category::ALL.len();

/// `InstanceNorm1d(affine = False, track_running_stats = False)` over the point axis of a
/// `[B, N, C]` activation: per sample and channel, subtract the mean over the N points and
/// divide by `sqrt(biased variance + 1e-5)`. It has no parameters.
///
/// The variance is the mean of the squared centred values, built from `mean_dim` and
/// element-wise products: on burn-flex a reduction over the point axis by `var_mean_bias`
/// took 3.4 ms on `[1, 2048, 512]` where these steps take 1.0 ms (same values, the same
/// two-pass formula). The centred values are multiplied by the reciprocal of the `[B, 1, C]`
/// deviation rather than divided by it: a product's backward makes two passes over the
/// `[B, N, C]` gradient where a quotient's makes four.
pub fn instance_norm(x: Tensor<3>) -> Tensor<3> {
    let centred = x.clone() - x.mean_dim(1);
    let var = (centred.clone() * centred.clone()).mean_dim(1);
    centred * (var + INSTANCE_NORM_EPS).sqrt().recip()
}

/// The maximum over the point axis of a `[B, N, C]` activation, `[B, 1, C]`: `max_dim(1)`,
/// computed as a tree of element-wise maxima of the two halves of the points. On burn-flex
/// `max_dim(1)` reduces the strided point axis one element at a time (2.9 ms on
/// `[1, 2048, 512]`), the halving tree 0.8 ms. Its backward (a zero-padded gradient for every
/// slice of every level) is slower than `max_dim`'s, so the encoders use it only where no
/// gradient is tracked (inference and validation).
pub fn max_over_points(mut x: Tensor<3>) -> Tensor<3> {
    loop {
        let [b, n, c] = x.dims();
        if n == 1 {
            return x;
        }
        let half = n.div_ceil(2);
        let low = x.clone().slice([0..b, 0..n - half, 0..c]);
        let high = x.clone().slice([0..b, half..n, 0..c]);
        let pairs = low.max_pair(high);
        x = if n % 2 == 1 {
            // Odd n: row `half - 1` has no partner and is carried to the next level.
            Tensor::cat(vec![pairs, x.slice([0..b, half - 1..half, 0..c])], 1)
        } else {
            pairs
        };
    }
}

/// Builds a [`Linear`] from host data: `weight` row-major `[d_in, d_out]`, `bias` `[d_out]`.
pub fn linear_from_host(
    weight: Vec<f32>,
    bias: Vec<f32>,
    d_in: usize,
    d_out: usize,
    device: &Device,
) -> Linear {
    debug_assert_eq!(weight.len(), d_in * d_out);
    debug_assert_eq!(bias.len(), d_out);
    Linear {
        weight: Param::from_tensor(Tensor::from_data(
            TensorData::new(weight, [d_in, d_out]),
            device,
        )),
        bias: Some(Param::from_tensor(Tensor::from_data(TensorData::new(bias, [d_out]), device))),
    }
}

/// Applies `layers` in order with a ReLU after each one except, when `last_linear` is set,
/// the final layer (the linear output of a head).
pub fn mlp<const D: usize>(layers: &[Linear], mut x: Tensor<D>, last_linear: bool) -> Tensor<D> {
    let count = layers.len();
    for (i, layer) in layers.iter().enumerate() {
        x = layer.forward(x);
        if !(last_linear && i + 1 == count) {
            x = relu(x);
        }
    }
    x
}

/// First layer of a per-point head whose input is `[per-point features ; per-sample features]`
/// (spec §3.3: xyz and local features, then global features broadcast to every point).
///
/// The result equals the reference's concatenate-then-Conv1d, but the weight rows that see the
/// per-sample part are applied once per sample instead of once per point:
/// `relu(x_i · W_point + (g · W_global + b))`. `point` is `[B, M, k]` and `global` is
/// `[B, d_in - k]`; the output is `[B, M, d_out]`, after the ReLU.
pub fn split_first_layer(layer: &Linear, point: Tensor<3>, global: Tensor<2>) -> Tensor<3> {
    let weight = layer.weight.val();
    let [d_in, d_out] = weight.dims();
    let k = point.dims()[2];
    let w_point = weight.clone().slice([0..k, 0..d_out]);
    let w_global = weight.slice([k..d_in, 0..d_out]);
    let bias = layer.bias.as_ref().map(|b| b.val());
    let per_sample = linear(global, w_global, bias).unsqueeze_dim::<3>(1);
    relu(linear(point, w_point, None) + per_sample)
}

/// Picks, for each sample, the 3 output channels of its category from a head output of
/// `3 * CATEGORIES` channels: channels `3c .. 3c + 2` for category `c` (spec §3.3).
/// `x` is `[B, M, 18]`, `one_hot` is `[B, 1, 6, 1]` (see [`category_one_hot`]); the result is
/// `[B, M, 3]`.
pub fn select_category(x: Tensor<3>, one_hot: Tensor<4>) -> Tensor<3> {
    let [b, m, _] = x.dims();
    (x.reshape([b, m, CATEGORIES, 3]) * one_hot).sum_dim(2).reshape([b, m, 3])
}

/// The `[B, 1, 6, 1]` one-hot mask used by [`select_category`]. Categories must be `< 6`
/// (callers validate input first).
pub fn category_one_hot(categories: &[usize], device: &Device) -> Tensor<4> {
    let mut data = vec![0.0f32; categories.len() * CATEGORIES];
    for (b, &c) in categories.iter().enumerate() {
        data[b * CATEGORIES + c] = 1.0;
    }
    Tensor::from_data(TensorData::new(data, [categories.len(), 1, CATEGORIES, 1]), device)
}
