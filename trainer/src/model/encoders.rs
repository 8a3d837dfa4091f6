//! Feature extractors: the point encoder (spec §3.1) and the template branch (spec §3.2).

use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::activation::relu;
use burn::tensor::module::linear;
use burn::tensor::{Tensor, TensorData};

use super::host_epilogue::{gemm_product, instance_norm_relu, runs_on_host, small_product};
use super::layers::{instance_norm, max_over_points, mlp};
use super::weights::tensor_values;

/// Point encoder (`posefeat` on P, `transfeat` on G): five per-point layers
/// 3→64→64→128→256→512, each Linear → InstanceNorm (no affine) → ReLU. The global feature is
/// the max over points of layers 3, 4 and 5, concatenated: 896 channels.
#[derive(Module, Debug)]
pub struct PointEncoder {
    /// The five per-point layers.
    pub layers: Vec<Linear>,
}

impl PointEncoder {
    /// `points` `[B, N, 3]` → global feature `[B, 896]`.
    pub fn forward(&self, points: Tensor<3>) -> Tensor<2> {
        if runs_on_host(&points.device()) {
            return self.forward_on_host(points);
        }
        let mut x = points;
        let mut pooled = Vec::with_capacity(3);
        for (i, layer) in self.layers.iter().enumerate() {
            // The bias is left out, as on the host: the centring removes it, so it changes no
            // output and gets no gradient (Adam then leaves it as it is).
            x = relu(instance_norm(linear(x, layer.weight.val(), None)));
            if i >= 2 {
                // The same values either way; the tree is faster without autodiff, `max_dim`'s
                // backward is cheaper than the tree's slices (see `max_over_points`).
                pooled.push(if x.is_tracked() {
                    x.clone().max_dim(1)
                } else {
                    max_over_points(x.clone())
                });
            }
        }
        Tensor::cat(pooled, 2).squeeze_dim(1)
    }

    /// [`PointEncoder::forward`] with each layer's product, instance norm, ReLU and pooling on
    /// the host ([`super::host_epilogue`]), the activations in buffers of their own from layer
    /// to layer. The bias is left out: the centring removes it.
    fn forward_on_host(&self, points: Tensor<3>) -> Tensor<2> {
        let device = points.device();
        let b = points.dims()[0];
        let mut x = tensor_values(points);
        let mut pooled = Vec::with_capacity(3);
        for (i, layer) in self.layers.iter().enumerate() {
            let [k, c] = layer.weight.dims();
            let mut max = vec![0f32; if i >= 2 { b * c } else { 0 }];
            let w = tensor_values(layer.weight.val());
            // xyz in: a host product, not a gemm with an inner dimension of 3.
            x = if i == 0 { small_product(&x, &w, k, c) } else { gemm_product(&x, &w, k, c) };
            instance_norm_relu(&mut x, b, c, (i >= 2).then_some(max.as_mut_slice()));
            if i >= 2 {
                pooled.push((c, max));
            }
        }
        let width: usize = pooled.iter().map(|(c, _)| c).sum();
        let mut global = Vec::with_capacity(b * width);
        for s in 0..b {
            for (c, max) in &pooled {
                global.extend_from_slice(&max[s * c..(s + 1) * c]);
            }
        }
        Tensor::from_data(TensorData::new(global, [b, width]), &device)
    }
}

/// Template branch: `category_local` (3→64→64→64, ReLU after each) gives per-point features;
/// `category_global` (64→128→1024, ReLU after each) then the **mean** over the 36 points gives
/// the template's global feature.
#[derive(Module, Debug)]
pub struct TemplateBranch {
    /// `category_local`, three layers.
    pub local: Vec<Linear>,
    /// `category_global`, two layers.
    pub global: Vec<Linear>,
}

/// Outputs of [`TemplateBranch::forward`].
#[derive(Debug, Clone)]
pub struct TemplateFeatures {
    /// Per-point local feature `[B, 36, 64]`.
    pub local: Tensor<3>,
    /// Global feature `[B, 1024]`.
    pub global: Tensor<2>,
}

impl TemplateBranch {
    /// `template` `[B, 36, 3]` → local and global features.
    pub fn forward(&self, template: Tensor<3>) -> TemplateFeatures {
        let local = mlp(&self.local, template, false);
        let global = mlp(&self.global, local.clone(), false).mean_dim(1).squeeze_dim(1);
        TemplateFeatures { local, global }
    }
}
