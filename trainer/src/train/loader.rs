//! Batches for training and validation, assembled on worker threads.
//!
//! A batch holds N of each sample's stored points (the same indices for the cloud and its
//! symmetric partner), the category template and the 12 shape-alignment targets. Worker `w`
//! of `W` assembles batches `w, w + W, …` and the consumer takes them in order, so the
//! batches do not depend on the number of workers.

use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::Arc;
use std::thread::JoinHandle;

use burn::tensor::{Device, Tensor, TensorData};

use crate::data::sampling::point_subset;
use crate::data::{self, DatasetReader};
use crate::model::architecture::TEMPLATE_POINTS;
use crate::model::error::Result;
use crate::model::loss::{sa_targets, Targets, SA_CANDIDATES};
use crate::model::network::SarNetInput;

/// Batches each worker may have ready ahead of the consumer.
const PREFETCH: usize = 2;

/// One batch on the host, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct HostBatch {
    /// Global sample indices.
    pub indices: Vec<usize>,
    /// Points per sample (N).
    pub points_per_sample: usize,
    /// `[B, N, 3]`.
    pub points: Vec<f32>,
    /// `[B, N, 3]`.
    pub sym_points: Vec<f32>,
    /// `[B, 36, 3]`.
    pub template: Vec<f32>,
    /// `[B]`.
    pub categories: Vec<usize>,
    /// `[B, 12, 36, 3]`.
    pub sa_targets: Vec<f32>,
    /// `[B, 3]`.
    pub center: Vec<f32>,
    /// `[B, 3]`.
    pub size: Vec<f32>,
}

/// How samples become batches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BatchSpec {
    /// Points drawn per sample (N).
    pub points: usize,
    /// Seed of the point subsets.
    pub seed: u64,
    /// Epoch (for `resample`).
    pub epoch: u64,
    /// Redraw the point subsets every epoch.
    pub resample: bool,
}

impl HostBatch {
    /// Samples in the batch.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Reads and assembles the samples `indices` of `dataset`.
    pub fn assemble(dataset: &DatasetReader, indices: &[usize], spec: BatchSpec) -> Result<Self> {
        let n = spec.points;
        let b = indices.len();
        let mut batch = HostBatch {
            indices: indices.to_vec(),
            points_per_sample: n,
            points: Vec::with_capacity(b * n * 3),
            sym_points: Vec::with_capacity(b * n * 3),
            template: Vec::with_capacity(b * TEMPLATE_POINTS * 3),
            categories: Vec::with_capacity(b),
            sa_targets: Vec::with_capacity(b * SA_CANDIDATES * TEMPLATE_POINTS * 3),
            center: Vec::with_capacity(b * 3),
            size: Vec::with_capacity(b * 3),
        };
        for &index in indices {
            let (sample, category, template) = data::read(dataset, index)?;
            let subset = point_subset(
                spec.seed,
                spec.epoch,
                index,
                dataset.stored_points(),
                n,
                spec.resample,
            );
            for &i in &subset {
                batch.points.extend_from_slice(&sample.points[i]);
                batch.sym_points.extend_from_slice(&sample.sym_points[i]);
            }
            batch.template.extend(template.iter().flatten());
            let rotation = data::rotation_rows(&sample);
            batch.sa_targets.extend(sa_targets(&rotation, template, category.index()));
            batch.categories.push(category.index());
            batch.center.extend_from_slice(&sample.center);
            batch.size.extend_from_slice(&sample.size);
        }
        Ok(batch)
    }

    /// Samples `start..end` as a batch of their own.
    pub fn slice(&self, start: usize, end: usize) -> HostBatch {
        let n3 = self.points_per_sample * 3;
        let t3 = TEMPLATE_POINTS * 3;
        let sa = SA_CANDIDATES * t3;
        HostBatch {
            indices: self.indices[start..end].to_vec(),
            points_per_sample: self.points_per_sample,
            points: self.points[start * n3..end * n3].to_vec(),
            sym_points: self.sym_points[start * n3..end * n3].to_vec(),
            template: self.template[start * t3..end * t3].to_vec(),
            categories: self.categories[start..end].to_vec(),
            sa_targets: self.sa_targets[start * sa..end * sa].to_vec(),
            center: self.center[start * 3..end * 3].to_vec(),
            size: self.size[start * 3..end * 3].to_vec(),
        }
    }

    /// Network input on `device`.
    pub fn input(&self, device: &Device) -> SarNetInput {
        let (b, n) = (self.len(), self.points_per_sample);
        SarNetInput {
            points: Tensor::from_data(TensorData::new(self.points.clone(), [b, n, 3]), device),
            template: Tensor::from_data(
                TensorData::new(self.template.clone(), [b, TEMPLATE_POINTS, 3]),
                device,
            ),
            categories: self.categories.clone(),
        }
    }

    /// Loss targets on `device`.
    pub fn targets(&self, device: &Device) -> Targets {
        Targets::from_host(
            self.len(),
            self.points_per_sample,
            self.sa_targets.clone(),
            self.sym_points.clone(),
            self.center.clone(),
            self.size.clone(),
            device,
        )
    }
}

/// The batches of one pass over `order`, assembled by worker threads, yielded in order.
pub struct BatchStream {
    receivers: Vec<Receiver<Result<HostBatch>>>,
    workers: Vec<JoinHandle<()>>,
    next: usize,
    total: usize,
}

impl BatchStream {
    /// Starts `workers` threads assembling the batches of `order` (chunks of `batch_size`;
    /// the last one may be smaller).
    pub fn start(
        dataset: Arc<DatasetReader>,
        order: Vec<usize>,
        batch_size: usize,
        spec: BatchSpec,
        workers: usize,
    ) -> Self {
        let workers_n = workers.max(1);
        let chunks: Arc<Vec<Vec<usize>>> =
            Arc::new(order.chunks(batch_size.max(1)).map(<[usize]>::to_vec).collect());
        let total = chunks.len();
        let mut receivers = Vec::with_capacity(workers_n);
        let mut handles = Vec::with_capacity(workers_n);
        for w in 0..workers_n {
            let (tx, rx) = sync_channel(PREFETCH);
            let dataset = Arc::clone(&dataset);
            let chunks = Arc::clone(&chunks);
            handles.push(std::thread::spawn(move || {
                for chunk in chunks.iter().skip(w).step_by(workers_n) {
                    let batch = HostBatch::assemble(&dataset, chunk, spec);
                    let failed = batch.is_err();
                    if tx.send(batch).is_err() || failed {
                        return;
                    }
                }
            }));
            receivers.push(rx);
        }
        BatchStream { receivers, workers: handles, next: 0, total }
    }

    /// Number of batches in the pass.
    pub fn total(&self) -> usize {
        self.total
    }
}

impl Iterator for BatchStream {
    type Item = Result<HostBatch>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.next >= self.total {
            return None;
        }
        let worker = self.next % self.receivers.len();
        self.next += 1;
        match self.receivers[worker].recv() {
            Ok(batch) => {
                if batch.is_err() {
                    self.next = self.total; // a worker stops after an error
                }
                Some(batch)
            }
            Err(_) => {
                self.next = self.total;
                Some(Err(crate::model::error::Error::Invalid(
                    "a batch worker thread stopped unexpectedly".to_string(),
                )))
            }
        }
    }
}

impl Drop for BatchStream {
    fn drop(&mut self) {
        self.receivers.clear(); // unblocks workers waiting to send
        for handle in self.workers.drain(..) {
            let _ = handle.join();
        }
    }
}
