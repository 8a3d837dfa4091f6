//! `sarnet bench train`: training throughput (forward + backward + Adam step) and test-mode
//! inference latency on synthetic data, printed as JSON with the same keys as
//! `scripts/bench_torch_reference.py`.

use std::time::Instant;

use burn::module::Module;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::adam::{Adam, AdamConfig};
use super::loader::HostBatch;
use super::step::{micro_batch_size, train_step};
use crate::model::architecture::TEMPLATE_POINTS;
use crate::model::backend::{Backend, DeviceSelection};
use crate::model::error::{Error, Result};
use crate::model::inference::{HostInput, HostOutput};
use crate::model::layers::CATEGORIES;
use crate::model::loss::SA_CANDIDATES;
use crate::model::network::CoarseShape;
use crate::model::weights::HostWeights;

/// Options of the benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// Backend to measure.
    pub backend: Backend,
    /// Devices of the backend; training steps are data parallel over them.
    pub devices: DeviceSelection,
    /// Training batch (32).
    pub batch: usize,
    /// Points per sample (1024).
    pub points: usize,
    /// Untimed training steps first (1).
    pub warmup: usize,
    /// Timed training steps (3).
    pub steps: usize,
    /// Timed single-instance inference runs (10).
    pub infer_runs: usize,
    /// Samples per forward/backward pass (see [`train_step`]); `None` as in `sarnet train`.
    pub micro_batch: Option<usize>,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            backend: Backend::Cpu,
            devices: DeviceSelection::Default,
            batch: 32,
            points: 1024,
            warmup: 1,
            steps: 3,
            infer_runs: 10,
            micro_batch: None,
        }
    }
}

/// The benchmark's result.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchReport {
    /// `"burn"`.
    pub implementation: String,
    /// The backend measured.
    pub backend: Backend,
    /// CPU threads available to the process.
    pub threads: usize,
    /// Devices trained on (data parallel).
    pub devices: usize,
    /// Training batch.
    pub batch: usize,
    /// Points per sample.
    pub points: usize,
    /// Timed training steps.
    pub train_steps: usize,
    /// Samples per forward/backward pass.
    pub micro_batch: usize,
    /// Samples per second through forward, backward and the Adam step.
    pub train_samples_per_second: f64,
    /// Milliseconds per instance of a test-mode forward at batch 1 (outputs read back).
    pub infer_ms_per_instance: f64,
}

/// A synthetic batch with the shapes of real data (uniform values; the loss value does not
/// matter for timing).
pub fn synthetic_batch(batch: usize, points: usize, seed: u64) -> HostBatch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut uniform =
        |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect() };
    HostBatch {
        indices: (0..batch).collect(),
        points_per_sample: points,
        points: uniform(batch * points * 3),
        sym_points: uniform(batch * points * 3),
        template: uniform(batch * TEMPLATE_POINTS * 3),
        categories: (0..batch).map(|b| b % CATEGORIES).collect(),
        sa_targets: uniform(batch * SA_CANDIDATES * TEMPLATE_POINTS * 3),
        center: uniform(batch * 3),
        size: uniform(batch * 3).into_iter().map(f32::abs).collect(),
    }
}

/// Runs the benchmark.
pub fn bench_train(opts: &BenchOptions) -> Result<BenchReport> {
    if opts.batch == 0 || opts.steps == 0 || opts.infer_runs == 0 || opts.points < 32 {
        return Err(Error::Invalid("bench needs batch, steps and runs ≥ 1 and points ≥ 32".into()));
    }
    let devices = opts.backend.training_devices(&opts.devices)?;
    let device = devices[0].clone();
    let micro_batch = micro_batch_size(opts.micro_batch, opts.backend, opts.batch, devices.len());
    let mut model = HostWeights::reference_init(0).to_model(&device);
    let mut adam = Adam::new(AdamConfig::default(), &device);
    let batch = synthetic_batch(opts.batch, opts.points, 1);
    let mut step = |model: crate::model::network::SarNet| {
        train_step(model, &mut adam, &batch, micro_batch, 4e-4, &devices).0
    };
    for _ in 0..opts.warmup {
        model = step(model);
    }
    sync_all(&devices)?;
    let start = Instant::now();
    for _ in 0..opts.steps {
        model = step(model);
    }
    sync_all(&devices)?;
    let train_sps = (opts.steps * opts.batch) as f64 / start.elapsed().as_secs_f64();

    let plain = model.valid();
    let one = synthetic_batch(1, opts.points, 2);
    let input = HostInput {
        batch: 1,
        points_per_sample: opts.points,
        points: one.points,
        template: one.template,
        categories: one.categories,
    };
    let inner = device.inner();
    let run = || {
        let x = input.to_device(0, 1, &inner);
        HostOutput::from_output(plain.forward(&x, CoarseShape::Predicted))
    };
    for _ in 0..2 {
        run();
    }
    let start = Instant::now();
    for _ in 0..opts.infer_runs {
        run();
    }
    let infer_ms = start.elapsed().as_secs_f64() * 1000.0 / opts.infer_runs as f64;
    Ok(BenchReport {
        implementation: "burn".to_string(),
        backend: opts.backend,
        threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        devices: devices.len(),
        batch: opts.batch,
        points: opts.points,
        train_steps: opts.steps,
        micro_batch: micro_batch.min(opts.batch),
        train_samples_per_second: train_sps,
        infer_ms_per_instance: infer_ms,
    })
}

/// `sarnet bench train --vs-torch`: our report and the PyTorch script's JSON side by side with
/// their ratios.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TorchComparison {
    /// Our report.
    pub sarnet: BenchReport,
    /// What `scripts/bench_torch_reference.py` printed.
    pub torch: serde_json::Value,
    /// Each above 1 where ours is faster.
    pub ratio: SpeedRatio,
}

/// Speed of ours relative to PyTorch.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SpeedRatio {
    /// Our training samples/s over PyTorch's.
    pub train_samples_per_second: f64,
    /// PyTorch's inference ms per instance over ours.
    pub infer_ms_per_instance: f64,
}

/// Pairs our report with the PyTorch script's output (which must hold positive
/// `train_samples_per_second` and `infer_ms_per_instance`).
pub fn torch_comparison(ours: &BenchReport, torch: serde_json::Value) -> Result<TorchComparison> {
    let value = |key: &str| -> Result<f64> {
        torch
            .get(key)
            .and_then(serde_json::Value::as_f64)
            .filter(|v| v.is_finite() && *v > 0.0)
            .ok_or_else(|| {
                Error::Invalid(format!(
                    "the PyTorch benchmark printed no positive `{key}`: {torch}"
                ))
            })
    };
    let ratio = SpeedRatio {
        train_samples_per_second: ours.train_samples_per_second
            / value("train_samples_per_second")?,
        infer_ms_per_instance: value("infer_ms_per_instance")? / ours.infer_ms_per_instance,
    };
    Ok(TorchComparison { sarnet: ours.clone(), torch, ratio })
}

fn sync_all(devices: &[burn::tensor::Device]) -> Result<()> {
    for device in devices {
        device.sync().map_err(|e| Error::Invalid(format!("device error on {device:?}: {e:?}")))?;
    }
    Ok(())
}
