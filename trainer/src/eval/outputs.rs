//! The files of an evaluation folder: `results.json` (NOCS-style records, the input of
//! `sarnet metrics`), `instances.jsonl` (one line per instance with its errors),
//! `errors.json` (per-class error statistics), `metrics.json` and the AP plots.

use std::path::Path;

use anyhow::Context;

use super::set::SetEvaluation;
use super::summary::{summarise, ErrorSummary};
use crate::metrics::{evaluate, write_plots, EvalOptions, EvalResult, IouMode};
use sarnet_renderer::atomic_file::write_bytes_atomic;
use sarnet_renderer::staged_dir::StagedDir;

/// Whether `name` is a file an evaluation folder holds.
pub fn is_evaluation_file(name: &str) -> bool {
    [".json", ".jsonl", ".png"].iter().any(|ext| name.ends_with(ext))
}

/// Scores an evaluation and writes its files into `target`, staged: the folder is replaced
/// whole (see [`StagedDir`]), so it never mixes the files of two evaluations; an existing
/// folder must hold only evaluation files.
pub fn write_evaluation(
    target: &Path,
    evaluation: &SetEvaluation,
    iou_mode: IouMode,
) -> anyhow::Result<(EvalResult, ErrorSummary)> {
    let staged = StagedDir::new(target, &format!("eval --out {}", target.display()))?;
    let out = staged.path();
    let write = |name: &str, bytes: Vec<u8>| -> anyhow::Result<()> {
        let path = out.join(name);
        write_bytes_atomic(&path, &bytes).context("writing an evaluation file")
    };
    write("results.json", serde_json::to_vec(&evaluation.records)?)?;
    let mut lines = Vec::new();
    for inst in &evaluation.instances {
        serde_json::to_writer(&mut lines, inst)?;
        lines.push(b'\n');
    }
    write("instances.jsonl", lines)?;
    let summary = summarise(&evaluation.instances);
    write("errors.json", serde_json::to_vec_pretty(&summary)?)?;
    let opts = EvalOptions { iou_mode, ..Default::default() };
    let result = evaluate(&evaluation.records, &opts)?;
    result.write_metrics_json(&out.join("metrics.json"))?;
    write_plots(out, &result)?;
    staged.publish(is_evaluation_file)?;
    Ok((result, summary))
}
