//! The four output heads (spec §3.3). Each has 18 outputs, 3 per category.

use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::module::linear;
use burn::tensor::{Tensor, TensorData};

use super::host_epilogue::{add_rows, gemm_product, runs_on_host, small_product};
use super::layers::{mlp, select_category, split_first_layer};
use super::weights::tensor_values;

/// A per-point head (deformation, sym, vote): 5 per-point layers ending in 18 linear outputs.
/// Its input is a per-point part followed by a per-sample global part (see
/// [`split_first_layer`]).
#[derive(Module, Debug)]
pub struct PointHead {
    /// The five layers; the first one's input is `[per-point ; global]`.
    pub layers: Vec<Linear>,
}

impl PointHead {
    /// `point` `[B, M, k]` and `global` `[B, d_in - k]` → the category's 3 outputs per point,
    /// `[B, M, 3]`. `one_hot` is the `[B, 1, 6, 1]` category mask.
    pub fn forward(&self, point: Tensor<3>, global: Tensor<2>, one_hot: Tensor<4>) -> Tensor<3> {
        let out = if runs_on_host(&point.device()) {
            self.forward_on_host(point, global)
        } else {
            let hidden = split_first_layer(&self.layers[0], point, global);
            mlp(&self.layers[1..], hidden, true)
        };
        select_category(out, one_hot)
    }

    /// The five layers with each bias (and the first layer's per-sample part) and ReLU added
    /// to the matrix product's buffer in one host pass ([`super::host_epilogue`]), the
    /// activations in buffers of their own from layer to layer; `[B, M, 18]`.
    fn forward_on_host(&self, point: Tensor<3>, global: Tensor<2>) -> Tensor<3> {
        let device = point.device();
        let [b, m, k] = point.dims();
        let first = &self.layers[0];
        let [d_in, d_out] = first.weight.dims();
        let weight = first.weight.val();
        let w_point = tensor_values(weight.clone().slice([0..k, 0..d_out]));
        let w_global = weight.slice([k..d_in, 0..d_out]);
        let bias = first.bias.as_ref().map(|b| b.val());
        let mut add = tensor_values(linear(global, w_global, bias));
        // The per-point part has a few inputs (xyz, or xyz and 64 template features at 36
        // points): a host product, not a gemm.
        let mut x = small_product(&tensor_values(point), &w_point, k, d_out);
        let mut c = d_out;
        let count = self.layers.len();
        for i in 0..count {
            add_rows(&mut x, &add, c, i + 1 < count);
            if let Some(next) = self.layers.get(i + 1) {
                let [next_in, next_out] = next.weight.dims();
                add = next
                    .bias
                    .as_ref()
                    .map_or_else(|| vec![0.0; next_out], |bias| tensor_values(bias.val()));
                x = gemm_product(&x, &tensor_values(next.weight.val()), next_in, next_out);
                c = next_out;
            }
        }
        Tensor::from_data(TensorData::new(x, [b, m, c]), &device)
    }
}

/// The size head `reg_size`: a fully connected MLP 896→512→256→64→18 on the coarse-shape
/// global feature.
#[derive(Module, Debug)]
pub struct SizeHead {
    /// The four layers.
    pub layers: Vec<Linear>,
}

impl SizeHead {
    /// `global` `[B, 896]` → normalised size `[B, 3]` of each sample's category.
    pub fn forward(&self, global: Tensor<2>, one_hot: Tensor<4>) -> Tensor<2> {
        let out = mlp(&self.layers, global.unsqueeze_dim::<3>(1), true);
        let [b, _, _] = out.dims();
        select_category(out, one_hot).reshape([b, 3])
    }
}
