//! Segmenter weights on the host, one row-major vector per tensor of
//! [`architecture::params`](super::architecture::params): the bridge between the burn network,
//! model files, reference checkpoints and the reference initialisation.

use burn::module::Param;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;

use super::architecture::{params, ParamSpec, GRAPH_CONVS, HEAD, SURFACE_KERNELS};
use super::network::{Gcn3d, GraphConv};
use crate::model::layers::linear_from_host;
use crate::model::weights::{tensor_values, transpose};

/// All tensors in [`params`] order, with the model file's shapes.
#[derive(Debug, Clone, PartialEq)]
pub struct SegWeights {
    /// One vector per [`params`] entry.
    pub tensors: Vec<Vec<f32>>,
}

impl SegWeights {
    /// The reference initialisation, drawn from a ChaCha20 stream seeded by `seed` tensor by
    /// tensor in [`params`] order: the surface directions from U(±1/√128), each graph
    /// convolution's weights, bias and directions from U(±1/√(2·out)) (`support_num` = 1), and
    /// the Conv1d layers at PyTorch's default, U(±1/√fan_in) for weight and bias.
    pub fn reference_init(seed: u64) -> Self {
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        let mut bounds = vec![1.0 / (SURFACE_KERNELS as f64).sqrt()];
        for &(_, out) in &GRAPH_CONVS {
            bounds.extend([1.0 / (2.0 * out as f64).sqrt(); 3]);
        }
        for &(_, d_in, _) in &HEAD {
            bounds.extend([1.0 / (d_in as f64).sqrt(); 2]);
        }
        let tensors = params()
            .iter()
            .zip(bounds)
            .map(|(spec, b)| (0..spec.len()).map(|_| rng.random_range(-b..b) as f32).collect())
            .collect();
        SegWeights { tensors }
    }

    /// Number of values (the parameter count).
    pub fn num_params(&self) -> usize {
        self.tensors.iter().map(Vec::len).sum()
    }

    /// Each tensor with its spec.
    pub fn iter(&self) -> impl Iterator<Item = (ParamSpec, &Vec<f32>)> {
        params().into_iter().zip(&self.tensors)
    }

    /// Builds the burn network on `device`.
    ///
    /// # Panics
    /// If a tensor's length disagrees with [`params`]; every constructor in this crate checks.
    pub fn to_model(&self, device: &Device) -> Gcn3d {
        let specs = params();
        assert_eq!(self.tensors.len(), specs.len(), "one tensor per params() entry");
        for (spec, t) in specs.iter().zip(&self.tensors) {
            assert_eq!(t.len(), spec.len(), "{}", spec.key);
        }
        let param2 = |i: usize| -> Param<Tensor<2>> {
            let s = &specs[i].shape;
            Param::from_tensor(Tensor::from_data(
                TensorData::new(self.tensors[i].clone(), [s[0], s[1]]),
                device,
            ))
        };
        let param1 = |i: usize| -> Param<Tensor<1>> {
            Param::from_tensor(Tensor::from_data(
                TensorData::new(self.tensors[i].clone(), [self.tensors[i].len()]),
                device,
            ))
        };
        let convs = (0..GRAPH_CONVS.len())
            .map(|c| {
                let i = 1 + 3 * c;
                GraphConv { weights: param2(i), bias: param1(i + 1), directions: param2(i + 2) }
            })
            .collect();
        let head = HEAD
            .iter()
            .enumerate()
            .map(|(l, &(_, d_in, d_out))| {
                let i = 1 + 3 * GRAPH_CONVS.len() + 2 * l;
                linear_from_host(
                    transpose(&self.tensors[i], d_out, d_in),
                    self.tensors[i + 1].clone(),
                    d_in,
                    d_out,
                    device,
                )
            })
            .collect();
        Gcn3d { surface: param2(0), convs, head }
    }

    /// Reads the weights of a burn network back to the host.
    pub fn from_model(model: &Gcn3d) -> Self {
        let mut tensors = vec![tensor_values(model.surface.val())];
        for conv in &model.convs {
            tensors.push(tensor_values(conv.weights.val()));
            tensors.push(tensor_values(conv.bias.val()));
            tensors.push(tensor_values(conv.directions.val()));
        }
        for (layer, &(_, d_in, d_out)) in model.head.iter().zip(&HEAD) {
            tensors.push(transpose(&tensor_values(layer.weight.val()), d_in, d_out));
            let bias = layer.bias.as_ref().map(|b| tensor_values(b.val()));
            tensors.push(bias.unwrap_or_else(|| vec![0.0; d_out]));
        }
        SegWeights { tensors }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segmenter::architecture::PARAMETER_COUNT;

    #[test]
    fn init_is_seeded_bounded_and_round_trips_through_the_network() {
        let a = SegWeights::reference_init(3);
        assert_eq!(a, SegWeights::reference_init(3));
        assert_ne!(a, SegWeights::reference_init(4));
        assert_eq!(a.num_params(), PARAMETER_COUNT);
        let bound = 1.0 / 1798f32.sqrt();
        let head0 = &a.tensors[13];
        assert_eq!(head0.len(), 512 * 1798);
        assert!(head0.iter().all(|v| v.abs() <= bound));
        assert!(head0.iter().any(|v| v.abs() > 0.9 * bound));
        let model = a.to_model(&Device::flex());
        assert_eq!(SegWeights::from_model(&model), a);
    }
}
