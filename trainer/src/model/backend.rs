//! Choice of compute backend (`--backend cpu|wgpu|cuda`). The CPU backend (burn-flex) is
//! always built; wgpu and CUDA need the trainer crate's `wgpu` and `cuda` features.

use std::fmt;
use std::str::FromStr;

use burn::tensor::Device;

use super::error::{Error, Result};

/// A compute backend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// burn-flex on the CPU (pure Rust, SIMD gemm, rayon threads).
    Cpu,
    /// burn's wgpu backend (Vulkan/Metal/...); needs the `wgpu` feature.
    Wgpu,
    /// burn's CUDA backend; needs the `cuda` feature.
    Cuda,
}

impl Backend {
    /// The device for inference (no autodiff).
    pub fn device(self) -> Result<Device> {
        match self {
            Backend::Cpu => Ok(Device::flex()),
            #[cfg(feature = "wgpu")]
            Backend::Wgpu => Ok(Device::wgpu(Default::default())),
            #[cfg(feature = "cuda")]
            Backend::Cuda => Ok(Device::cuda(0)),
            #[allow(unreachable_patterns)]
            other => Err(Error::Invalid(format!(
                "backend `{other}` is not built in: rebuild sarnet with `--features {other}`"
            ))),
        }
    }

    /// The device for training (autodiff enabled).
    pub fn training_device(self) -> Result<Device> {
        Ok(self.device()?.autodiff())
    }
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Backend::Cpu => "cpu",
            Backend::Wgpu => "wgpu",
            Backend::Cuda => "cuda",
        })
    }
}

impl FromStr for Backend {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "cpu" => Ok(Backend::Cpu),
            "wgpu" => Ok(Backend::Wgpu),
            "cuda" => Ok(Backend::Cuda),
            other => Err(Error::Invalid(format!(
                "unknown backend `{other}` (expected cpu, wgpu or cuda)"
            ))),
        }
    }
}
