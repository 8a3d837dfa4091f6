//! Training checkpoints `RUN/checkpoints/epoch-NNNN.safetensors` (NNNN = epochs completed).
//!
//! One safetensors file holds the model (`model.{key}.weight|bias`, layout of the model file),
//! Adam's moments (`adam.m.…`, `adam.v.…`, same layout) and, in the `sarnet` metadata entry,
//! the step count, the schedule, the RNG state (seed and next epoch: every draw is keyed by
//! them, see [`sampling`](crate::data::sampling)) and the options that must not change on resume.
//! Written atomically; equal state gives equal bytes.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::adam::{AdamConfig, AdamHostState};
use super::init::Init;
use super::schedule::StepLr;
use crate::model::error::{Error, Result};
use crate::model::file::{named_tensors, weights_from_safetensors};
use crate::model::storage::{
    f32_bytes, parse, read_with_metadata, safetensors_bytes, write_atomic, NamedF32,
};
use crate::model::weights::HostWeights;
use sarnet_renderer::dataset::format::hash::hex;

/// `format` of a checkpoint's metadata.
pub const CHECKPOINT_FORMAT: &str = "sarnet-checkpoint";
/// Current checkpoint version.
pub const CHECKPOINT_VERSION: u32 = 1;

/// The options a resumed run must share with the run that wrote the checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunIdentity {
    /// Samples per batch.
    pub batch: usize,
    /// Points drawn per sample.
    pub points: usize,
    /// Seed of initialisation, shuffles and point subsets.
    pub seed: u64,
    /// Point subsets redrawn every epoch.
    pub resample: bool,
    /// Samples per forward/backward pass (affects float rounding).
    pub micro_batch: usize,
    /// Training samples.
    pub train_samples: usize,
    /// Initialisation of the fresh run (`reference` in checkpoints that predate the option).
    #[serde(default)]
    pub init: Init,
}

/// RNG state: all randomness is keyed by `(seed, epoch, sample)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RngState {
    /// The run's seed.
    pub seed: u64,
    /// The epoch the next draws belong to.
    pub next_epoch: u64,
}

/// The metadata entry of a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    /// [`CHECKPOINT_FORMAT`].
    pub format: String,
    /// [`CHECKPOINT_VERSION`].
    pub version: u32,
    /// Epochs completed.
    pub epochs_done: u64,
    /// Adam steps taken.
    pub adam_step: u64,
    /// Adam's hyper-parameters.
    pub adam: AdamConfig,
    /// The schedule (its state is `epochs_done`).
    pub scheduler: StepLr,
    /// RNG state.
    pub rng: RngState,
    /// Options fixed for the run.
    pub run: RunIdentity,
    /// SHA-256 of this metadata (without this field) and every tensor, checked when the
    /// checkpoint is loaded (absent in checkpoints written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub content_sha256: Option<String>,
}

/// A checkpoint in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// Metadata.
    pub meta: CheckpointMeta,
    /// Model weights.
    pub model: HostWeights,
    /// Adam's state.
    pub adam: AdamHostState,
}

/// The folder of a run's checkpoints.
pub fn checkpoint_dir(run: &Path) -> PathBuf {
    run.join("checkpoints")
}

/// The checkpoint file after `epochs_done` epochs.
pub fn checkpoint_path(run: &Path, epochs_done: u64) -> PathBuf {
    checkpoint_dir(run).join(format!("epoch-{epochs_done:04}.safetensors"))
}

/// The checkpoint with the most completed epochs, if any.
pub fn latest_checkpoint(run: &Path) -> Result<Option<(u64, PathBuf)>> {
    let dir = checkpoint_dir(run);
    let entries = match std::fs::read_dir(&dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(&dir)(e)),
    };
    let mut best: Option<(u64, PathBuf)> = None;
    for entry in entries {
        let entry = entry.map_err(Error::io(&dir))?;
        let name = entry.file_name().to_string_lossy().to_string();
        let Some(n) = name
            .strip_prefix("epoch-")
            .and_then(|s| s.strip_suffix(".safetensors"))
            .and_then(|s| s.parse::<u64>().ok())
        else {
            continue;
        };
        if best.as_ref().is_none_or(|(b, _)| n > *b) {
            best = Some((n, entry.path()));
        }
    }
    Ok(best)
}

impl Checkpoint {
    /// The tensors of the file: model, then Adam's moments, each in the model file's layout.
    fn tensors(&self) -> Vec<NamedF32> {
        let mut tensors = named_tensors(&self.model, "model.");
        tensors.extend(named_tensors(&self.adam.m, "adam.m."));
        tensors.extend(named_tensors(&self.adam.v, "adam.v."));
        tensors
    }

    /// SHA-256 (hex) of the metadata's JSON without `content_sha256` and of every tensor's
    /// name, shape and little-endian values.
    fn content_sha256(&self, tensors: &[NamedF32]) -> String {
        use sha2::{Digest, Sha256};
        let meta = CheckpointMeta { content_sha256: None, ..self.meta.clone() };
        let mut h = Sha256::new();
        h.update(serde_json::to_string(&meta).expect("checkpoint metadata serialises").as_bytes());
        for (name, shape, values) in tensors {
            h.update(name.as_bytes());
            h.update([0]);
            for d in shape {
                h.update((*d as u64).to_le_bytes());
            }
            h.update(f32_bytes(values));
        }
        hex(&h.finalize())
    }

    /// Writes the checkpoint atomically to `path`, its content checksum in the metadata.
    pub fn save(&self, path: &Path) -> Result<()> {
        let tensors = self.tensors();
        let meta = CheckpointMeta {
            content_sha256: Some(self.content_sha256(&tensors)),
            ..self.meta.clone()
        };
        let json = serde_json::to_string(&meta).expect("checkpoint metadata serialises");
        let bytes = safetensors_bytes(&tensors, &json, path)?;
        write_atomic(path, &bytes)
    }

    /// Reads a checkpoint, checking its format, every tensor and its content checksum.
    pub fn load(path: &Path) -> Result<Self> {
        let missing = "not a sarnet checkpoint (no `sarnet` metadata)";
        let (bytes, meta): (_, CheckpointMeta) = read_with_metadata(path, missing, "checkpoint")?;
        if meta.format != CHECKPOINT_FORMAT || meta.version != CHECKPOINT_VERSION {
            return Err(Error::format(
                path,
                format!(
                    "format `{}` version {}, expected `{CHECKPOINT_FORMAT}` version {CHECKPOINT_VERSION}",
                    meta.format, meta.version
                ),
            ));
        }
        let st = parse(&bytes, path)?;
        let model = weights_from_safetensors(&st, "model.", path)?;
        let m = weights_from_safetensors(&st, "adam.m.", path)?;
        let v = weights_from_safetensors(&st, "adam.v.", path)?;
        let adam = AdamHostState { step: meta.adam_step, m, v };
        let checkpoint = Checkpoint { meta, model, adam };
        if let Some(recorded) = &checkpoint.meta.content_sha256 {
            let actual = checkpoint.content_sha256(&checkpoint.tensors());
            if &actual != recorded {
                return Err(Error::format(
                    path,
                    format!(
                        "checksum mismatch: the content hashes to {actual}, the file records \
                         {recorded}; the checkpoint is damaged (resume from an earlier one by \
                         removing this file)"
                    ),
                ));
            }
        }
        Ok(checkpoint)
    }
}
