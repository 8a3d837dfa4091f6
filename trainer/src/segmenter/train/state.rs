//! What a segmenter training run keeps between steps and in its checkpoints: the weights,
//! Adam's moments (host side, f32, PyTorch's update rule) and the run's identity.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::model::error::{Error, Result};
use crate::model::storage::{
    parse, read_f32, read_with_metadata, safetensors_bytes, write_atomic, NamedF32,
};
use crate::segmenter::architecture::params;
use crate::segmenter::weights::SegWeights;

/// `format` of a segmenter checkpoint.
pub const SEG_CHECKPOINT_FORMAT: &str = "sarnet-segmenter-checkpoint";

/// Adam with PyTorch's defaults (β1 0.9, β2 0.999, ε 1e-8, no weight decay) on host vectors:
/// `m ← β1·m + (1−β1)·g`, `v ← β2·v + (1−β2)·g²`,
/// `p ← p − (lr / (1−β1ᵗ)) · m / (√v / √(1−β2ᵗ) + ε)`.
#[derive(Debug, Clone, PartialEq)]
pub struct HostAdam {
    /// Steps taken.
    pub step: u64,
    /// First moments, one vector per tensor of [`params`].
    pub m: Vec<Vec<f32>>,
    /// Second moments.
    pub v: Vec<Vec<f32>>,
}

impl HostAdam {
    /// Zero moments for `weights`.
    pub fn new(weights: &SegWeights) -> Self {
        let zeros: Vec<Vec<f32>> = weights.tensors.iter().map(|t| vec![0.0; t.len()]).collect();
        HostAdam { step: 0, m: zeros.clone(), v: zeros }
    }

    /// One step on `weights` with gradients `grads` (same layout).
    pub fn step(&mut self, weights: &mut SegWeights, grads: &[Vec<f32>], lr: f64) {
        const B1: f32 = 0.9;
        const B2: f32 = 0.999;
        const EPS: f32 = 1e-8;
        self.step += 1;
        let t = self.step as i32;
        let step_size = (lr / (1.0 - f64::from(B1).powi(t))) as f32;
        let bc2_sqrt = (1.0 - f64::from(B2).powi(t)).sqrt() as f32;
        for (((p, g), m), v) in
            weights.tensors.iter_mut().zip(grads).zip(&mut self.m).zip(&mut self.v)
        {
            for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
                *m = B1 * *m + (1.0 - B1) * g;
                *v = B2 * *v + (1.0 - B2) * g * g;
                *p -= step_size * *m / (v.sqrt() / bc2_sqrt + EPS);
            }
        }
    }
}

/// The options a resumed run must share with the run that wrote the checkpoint.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SegRunIdentity {
    pub batch: usize,
    pub micro_batch: usize,
    pub points: usize,
    pub seed: u64,
    pub train_samples: usize,
    /// The learning rate's bits (f64), so a resumed run keeps it exactly.
    pub lr_bits: u64,
}

/// A segmenter checkpoint's metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegCheckpointMeta {
    pub format: String,
    pub epochs_done: u64,
    pub adam_step: u64,
    pub run: SegRunIdentity,
    /// Category names the run trains on.
    pub categories: Vec<String>,
}

/// Weights, optimiser and identity after some epochs.
#[derive(Debug, Clone, PartialEq)]
pub struct SegCheckpoint {
    pub meta: SegCheckpointMeta,
    pub weights: SegWeights,
    pub adam: HostAdam,
}

impl SegCheckpoint {
    /// Writes the checkpoint atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut tensors: Vec<NamedF32> = Vec::new();
        for (prefix, values) in [
            ("model.", &self.weights.tensors),
            ("adam.m.", &self.adam.m),
            ("adam.v.", &self.adam.v),
        ] {
            for (spec, t) in params().into_iter().zip(values) {
                tensors.push((format!("{prefix}{}", spec.key), spec.shape, t.clone()));
            }
        }
        let json = serde_json::to_string(&self.meta).expect("metadata serialises");
        write_atomic(path, &safetensors_bytes(&tensors, &json, path)?)
    }

    /// Reads a checkpoint written by [`SegCheckpoint::save`], checking every tensor.
    pub fn load(path: &Path) -> Result<Self> {
        let missing = "not a segmenter checkpoint (no metadata)";
        let (bytes, meta): (_, SegCheckpointMeta) =
            read_with_metadata(path, missing, "checkpoint")?;
        if meta.format != SEG_CHECKPOINT_FORMAT {
            return Err(Error::format(
                path,
                format!("format `{}`, expected `{SEG_CHECKPOINT_FORMAT}`", meta.format),
            ));
        }
        let st = parse(&bytes, path)?;
        let read = |prefix: &str| -> Result<Vec<Vec<f32>>> {
            params()
                .iter()
                .map(|spec| {
                    let shape: Vec<Option<usize>> = spec.shape.iter().map(|&d| Some(d)).collect();
                    let (_, v) = read_f32(&st, &format!("{prefix}{}", spec.key), &shape, path)?;
                    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                        return Err(Error::format(
                            path,
                            format!("tensor `{prefix}{}` is not finite at {i}", spec.key),
                        ));
                    }
                    Ok(v)
                })
                .collect()
        };
        let weights = SegWeights { tensors: read("model.")? };
        let adam = HostAdam { step: meta.adam_step, m: read("adam.m.")?, v: read("adam.v.")? };
        Ok(SegCheckpoint { meta, weights, adam })
    }
}
