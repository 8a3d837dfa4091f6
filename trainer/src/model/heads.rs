//! The four output heads (spec §3.3). Each has 18 outputs, 3 per category.

use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::Tensor;

use super::layers::{mlp, select_category, split_first_layer};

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
        let hidden = split_first_layer(&self.layers[0], point, global);
        let out = mlp(&self.layers[1..], hidden, true);
        select_category(out, one_hot)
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
