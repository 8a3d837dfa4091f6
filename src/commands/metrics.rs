//! `sarnet metrics`: NOCS evaluation of any method's results file.

use anyhow::Context;
use clap::Args;
use sarnet_trainer::metrics::{self, EvalOptions, IouMode};
use std::path::PathBuf;

#[derive(Args)]
pub struct MetricsArgs {
    /// Results JSON: a list of per-image records with gt_class_ids (1..6:
    /// bottle, bowl, camera, can, laptop, mug), gt_RTs (4x4, NOCS scale in
    /// the 3x3), gt_scales (normalized extents), gt_handle_visibility,
    /// pred_class_ids, pred_RTs (4x4, unit rotation), pred_scales (metric
    /// extents) and pred_scores: the content of the NOCS result files.
    #[arg(long)]
    input: PathBuf,
    /// Folder for metrics.json and the AP plots (PNG) against IoU, degree
    /// and cm thresholds; without it only the table is printed.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Use the original NOCS 3D IoU (per-corner max/min) to reproduce older
    /// papers' numbers, instead of SAR-Net's fixed per-axis boxes.
    #[arg(long)]
    nocs_iou: bool,
}

pub fn run(a: MetricsArgs) -> anyhow::Result<()> {
    let opts = EvalOptions {
        iou_mode: if a.nocs_iou { IouMode::NocsBug } else { IouMode::Fixed },
        ..Default::default()
    };
    let result = metrics::evaluate_file(&a.input, &opts)?;
    println!("{}", result.table());
    if let Some(out) = &a.out {
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        result.write_metrics_json(&out.join("metrics.json"))?;
        let plots = metrics::write_plots(out, &result)?;
        eprintln!("wrote {} and {} plots", out.join("metrics.json").display(), plots.len());
    }
    Ok(())
}
