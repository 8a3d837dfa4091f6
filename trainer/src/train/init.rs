//! Weight initialisations of a fresh training run (`sarnet train --init`).
//!
//! * `reference` (the default): SAR-Net's `init_weights`, every weight from N(0, 0.02) and
//!   every bias from PyTorch's default U(±1/√fan_in) ([`HostWeights::reference_init`]).
//! * `torch`: PyTorch's default `Conv1d`/`Linear` initialisation without SAR-Net's
//!   override: weights from kaiming-uniform with a = √5, which is U(±1/√fan_in), and biases
//!   from U(±1/√fan_in). Kernel size is 1, so fan_in is the input channel count.
//! * `kaiming`: He initialisation for ReLU networks, weights from N(0, 2/fan_in), except the
//!   output layer of each head (the 18-channel layers), whose weights start at zero; biases
//!   from U(±1/√fan_in). Hidden activations keep their scale through the heads, so each
//!   head's output depends on its per-point input from the first step, while the outputs
//!   start as constants (the biases), as with the reference: the initial losses match.
//!   With N(0, 0.02) the heads' sensitivity to a point's coordinates starts near 4e-4, and
//!   the per-point heads sit on a plateau for hundreds of steps.
//!
//! All draw from a ChaCha20 stream seeded by the run's seed, so a seed gives the same weights
//! on every machine and backend.

use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use serde::{Deserialize, Serialize};

use crate::model::architecture::LAYERS;
use crate::model::error::Error;
use crate::model::weights::{standard_normal, uniform_fan_in, HostLayer, HostWeights};

/// Which initialisation a fresh run starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Init {
    /// SAR-Net's N(0, 0.02) weights.
    #[default]
    Reference,
    /// PyTorch's default U(±1/√fan_in) weights and biases.
    Torch,
    /// He (kaiming-normal, ReLU gain) weights N(0, 2/fan_in), zero weights in each head's
    /// output layer, PyTorch's default biases.
    Kaiming,
}

impl Init {
    /// Every initialisation, in the order the help lists them.
    pub const ALL: [Init; 3] = [Init::Reference, Init::Torch, Init::Kaiming];

    /// The initial weights for `seed`.
    pub fn weights(self, seed: u64) -> HostWeights {
        match self {
            Init::Reference => HostWeights::reference_init(seed),
            Init::Torch => torch_default_init(seed),
            Init::Kaiming => kaiming_init(seed),
        }
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Init::Reference => "reference",
            Init::Torch => "torch",
            Init::Kaiming => "kaiming",
        }
    }
}

impl std::str::FromStr for Init {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Error> {
        Init::ALL.into_iter().find(|i| i.name() == s).ok_or_else(|| {
            Error::Invalid(format!("--init must be reference, torch or kaiming, got {s:?}"))
        })
    }
}

impl std::fmt::Display for Init {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// PyTorch's default initialisation of every layer: weights and biases from U(±1/√fan_in),
/// layer by layer in [`LAYERS`] order (weights, then biases).
pub fn torch_default_init(seed: u64) -> HostWeights {
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let layers = LAYERS
        .iter()
        .map(|spec| {
            let weight = uniform_fan_in(spec, spec.d_in * spec.d_out, &mut rng);
            let bias = uniform_fan_in(spec, spec.d_out, &mut rng);
            HostLayer { weight, bias }
        })
        .collect();
    HostWeights { layers }
}

/// Whether `spec` is a head's output layer (3 channels per category).
fn is_output_layer(spec: &crate::model::LayerSpec) -> bool {
    spec.d_out == 3 * crate::model::layers::CATEGORIES
}

/// He-normal weights N(0, 2/fan_in), zero weights in the heads' output layers, biases from
/// U(±1/√fan_in), layer by layer in [`LAYERS`] order (weights, then biases).
pub fn kaiming_init(seed: u64) -> HostWeights {
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let layers = LAYERS
        .iter()
        .map(|spec| {
            let std = (2.0 / spec.d_in as f64).sqrt();
            let weight = if is_output_layer(spec) {
                vec![0.0; spec.d_in * spec.d_out]
            } else {
                (0..spec.d_in * spec.d_out)
                    .map(|_| (standard_normal(&mut rng) * std) as f32)
                    .collect()
            };
            let bias = uniform_fan_in(spec, spec.d_out, &mut rng);
            HostLayer { weight, bias }
        })
        .collect();
    HostWeights { layers }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The weights of seed 3, checked to repeat for that seed, differ for
    /// another and count every parameter.
    fn seeded(init: Init) -> HostWeights {
        let a = init.weights(3);
        assert_eq!(a, init.weights(3));
        assert_ne!(a, init.weights(4));
        assert_eq!(a.num_params(), crate::model::PARAMETER_COUNT);
        a
    }

    /// Root mean square of `values` (the std of a zero-mean draw).
    fn rms(values: &[f32]) -> f64 {
        (values.iter().map(|v| (*v as f64).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
    }

    #[test]
    fn torch_init_is_seeded_and_bounded_by_one_over_sqrt_fan_in() {
        let a = seeded(Init::Torch);
        for (spec, layer) in a.iter() {
            let bound = 1.0 / (spec.d_in as f32).sqrt();
            assert!(layer.weight.iter().chain(&layer.bias).all(|v| v.abs() <= bound));
        }
        // The big deformation.0 layer: U(±b) has std b/√3.
        let (spec, layer) = a.iter().max_by_key(|(s, _)| s.d_in * s.d_out).unwrap();
        let std = rms(&layer.weight);
        let expected = 1.0 / (3.0 * spec.d_in as f64).sqrt();
        assert!((std / expected - 1.0).abs() < 0.01, "std {std}, expected {expected}");
    }

    #[test]
    fn kaiming_init_has_he_hidden_layers_and_zero_output_layers() {
        let a = seeded(Init::Kaiming);
        let outputs: Vec<_> = a.iter().filter(|(s, _)| is_output_layer(s)).collect();
        assert_eq!(outputs.len(), 4, "deformation, sym, vote, reg_size");
        for (spec, layer) in a.iter() {
            let bound = 1.0 / (spec.d_in as f32).sqrt();
            assert!(layer.bias.iter().all(|v| v.abs() <= bound), "{}", spec.key);
            let std = rms(&layer.weight);
            if is_output_layer(spec) {
                assert_eq!(std, 0.0, "{}", spec.key);
            } else if layer.weight.len() > 10_000 {
                let expected = (2.0 / spec.d_in as f64).sqrt();
                assert!((std / expected - 1.0).abs() < 0.03, "{}: std {std}", spec.key);
            }
        }
    }

    #[test]
    fn init_names_round_trip() {
        for init in [Init::Reference, Init::Torch, Init::Kaiming] {
            assert_eq!(init.name().parse::<Init>().unwrap(), init);
        }
        assert!("xavier".parse::<Init>().unwrap_err().to_string().contains("--init"));
        assert_eq!(Init::default(), Init::Reference);
    }
}
