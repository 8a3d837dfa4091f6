//! One optimisation step: forward (teacher forcing), losses, backward and Adam, with the
//! batch split into micro-batches whose gradients are accumulated, optionally spread over
//! several devices (data parallel).
//!
//! Every loss of spec §3.5 is a mean over equally sized samples, so the batch loss is
//! `Σ_c (b_c / B) · loss_c` over micro-batches `c` of `b_c` samples, and so is its gradient:
//! the step is the full-batch step up to float rounding. Smaller micro-batches keep the
//! activations small (cache-friendly, and below the allocator's fresh-pages threshold on
//! the CPU), which makes the CPU backend faster.
//!
//! With several devices, micro-batch `c` runs on device `c mod D`, one thread per device, on
//! a copy of the weights forked there (burn's `Module::fork`, as burn-train's multi-device
//! step does). Each device's gradients are moved to the first (main) device, summed there in
//! micro-batch order, and Adam updates the weights on the main device. The sum's order does
//! not depend on the number of devices, so devices that compute alike give the one-device
//! step bit for bit. The CPU backend uses the same path with its one device listed once per
//! core, so that the element-wise work of burn-flex, which runs on the calling thread, keeps
//! both cores busy: the golden trained model's hash is the one-thread step's.

use burn::module::Module;
use burn::tensor::Device;

use super::adam::{Adam, LayerGrads};
use super::loader::HostBatch;
use crate::model::backend::Backend;
use crate::model::loss::losses;
use crate::model::network::{CoarseShape, SarNet};

/// Default samples per micro-batch on the CPU backend.
pub const DEFAULT_MICRO_BATCH: usize = 8;

/// The micro-batch of a run: `given`, else [`DEFAULT_MICRO_BATCH`] on the CPU and on a GPU
/// backend the batch shared evenly by the devices (one micro-batch per device and step).
pub fn micro_batch_size(
    given: Option<usize>,
    backend: Backend,
    batch: usize,
    devices: usize,
) -> usize {
    given.unwrap_or(match backend {
        Backend::Cpu => DEFAULT_MICRO_BATCH,
        Backend::Wgpu | Backend::Cuda => batch.div_ceil(devices.max(1)).max(1),
    })
}

/// One micro-batch's contribution: its gradients on the main device (already scaled by its
/// share of the batch) and its five losses times that share.
struct Part {
    grads: Vec<LayerGrads>,
    values: [f32; 5],
}

/// Runs one training step on `batch` in micro-batches of at most `micro` samples, spread
/// over `devices` (the first is the main device, where `model` and `adam` live), and returns
/// the updated model and the batch's five losses `[total, sa, sc, oc, os]` (before the step).
///
/// # Panics
/// If `devices` is empty, or a worker thread panics (a backend failure).
pub fn train_step(
    model: SarNet,
    adam: &mut Adam,
    batch: &HostBatch,
    micro: usize,
    lr: f64,
    devices: &[Device],
) -> (SarNet, [f32; 5]) {
    let (grads, values) = batch_gradients(&model, batch, micro, devices);
    (adam.step_with(model, &grads, lr), values)
}

/// The batch's gradients (per layer, in [`LAYERS`](crate::model::LAYERS) order, on the main
/// device `devices[0]`) and its five losses, from micro-batches of at most `micro` samples
/// spread over `devices`; the first half of [`train_step`].
///
/// # Panics
/// As [`train_step`].
pub fn batch_gradients(
    model: &SarNet,
    batch: &HostBatch,
    micro: usize,
    devices: &[Device],
) -> (Vec<LayerGrads>, [f32; 5]) {
    let main = devices.first().expect("at least one device");
    let b = batch.len();
    let micro = micro.clamp(1, b.max(1));
    let chunks = micro_batch_ranges(b, micro);

    // On the CPU the element-wise operations of a pass run on the calling thread while only
    // the matrix products use the other cores: one thread per core, each on its own
    // micro-batches, uses them all. The same device listed once per thread is the
    // data-parallel step below, bit for bit the one-thread step.
    let threads = cpu_threads(main, chunks.len());
    let spread;
    let devices = if devices.len() == 1 && threads > 1 {
        spread = vec![main.clone(); threads];
        &spread[..]
    } else {
        devices
    };

    let mut values = [0.0f32; 5];
    let mut grads: Option<Vec<LayerGrads>> = None;
    let mut add = |part: Part| {
        for (v, l) in values.iter_mut().zip(part.values) {
            *v += l;
        }
        match grads.as_mut() {
            None => grads = Some(part.grads),
            Some(all) => LayerGrads::accumulate(all, part.grads),
        }
    };

    if devices.len() == 1 || chunks.len() == 1 {
        // One device: each micro-batch's gradients are added as soon as they exist.
        for &range in &chunks {
            add(micro_batch(model, batch, range, main, main));
        }
    } else {
        let main_inner = main.clone().inner();
        let parts = round_robin(
            devices.len(),
            chunks.len(),
            |d| if d == 0 { model.clone() } else { model.clone().fork(&devices[d]) },
            |replica, d, c| micro_batch(replica, batch, chunks[c], &devices[d], &main_inner),
        );
        // In micro-batch order, whatever device computed each.
        parts.into_iter().for_each(add);
    }
    (grads.expect("a batch has at least one sample"), values)
}

