//! What a run folder holds besides checkpoints and the log: the model file
//! and the training set's templates (so `sarnet predict` finds the
//! templates a model was trained with next to it).

use std::path::{Path, PathBuf};

use sarnet_renderer::atomic_file::write_bytes_atomic;
use sarnet_renderer::dataset::format::template::{template_file_name, template_obj_text};
use sarnet_renderer::dataset::format::TEMPLATE_DIR;

use crate::data::DatasetReader;
use crate::model::error::{Error, Result};

/// The final model file of a run: `RUN/model.safetensors`.
pub fn model_path(run: &Path) -> PathBuf {
    run.join("model.safetensors")
}

/// The epoch log of a run: `RUN/log.jsonl`.
pub fn log_path(run: &Path) -> PathBuf {
    run.join("log.jsonl")
}

/// Writes the training set's templates to `RUN/templates/`, in the files
/// of the dataset format.
pub(super) fn write_templates(out: &Path, set: &DatasetReader) -> Result<()> {
    let dir = out.join(TEMPLATE_DIR);
    std::fs::create_dir_all(&dir).map_err(Error::io(&dir))?;
    for (category, points) in set.templates() {
        let path = dir.join(template_file_name(*category, points.len()));
        write_bytes_atomic(&path, template_obj_text(points).as_bytes())
            .map_err(Error::write(&path))?;
    }
    Ok(())
}
