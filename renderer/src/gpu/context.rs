//! Instance, adapter, device and queue, created once and shared.

use std::sync::{Arc, Mutex};

/// Errors of the GPU renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no GPU adapter found for backends {backends}: install a Vulkan driver \
         (on Debian: apt-get install mesa-vulkan-drivers, which scripts/setup.sh does) \
         or set WGPU_BACKEND"
    )]
    NoAdapter { backends: String },
    #[error("the GPU adapter '{adapter}' refused the device: {message}")]
    Device { adapter: String, message: String },
    #[error("GPU error: {0}")]
    Gpu(String),
    #[error("invalid render request: {0}")]
    Request(String),
}

/// A wgpu device and queue with the adapter they came from.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter_info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    errors: Arc<Mutex<Vec<String>>>,
}

impl GpuContext {
    /// Opens the best adapter: a real GPU when present, otherwise a
    /// software Vulkan device (Mesa lavapipe). Vulkan is the default
    /// backend (the GL backend cannot render to R32Float on llvmpipe);
    /// `WGPU_BACKEND` overrides it, `WGPU_ADAPTER_NAME` picks by name.
    pub fn new() -> Result<GpuContext, RenderError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::VULKAN;
        desc.flags = wgpu::InstanceFlags::empty();
        let desc = desc.with_env();
        let backends = format!("{:?}", desc.backends);
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|_| RenderError::NoAdapter { backends })?;
        let adapter_info = adapter.get_info();
        let supported = adapter.limits();
        let limits = wgpu::Limits {
            max_texture_dimension_2d: supported.max_texture_dimension_2d.min(16384),
            max_buffer_size: supported.max_buffer_size.min(1 << 30),
            ..wgpu::Limits::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("sarnet"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::default(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| RenderError::Device {
            adapter: adapter_info.name.clone(),
            message: e.to_string(),
        })?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        Ok(GpuContext { device, queue, adapter_info, limits, errors })
    }

    /// A short human-readable adapter description.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.adapter_info.name, self.adapter_info.backend, self.adapter_info.device_type
        )
    }

    /// Whether the adapter is a CPU (software) implementation.
    pub fn is_software(&self) -> bool {
        self.adapter_info.device_type == wgpu::DeviceType::Cpu
    }

    /// Returns the first GPU error raised since the last check.
    pub fn take_error(&self) -> Result<(), RenderError> {
        let mut v =
            self.errors.lock().map_err(|_| RenderError::Gpu("error sink poisoned".into()))?;
        let first = v.drain(..).next();
        match first {
            Some(e) => Err(RenderError::Gpu(e)),
            None => Ok(()),
        }
    }
}
