//! Adam (β1 0.9, β2 0.999, ε 1e-8, no weight decay), PyTorch's update rule, with its state
//! kept per layer in [`LAYERS`](crate::model::LAYERS) order so it can be checkpointed by name.
//!
//! For each parameter p with gradient g at step t:
//! `m ← β1·m + (1−β1)·g`, `v ← β2·v + (1−β2)·g²`,
//! `p ← p − (lr / (1−β1ᵗ)) · m / (√v / √(1−β2ᵗ) + ε)`.

use burn::module::Param;
use burn::nn::Linear;
use burn::tensor::{Device, Gradients, Tensor, TensorData};

use crate::model::architecture::LAYERS;
use crate::model::network::SarNet;
use crate::model::weights::{tensor_values, transpose, HostLayer, HostWeights};

/// Adam's hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdamConfig {
    /// β1.
    pub beta1: f64,
    /// β2.
    pub beta2: f64,
    /// ε.
    pub eps: f64,
}

impl Default for AdamConfig {
    /// PyTorch's defaults, as the reference uses them (spec §3.6).
    fn default() -> Self {
        AdamConfig { beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

/// First and second moments of one layer, on the compute device, burn layout.
#[derive(Debug, Clone)]
struct Moments {
    m_w: Tensor<2>,
    v_w: Tensor<2>,
    m_b: Tensor<1>,
    v_b: Tensor<1>,
}

/// The optimiser and its state.
#[derive(Debug, Clone)]
pub struct Adam {
    config: AdamConfig,
    step: u64,
    moments: Vec<Moments>,
}

/// Adam's state on the host: the step count and the moments in PyTorch layout (the same
/// layout as model weights).
#[derive(Debug, Clone, PartialEq)]
pub struct AdamHostState {
    /// Steps taken.
    pub step: u64,
    /// First moments.
    pub m: HostWeights,
    /// Second moments.
    pub v: HostWeights,
}

impl Adam {
    /// A fresh optimiser (moments zero) for a network on `device`.
    pub fn new(config: AdamConfig, device: &Device) -> Self {
        let zeros = HostWeights {
            layers: LAYERS
                .iter()
                .map(|s| HostLayer {
                    weight: vec![0.0; s.d_in * s.d_out],
                    bias: vec![0.0; s.d_out],
                })
                .collect(),
        };
        Self::from_host(config, &AdamHostState { step: 0, m: zeros.clone(), v: zeros }, device)
    }

    /// Restores a checkpointed state.
    pub fn from_host(config: AdamConfig, state: &AdamHostState, device: &Device) -> Self {
        let device = device.clone().inner();
        let to_w = |l: &HostLayer, i: usize| {
            let s = &LAYERS[i];
            Tensor::<2>::from_data(
                TensorData::new(transpose(&l.weight, s.d_out, s.d_in), [s.d_in, s.d_out]),
                &device,
            )
        };
        let to_b = |l: &HostLayer| {
            Tensor::<1>::from_data(TensorData::new(l.bias.clone(), [l.bias.len()]), &device)
        };
        let moments = (0..LAYERS.len())
            .map(|i| Moments {
                m_w: to_w(&state.m.layers[i], i),
                v_w: to_w(&state.v.layers[i], i),
                m_b: to_b(&state.m.layers[i]),
                v_b: to_b(&state.v.layers[i]),
            })
            .collect();
        Adam { config, step: state.step, moments }
    }

    /// The state on the host, for a checkpoint.
    pub fn to_host(&self) -> AdamHostState {
        let layer = |w: &Tensor<2>, b: &Tensor<1>, i: usize| HostLayer {
            weight: transpose(&tensor_values(w.clone()), LAYERS[i].d_in, LAYERS[i].d_out),
            bias: tensor_values(b.clone()),
        };
        AdamHostState {
            step: self.step,
            m: HostWeights {
                layers: self
                    .moments
                    .iter()
                    .enumerate()
                    .map(|(i, m)| layer(&m.m_w, &m.m_b, i))
                    .collect(),
            },
            v: HostWeights {
                layers: self
                    .moments
                    .iter()
                    .enumerate()
                    .map(|(i, m)| layer(&m.v_w, &m.v_b, i))
                    .collect(),
            },
        }
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// One Adam step on every parameter of `model` with the gradients of a backward pass.
    pub fn step(&mut self, model: SarNet, grads: &Gradients, lr: f64) -> SarNet {
        let grads = LayerGrads::from_backward(&model, grads);
        self.step_with(model, &grads, lr)
    }

    /// One Adam step with explicit per-layer gradients (e.g. accumulated over micro-batches),
    /// in [`LAYERS`] order, on the compute device without autodiff.
    pub fn step_with(&mut self, model: SarNet, grads: &[LayerGrads], lr: f64) -> SarNet {
        assert_eq!(grads.len(), LAYERS.len(), "one gradient per layer");
        self.step += 1;
        let t = self.step as i32;
        let c = self.config;
        let bc1 = 1.0 - c.beta1.powi(t);
        let bc2_sqrt = (1.0 - c.beta2.powi(t)).sqrt();
        let step_size = lr / bc1;
        let layers: Vec<Linear> = model
            .into_layers()
            .into_iter()
            .zip(self.moments.iter_mut())
            .zip(grads)
            .map(|((layer, moments), grad)| {
                let weight = update(
                    layer.weight,
                    grad.weight.clone(),
                    &mut moments.m_w,
                    &mut moments.v_w,
                    c,
                    step_size,
                    bc2_sqrt,
                );
                let bias = layer.bias.map(|b| {
                    update(
                        b,
                        grad.bias.clone(),
                        &mut moments.m_b,
                        &mut moments.v_b,
                        c,
                        step_size,
                        bc2_sqrt,
                    )
                });
                Linear { weight, bias }
            })
            .collect();
        SarNet::from_layers(layers)
    }
}

/// The gradient of one layer's weight (`[d_in, d_out]`, burn layout) and bias.
#[derive(Debug, Clone)]
pub struct LayerGrads {
    /// Weight gradient.
    pub weight: Tensor<2>,
    /// Bias gradient.
    pub bias: Tensor<1>,
}

impl LayerGrads {
    /// The gradients of every layer of `model` from a backward pass (zeros where a
    /// parameter got none).
    pub fn from_backward(model: &SarNet, grads: &Gradients) -> Vec<LayerGrads> {
        model
            .layers()
            .into_iter()
            .map(|layer| {
                let w = layer.weight.val();
                let weight = w.grad(grads).unwrap_or_else(|| w.clone().inner().zeros_like());
                let bias = layer
                    .bias
                    .as_ref()
                    .map(|b| {
                        let b = b.val();
                        b.grad(grads).unwrap_or_else(|| b.clone().inner().zeros_like())
                    })
                    .expect("every SAR-Net layer has a bias");
                LayerGrads { weight, bias }
            })
            .collect()
    }

    /// Adds `other` element-wise (gradient accumulation).
    pub fn accumulate(all: &mut [LayerGrads], other: Vec<LayerGrads>) {
        for (a, b) in all.iter_mut().zip(other) {
            a.weight = a.weight.clone() + b.weight;
            a.bias = a.bias.clone() + b.bias;
        }
    }
}

fn update<const D: usize>(
    param: Param<Tensor<D>>,
    grad: Tensor<D>,
    m: &mut Tensor<D>,
    v: &mut Tensor<D>,
    c: AdamConfig,
    step_size: f64,
    bc2_sqrt: f64,
) -> Param<Tensor<D>> {
    param.map(|tensor| {
        let new_m = m.clone().mul_scalar(c.beta1) + grad.clone().mul_scalar(1.0 - c.beta1);
        let new_v = v.clone().mul_scalar(c.beta2) + grad.square().mul_scalar(1.0 - c.beta2);
        let denom = new_v.clone().sqrt().div_scalar(bc2_sqrt).add_scalar(c.eps);
        let value = tensor.inner() - (new_m.clone() / denom).mul_scalar(step_size);
        *m = new_m;
        *v = new_v;
        Tensor::from_inner(value).require_grad()
    })
}