/// Runs `work(state, thread, i)` for every item `i < count` on `threads` scoped threads, item
/// `i` on thread `i mod threads`, each thread with its own `state = init(thread)`, and returns
/// the results in item order whatever thread computed each (so sums over them do not depend
/// on the thread count).
///
/// # Panics
/// If a thread panics.
pub(crate) fn round_robin<S, T: Send>(
    threads: usize,
    count: usize,
    init: impl Fn(usize) -> S + Sync,
    work: impl Fn(&S, usize, usize) -> T + Sync,
) -> Vec<T> {
    let (init, work) = (&init, &work);
    let mut slots: Vec<Option<T>> = (0..count).map(|_| None).collect();
    std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|t| {
                scope.spawn(move || {
                    let state = init(t);
                    (t..count).step_by(threads).map(|i| (i, work(&state, t, i))).collect::<Vec<_>>()
                })
            })
            .collect();
        for worker in workers {
            for (i, result) in worker.join().expect("a training thread failed") {
                slots[i] = Some(result);
            }
        }
    });
    slots.into_iter().map(|r| r.expect("every item ran")).collect()
}

/// The sample ranges `start..end` of a batch of `samples` cut into micro-batches of at most
/// `micro` (`micro >= 1`), in order.
pub(crate) fn micro_batch_ranges(samples: usize, micro: usize) -> Vec<(usize, usize)> {
    (0..samples).step_by(micro).map(|start| (start, (start + micro).min(samples))).collect()
}

/// Threads that share the micro-batches of one step on `device`: one per core (at most one
/// per micro-batch) on burn-flex, else one.
pub(crate) fn cpu_threads(device: &Device, micro_batches: usize) -> usize {
    if device.clone().inner() != Device::flex() {
        return 1;
    }
    std::thread::available_parallelism().map_or(1, |n| n.get()).min(micro_batches).max(1)
}

/// Forward and backward of samples `start..end` of `batch` on `device` with `model` (whose
/// weights live there), returning gradients moved to `main` (the main device, without
/// autodiff) and the share-weighted losses.
fn micro_batch(
    model: &SarNet,
    batch: &HostBatch,
    (start, end): (usize, usize),
    device: &Device,
    main: &Device,
) -> Part {
    let b = batch.len();
    let part;
    let chunk = if start == 0 && end == b {
        batch
    } else {
        part = batch.slice(start, end);
        &part
    };
    let input = chunk.input(device);
    let targets = chunk.targets(device);
    let out = model.forward(&input, CoarseShape::GroundTruth(targets.sc.clone()));
    let loss = losses(&out, &targets);
    let share = (end - start) as f32 / b as f32;
    let values = loss.values().map(|l| l * share);
    let backward = if end - start == b {
        loss.total.backward()
    } else {
        loss.total.mul_scalar(share).backward()
    };
    let grads = LayerGrads::from_backward(model, &backward);
    let same_device = device == main;
    let grads = if same_device {
        grads
    } else {
        let main = main.clone().inner();
        grads
            .into_iter()
            .map(|g| LayerGrads {
                weight: g.weight.to_device(&main),
                bias: g.bias.to_device(&main),
            })
            .collect()
    };
    Part { grads, values }
}
