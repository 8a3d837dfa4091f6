//! Weight initialisations of a fresh training run (`sarnet train --init`).
//!
//! * `reference` (the default): SAR-Net's `init_weights`, every weight from N(0, 0.02) and
//!   every bias from PyTorch's default U(±1/√fan_in) ([`HostWeights::reference_init`]).
//! * `torch`: PyTorch's default `Conv1d`/`Linear` initialisation without SAR-Net's
//!   override: weights from kaiming-uniform with a = √5, which is U(±1/√fan_in), and biases
//!   from U(±1/√fan_in). Kernel size is 1, so fan_in is the input channel count.
//!
//! Both draw from a ChaCha20 stream seeded by the run's seed, so a seed gives the same weights
//! on every machine and backend.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;
use serde::{Deserialize, Serialize};

use crate::model::architecture::LAYERS;
use crate::model::error::Error;
use crate::model::weights::{HostLayer, HostWeights};

/// Which initialisation a fresh run starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Init {
    /// SAR-Net's N(0, 0.02) weights.
    #[default]
    Reference,
    /// PyTorch's default U(±1/√fan_in) weights and biases.
    Torch,
    /// He (kaiming-normal, ReLU gain) hidden weights N(0, 2/fan_in), zero weights in the last
    /// layer of each head, PyTorch's default biases.
    Kaiming,
}

impl Init {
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
        match s {
            "reference" => Ok(Init::Reference),
            "torch" => Ok(Init::Torch),
            "kaiming" => Ok(Init::Kaiming),
            other => Err(Error::Invalid(format!(
                "--init must be reference or torch, got {other:?}"
            ))),
        }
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
            let bound = 1.0 / (spec.d_in as f64).sqrt();
            let mut draw = |n: usize| -> Vec<f32> {
                (0..n)
                    .map(|_| rng.random_range(-bound..bound) as f32)
                    .collect()
            };
            let weight = draw(spec.d_in * spec.d_out);
            let bias = draw(spec.d_out);
            HostLayer { weight, bias }
        })
        .collect();
    HostWeights { layers }
}

/// He-normal hidden layers, zero-weight output layers (d_out = 18 or the size head's last).
pub fn kaiming_init(seed: u64) -> HostWeights {
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    let layers = LAYERS
        .iter()
        .map(|spec| {
            let last = spec.d_out == 3 * crate::model::layers::CATEGORIES;
            let std = (2.0 / spec.d_in as f64).sqrt();
            let weight = (0..spec.d_in * spec.d_out)
                .map(|_| {
                    let u1: f64 = 1.0 - rng.random::<f64>();
                    let u2: f64 = rng.random::<f64>();
                    let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                    if last { 0.0 } else { (z * std) as f32 }
                })
                .collect();
            let bound = 1.0 / (spec.d_in as f64).sqrt();
            let bias = (0..spec.d_out)
                .map(|_| rng.random_range(-bound..bound) as f32)
                .collect();
            HostLayer { weight, bias }
        })
        .collect();
    HostWeights { layers }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torch_init_is_seeded_and_bounded_by_one_over_sqrt_fan_in() {
        let a = Init::Torch.weights(3);
        assert_eq!(a, Init::Torch.weights(3));
        assert_ne!(a, Init::Torch.weights(4));
        assert_eq!(a.num_params(), crate::model::PARAMETER_COUNT);
        for (spec, layer) in a.iter() {
            let bound = 1.0 / (spec.d_in as f32).sqrt();
            assert!(layer.weight.iter().chain(&layer.bias).all(|v| v.abs() <= bound));
        }
        // The big deformation.0 layer: U(±b) has std b/√3.
        let (spec, layer) = a.iter().max_by_key(|(s, _)| s.d_in * s.d_out).unwrap();
        let n = layer.weight.len() as f64;
        let std = (layer.weight.iter().map(|v| (*v as f64).powi(2)).sum::<f64>() / n).sqrt();
        let expected = 1.0 / (3.0 * spec.d_in as f64).sqrt();
        assert!((std / expected - 1.0).abs() < 0.01, "std {std}, expected {expected}");
    }

    #[test]
    fn init_names_round_trip() {
        for init in [Init::Reference, Init::Torch] {
            assert_eq!(init.name().parse::<Init>().unwrap(), init);
        }
        assert!("kaiming".parse::<Init>().unwrap_err().to_string().contains("--init"));
        assert_eq!(Init::default(), Init::Reference);
    }
}
