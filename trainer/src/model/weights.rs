//! Network weights on the host, in PyTorch's layout: the bridge between the burn model, model
//! files, reference checkpoints and the reference initialisation (spec §3.4).

use burn::tensor::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;

use super::architecture::{LayerSpec, LAYERS};
use super::layers::linear_from_host;
use super::network::SarNet;

/// One layer's weights in PyTorch's layout: `weight` is row-major `[d_out, d_in]` (a Conv1d's
/// trailing kernel axis of 1 dropped), `bias` is `[d_out]`.
#[derive(Debug, Clone, PartialEq)]
pub struct HostLayer {
    /// `[d_out, d_in]`, row-major.
    pub weight: Vec<f32>,
    /// `[d_out]`.
    pub bias: Vec<f32>,
}

/// All 34 layers in [`LAYERS`] order.
#[derive(Debug, Clone, PartialEq)]
pub struct HostWeights {
    /// One entry per [`LAYERS`] entry.
    pub layers: Vec<HostLayer>,
}

/// Standard deviation of the reference weight initialisation (pose_manager.init_weights).
pub const INIT_STD: f64 = 0.02;

impl HostWeights {
    /// The reference initialisation: every weight from N(0, 0.02), every bias from PyTorch's
    /// default U(−1/√fan_in, 1/√fan_in). Drawn from a ChaCha20 stream seeded by `seed`, layer
    /// by layer in [`LAYERS`] order (weights, then biases), so a seed gives the same weights on
    /// every machine and backend.
    pub fn reference_init(seed: u64) -> Self {
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let layers = LAYERS
            .iter()
            .map(|spec| {
                let weight = (0..spec.d_in * spec.d_out)
                    .map(|_| (standard_normal(&mut rng) * INIT_STD) as f32)
                    .collect();
                let bias = uniform_fan_in(spec, spec.d_out, &mut rng);
                HostLayer { weight, bias }
            })
            .collect();
        HostWeights { layers }
    }

    /// Number of values (the parameter count).
    pub fn num_params(&self) -> usize {
        self.layers.iter().map(|l| l.weight.len() + l.bias.len()).sum()
    }

    /// Builds the burn network on `device` (transposing each weight to burn's `[d_in, d_out]`).
    ///
    /// # Panics
    /// If a layer's sizes disagree with [`LAYERS`]; every constructor of `HostWeights` in this
    /// crate checks them.
    pub fn to_model(&self, device: &Device) -> SarNet {
        assert_eq!(self.layers.len(), LAYERS.len(), "one layer per LAYERS entry");
        let layers = LAYERS
            .iter()
            .zip(&self.layers)
            .map(|(spec, layer)| {
                assert_eq!(layer.weight.len(), spec.d_in * spec.d_out, "{}", spec.key);
                assert_eq!(layer.bias.len(), spec.d_out, "{}", spec.key);
                linear_from_host(
                    transpose(&layer.weight, spec.d_out, spec.d_in),
                    layer.bias.clone(),
                    spec.d_in,
                    spec.d_out,
                    device,
                )
            })
            .collect();
        SarNet::from_layers(layers)
    }

    /// Reads the weights of a burn network back to the host.
    pub fn from_model(model: &SarNet) -> Self {
        let layers = LAYERS
            .iter()
            .zip(model.layers())
            .map(|(spec, linear)| {
                let weight = tensor_values(linear.weight.val());
                let bias = linear
                    .bias
                    .as_ref()
                    .map(|b| tensor_values(b.val()))
                    .unwrap_or_else(|| vec![0.0; spec.d_out]);
                HostLayer { weight: transpose(&weight, spec.d_in, spec.d_out), bias }
            })
            .collect();
        HostWeights { layers }
    }

    /// Each layer with its spec.
    pub fn iter(&self) -> impl Iterator<Item = (&'static LayerSpec, &HostLayer)> {
        LAYERS.iter().zip(&self.layers)
    }
}

/// The values of a tensor as f32, row-major.
pub fn tensor_values<const D: usize>(tensor: Tensor<D>) -> Vec<f32> {
    tensor.into_data().try_into_vec_as::<f32>().expect("float tensors convert to f32")
}

/// Transposes a row-major `[rows, cols]` matrix.
pub fn transpose(values: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; values.len()];
    for r in 0..rows {
        for c in 0..cols {
            out[c * rows + r] = values[r * cols + c];
        }
    }
    out
}

/// `n` draws from PyTorch's default U(±1/√fan_in) of layer `spec` (its bias init, and the
/// weight init of `--init torch`).
pub(crate) fn uniform_fan_in(spec: &LayerSpec, n: usize, rng: &mut ChaCha20Rng) -> Vec<f32> {
    let bound = 1.0 / (spec.d_in as f64).sqrt();
    (0..n).map(|_| rng.random_range(-bound..bound) as f32).collect()
}

/// One N(0, 1) draw by the Box–Muller transform (two uniforms per draw, no caching, so the
/// stream position depends only on the number of draws).
pub(crate) fn standard_normal(rng: &mut ChaCha20Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn init_is_seeded_and_has_reference_statistics() {
        let a = HostWeights::reference_init(7);
        let b = HostWeights::reference_init(7);
        let c = HostWeights::reference_init(8);
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.num_params(), super::super::architecture::PARAMETER_COUNT);
        // The big deformation.0 layer: 1987 x 512 weights should have std ≈ 0.02.
        let w = &a.layers[15].weight;
        let n = w.len() as f64;
        let mean = w.iter().map(|&v| v as f64).sum::<f64>() / n;
        let std = (w.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(mean.abs() < 1e-4, "mean {mean}");
        assert!((std - 0.02).abs() < 2e-4, "std {std}");
        // Biases of that layer lie in ±1/sqrt(1987).
        let bound = 1.0 / 1987f64.sqrt();
        assert!(a.layers[15].bias.iter().all(|&v| (v as f64).abs() <= bound));
    }

    #[test]
    fn transpose_round_trips() {
        let m: Vec<f32> = (0..6).map(|v| v as f32).collect();
        let t = transpose(&m, 2, 3);
        assert_eq!(t, vec![0.0, 3.0, 1.0, 4.0, 2.0, 5.0]);
        assert_eq!(transpose(&t, 3, 2), m);
    }
}
