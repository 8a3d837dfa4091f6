//! The files of an evaluation folder: `results.json` (NOCS-style records, the input of
//! `sarnet metrics`), `instances.jsonl` (one line per instance with its errors),
//! `errors.json` (per-class error statistics), `metrics.json` and the AP plots.

use std::path::Path;

use anyhow::Context;

use super::set::SetEvaluation;
use super::summary::{summarise, ErrorSummary};
use crate::metrics::{evaluate, write_plots, EvalOptions, EvalResult, IouMode};
use sarnet_renderer::atomic_file::write_bytes_atomic;

/// Scores an evaluation and writes its files into `out` (created if needed).
pub fn write_evaluation(
    out: &Path,
    evaluation: &SetEvaluation,
    iou_mode: IouMode,
) -> anyhow::Result<(EvalResult, ErrorSummary)> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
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
    Ok((result, summary))
}
