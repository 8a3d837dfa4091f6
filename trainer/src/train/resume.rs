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
                "was written with {:?}; this run has {identity:?}: resume with the same options",
                checkpoint.meta.run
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
