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

    /// The devices `selection` names, for inference (no autodiff).
    ///
    /// Indices count the devices burn enumerates for the backend (`Device::enumerate`): CUDA
    /// ordinals for `cuda`, wgpu's adapters for `wgpu`. The CPU backend is one device
    /// (burn-flex already uses every core), so it takes no selection beyond device 0.
    pub fn devices(self, selection: &DeviceSelection) -> Result<Vec<Device>> {
        match (self, selection) {
            (_, DeviceSelection::Default) => Ok(vec![self.device()?]),
            (Backend::Cpu, DeviceSelection::All) => Ok(vec![self.device()?]),
            (Backend::Cpu, DeviceSelection::Ids(ids)) if ids == &[0] => Ok(vec![self.device()?]),
            (Backend::Cpu, _) => Err(Error::Invalid(format!(
                "--devices {selection}: the cpu backend is one device (it already uses every \
                 core); --devices picks GPUs of --backend wgpu or cuda"
            ))),
            #[cfg(feature = "wgpu")]
            (Backend::Wgpu, _) => {
                pick(self, selection, &Device::enumerate(burn::tensor::DeviceType::Wgpu))
            }
            #[cfg(feature = "cuda")]
            (Backend::Cuda, _) => {
                pick(self, selection, &Device::enumerate(burn::tensor::DeviceType::Cuda))
            }
            #[allow(unreachable_patterns)]
            (other, _) => other.device().map(|d| vec![d]),
        }
    }

    /// [`Backend::devices`] with autodiff, for training: the first is the main device, which
    /// holds the weights and the optimiser state.
    pub fn training_devices(self, selection: &DeviceSelection) -> Result<Vec<Device>> {
        Ok(self.devices(selection)?.into_iter().map(Device::autodiff).collect())
    }
}

/// Which devices of a backend to use (`--devices`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum DeviceSelection {
    /// The backend's default device.
    #[default]
    Default,
    /// Every device burn finds for the backend (`--devices all`).
    All,
    /// These indices into the backend's device list (`--devices 0,1`).
    Ids(Vec<usize>),
}

impl FromStr for DeviceSelection {
    type Err = Error;

    /// `all`, or comma-separated indices such as `0,1,2,3` (each at most once).
    fn from_str(text: &str) -> Result<Self> {
        if text.trim() == "all" {
            return Ok(DeviceSelection::All);
        }
        let ids = text
            .split(',')
            .map(|part| {
                part.trim().parse::<usize>().map_err(|_| {
                    Error::Invalid(format!(
                        "--devices `{text}`: expected `all` or comma-separated device indices such as 0,1"
                    ))
                })
            })
            .collect::<Result<Vec<_>>>()?;
        if let Some(i) = (1..ids.len()).find(|&i| ids[..i].contains(&ids[i])) {
            return Err(Error::Invalid(format!(
                "--devices {text}: device {} is listed twice",
                ids[i]
            )));
        }
        Ok(DeviceSelection::Ids(ids))
    }
}

impl fmt::Display for DeviceSelection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DeviceSelection::Default => f.write_str("default"),
            DeviceSelection::All => f.write_str("all"),
            DeviceSelection::Ids(ids) => {
                let text: Vec<String> = ids.iter().map(usize::to_string).collect();
                f.write_str(&text.join(","))
            }
        }
    }
}

/// The selected entries of the devices burn found for `backend`, or an error naming what
/// was found.
#[cfg(any(feature = "wgpu", feature = "cuda"))]
fn pick(backend: Backend, selection: &DeviceSelection, found: &[Device]) -> Result<Vec<Device>> {
    let missing = |what: String| {
        Error::Invalid(format!(
            "--devices {selection}: {what}; burn finds {} {backend} device(s): {found:?}",
            found.len()
        ))
    };
    match selection {
        DeviceSelection::Default => unreachable!("handled by Backend::devices"),
        DeviceSelection::All if found.is_empty() => Err(missing("no device to use".into())),
        DeviceSelection::All => Ok(found.to_vec()),
        DeviceSelection::Ids(ids) => ids
            .iter()
            .map(|&i| {
                found.get(i).cloned().ok_or_else(|| missing(format!("there is no device {i}")))
            })
            .collect(),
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
