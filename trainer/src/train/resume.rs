//! `--resume`: the model, optimiser, schedule position and log of the last
//! checkpoint, refused when the run's options differ.

use std::path::Path;

use burn::tensor::Device;

use super::adam::Adam;
use super::checkpoint::{Checkpoint, RunIdentity};
use super::log::{read_log, EpochRecord};
use super::schedule::StepLr;
use crate::model::error::{Error, Result};
use crate::model::network::SarNet;

pub(super) type Resumed = (SarNet, Adam, u64, Vec<EpochRecord>);

/// Restores model, optimiser, schedule position and the log up to the checkpoint.
pub(super) fn resume_from(
    path: &Path,
    identity: &RunIdentity,
    schedule: &StepLr,
    log_path: &Path,
    device: &Device,
) -> Result<Resumed> {
    let checkpoint = Checkpoint::load(path)?;
    if &checkpoint.meta.run != identity {
        return Err(Error::format(
            path,
            format!(
                "was written by a run with other options ({}): resume with the same options",
                identity_differences(&checkpoint.meta.run, identity).join("; ")
            ),
        ));
    }
    if &checkpoint.meta.scheduler != schedule {
        return Err(Error::format(
            path,
            format!(
                "was written with learning rate {} (×{} every {} epochs); this run has {} (×{} every {})",
                checkpoint.meta.scheduler.lr0,
                checkpoint.meta.scheduler.gamma,
                checkpoint.meta.scheduler.step_epochs,
                schedule.lr0,
                schedule.gamma,
                schedule.step_epochs
            ),
        ));
    }
    let done = checkpoint.meta.epochs_done;
    // Epochs logged after the checkpoint are redone, so their lines are dropped.
    let mut log = read_log(log_path)?;
    log.retain(|r| r.epoch < done);
    if log.len() as u64 != done {
        return Err(Error::format(
            log_path,
            format!("holds {} epochs before the checkpoint after epoch {done}", log.len()),
        ));
    }
    let model = checkpoint.model.to_model(device);
    let adam = Adam::from_host(checkpoint.meta.adam, &checkpoint.adam, device);
    Ok((model, adam, done, log))
}

/// The options that differ, as `--name: checkpoint's value, this run's value`.
fn identity_differences(old: &RunIdentity, new: &RunIdentity) -> Vec<String> {
    let (serde_json::Value::Object(a), serde_json::Value::Object(b)) = (
        serde_json::to_value(old).expect("serialises"),
        serde_json::to_value(new).expect("serialises"),
    ) else {
        return Vec::new();
    };
    a.iter()
        .filter(|(k, v)| b.get(k.as_str()) != Some(v))
        .map(|(k, v)| {
            let option = match k.as_str() {
                "train_samples" => "training samples (--data)".to_string(),
                other => format!("--{}", other.replace('_', "-")),
            };
            let theirs = b.get(k.as_str()).map_or("missing".to_string(), |v| v.to_string());
            format!("{option}: {v} in the checkpoint, {theirs} now")
        })
        .collect()
}
