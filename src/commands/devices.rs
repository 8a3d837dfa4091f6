//! The compute options `sarnet train` and `sarnet bench train` share.

use clap::Args;
use sarnet_trainer::model::{Backend, DeviceSelection};

#[derive(Args)]
pub struct DeviceArgs {
    /// Backend: cpu, wgpu or cuda (the GPU ones need the cargo features `wgpu` / `cuda`).
    #[arg(long, default_value = "cpu")]
    pub backend: Backend,
    /// Train data parallel on several devices of --backend: `all`, or indices
    /// such as 0,1,2,3 into the devices burn finds (CUDA ordinals; wgpu
    /// adapters). Each step's micro-batches are spread over the devices and
    /// their gradients summed on the first, which holds the weights. The cpu
    /// backend is one device. Default: the backend's default device (bench:
    /// inference and --vs-torch's PyTorch run use one device).
    #[arg(long)]
    pub devices: Option<DeviceSelection>,
    /// Samples per forward/backward pass; a batch's gradients are summed over
    /// its micro-batches (the same step up to float rounding) [default: 8 on
    /// cpu; the batch shared by the devices on wgpu/cuda].
    #[arg(long)]
    pub micro_batch: Option<usize>,
}
