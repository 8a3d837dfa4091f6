//! `sarnet demo`: the whole product on the built-in procedural meshes, end to end.
//!
//! 1. builds a training set (procedural train split) and a held-out validation set (the
//!    val split: procedural instances never seen in training), keeping the validation
//!    images for overlays;
//! 2. trains SAR-Net (the full network, reduced points, samples and epochs by default);
//! 3. evaluates the untrained network (the weights training started from) and the trained
//!    one on the validation set;
//! 4. writes `report.md` (tables, curves, overlays) and `metrics.json` of the trained model.
//!
//! Every stage resumes: a rerun with the same options reuses finished datasets, continues
//! training from the last checkpoint and redoes only the evaluation and the report.

mod overlays;
mod report;
mod segmenter;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use sarnet_renderer::atomic_file::write_bytes_atomic;
use sarnet_renderer::dataset::{self, BuildOptions, NoiseKind, SourceSpec};
use sarnet_renderer::mesh::lists::Split;
use sarnet_trainer::data::DatasetReader;
use sarnet_trainer::eval::{
    evaluate_set, write_evaluation, ErrorSummary, EvalSetOptions, InstanceResult,
};
use sarnet_trainer::metrics::{EvalResult, IouMode};
use sarnet_trainer::model::{load_model, Backend, HostWeights};
use sarnet_trainer::train::{self, Init, TrainOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

use overlays::draw_overlays;
use report::{report_md, side_by_side};

/// What `sarnet demo` runs (the command line's options).
#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// Output folder: train/ and val/ datasets, run/ (training), eval-untrained/,
    /// eval-trained/, overlays/, report.md, metrics.json.
    pub out: PathBuf,
    /// Training images to render (1 to 5 objects each).
    pub train_images: u64,
    /// Validation images to render (unseen procedural instances).
    pub val_images: u64,
    /// Training epochs.
    pub epochs: u64,
    /// Points per sample in training and evaluation (the full recipe uses 1024).
    pub points: usize,
    /// Samples per batch (the full recipe uses 32).
    pub batch: usize,
    /// Initial learning rate (×0.75 every 4 epochs). The demo's 1e-3 is higher than the
    /// reference rule 1e-4 · batch / 8 so that a few thousand steps show learning.
    pub lr: f64,
    /// Weight initialisation: torch (PyTorch's default, which leaves the per-point heads'
    /// plateau within the demo's budget), kaiming (He weights, zero head outputs) or
    /// reference (SAR-Net's N(0, 0.02)); see the README's Training section.
    pub init: Init,
    /// Backend: cpu, wgpu or cuda (GPU ones need the cargo features `wgpu` / `cuda`).
    pub backend: Backend,
    /// Seed of datasets, initialisation, shuffling and RANSAC.
    pub seed: u64,
    /// Validation images drawn in overlays/.
    pub overlays: u64,
    /// No progress bars.
    pub quiet: bool,
    /// Training samples the reduced segmenter sees (the first ones of the training set).
    pub segmenter_samples: usize,
    /// Segmenter epochs.
    pub segmenter_epochs: u64,
    /// Points per sample for the segmenter (the reference uses 2048; at least 816).
    pub segmenter_points: usize,
    /// Depth-sensor model of both sets.
    pub noise: NoiseKind,
}

/// Wall time of each stage, seconds.
#[derive(Default, serde::Serialize)]
pub(crate) struct Timings {
    pub(crate) train_set: f64,
    pub(crate) val_set: f64,
    pub(crate) training: f64,
    pub(crate) eval_untrained: f64,
    pub(crate) eval_trained: f64,
    pub(crate) segmenter: f64,
    pub(crate) eval_masks: f64,
}

/// Images per shard file of the demo's sets (four files each), which also locates the kept
/// validation images.
fn images_per_file(images: u64) -> u64 {
    images.div_ceil(4).clamp(1, 800)
}

fn build_set(
    a: &DemoOptions,
    split: Split,
    images: u64,
    dir: &Path,
    keep_images: bool,
) -> anyhow::Result<usize> {
    let seed = match split {
        Split::Val => a.seed + 1,
        _ => a.seed,
    };
    let mut opts =
        BuildOptions::new(SourceSpec::Procedural, split, dir.to_path_buf(), images, seed);
    opts.keep_images = keep_images;
    opts.noise = a.noise;
    opts.segmentation = true;
    opts.images_per_file = Some(images_per_file(images));
    opts.progress = !a.quiet;
    opts.command_line = vec!["sarnet".into(), "demo".into()];
    let summary = dataset::build(&opts).with_context(|| format!("building {}", dir.display()))?;
    let samples = summary.manifest.as_ref().map_or(0, |m| m.samples as usize);
    eprintln!(
        "{}: {} images, {} instances ({} files built, {} present) in {:.0} s",
        dir.display(),
        images,
        samples,
        summary.files_built,
        summary.files_present,
        summary.total_seconds
    );
    Ok(samples)
}

fn evaluate(
    a: &DemoOptions,
    weights: &HostWeights,
    set: &DatasetReader,
    out: &Path,
    label: &str,
) -> anyhow::Result<(EvalResult, ErrorSummary, Vec<InstanceResult>)> {
    let device = a.backend.device()?;
    let model = weights.to_model(&device);
    let opts = EvalSetOptions { points: a.points, seed: a.seed, limit: None, batch: 16 };
    let bar = if a.quiet { ProgressBar::hidden() } else { ProgressBar::new(set.len() as u64) };
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "eval {label} {{bar:30}} {{pos}}/{{len}} eta {{eta}}"
        ))
        .expect("valid template"),
    );
    let evaluation = evaluate_set(&model, set, &opts, |done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    let (metrics, errors) = write_evaluation(out, &evaluation, IouMode::Fixed)?;
    Ok((metrics, errors, evaluation.instances))
}

/// Runs the demo; every stage resumes from what an earlier run left.
pub fn run(a: &DemoOptions) -> anyhow::Result<()> {
    let started = Instant::now();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut t = Timings::default();
    let train_dir = a.out.join("train");
    let val_dir = a.out.join("val");
    let run_dir = a.out.join("run");

    let s = Instant::now();
    eprintln!("[1/7] training set: {} procedural images (train split)", a.train_images);
    let train_samples = build_set(a, Split::Train, a.train_images, &train_dir, false)?;
    t.train_set = s.elapsed().as_secs_f64();
    let s = Instant::now();
    eprintln!(
        "[2/7] validation set: {} images of unseen procedural instances (val split)",
        a.val_images
    );
    let val_samples = build_set(a, Split::Val, a.val_images, &val_dir, true)?;
    t.val_set = s.elapsed().as_secs_f64();

    let s = Instant::now();
    let mut opts = TrainOptions::new(&train_dir, Some(val_dir.clone()), &run_dir);
    opts.epochs = a.epochs;
    opts.batch = a.batch;
    opts.lr = Some(a.lr);
    opts.points = a.points;
    opts.backend = a.backend;
    opts.seed = a.seed;
    opts.init = a.init;
    opts.checkpoint_every = 1;
    opts.resume = train::checkpoint::latest_checkpoint(&run_dir)?.is_some();
    eprintln!(
        "[3/7] training: {} epochs of {train_samples} samples, {} points, batch {}{}",
        a.epochs,
        a.points,
        a.batch,
        if opts.resume { " (resuming)" } else { "" }
    );
    let summary = train::train(&opts, |e| {
        eprintln!(
            "  epoch {}: loss {:.4} (sa {:.4} sc {:.4} oc {:.4} os {:.4}){}, {:.1} samples/s",
            e.epoch,
            e.train.total,
            e.train.sa,
            e.train.sc,
            e.train.oc,
            e.train.os,
            e.val.as_ref().map_or(String::new(), |v| format!(", val {:.4}", v.total))
                + &e.val_pose.map_or(String::new(), |p| {
                    format!(
                        " ({:.1}°, {:.2} cm median)",
                        p.rotation_deg_median, p.translation_cm_median
                    )
                }),
            e.throughput.samples_per_second
        );
    })?;
    t.training = s.elapsed().as_secs_f64();

    let val = sarnet_trainer::data::open(&val_dir)?;
    let s = Instant::now();
    eprintln!("[4/7] evaluating the untrained network on {val_samples} validation instances");
    let (m0, e0, _) =
        evaluate(a, &opts.init.weights(a.seed), &val, &a.out.join("eval-untrained"), "untrained")?;
    t.eval_untrained = s.elapsed().as_secs_f64();
    let s = Instant::now();
    eprintln!("[5/7] evaluating the trained network");
    let trained = load_model(&summary.model)?;
    let (m1, e1, instances) = evaluate(a, &trained, &val, &a.out.join("eval-trained"), "trained")?;
    t.eval_trained = s.elapsed().as_secs_f64();
    m1.write_metrics_json(&a.out.join("metrics.json"))?;

    let s = Instant::now();
    eprintln!(
        "[6/7] segmenter: {} epochs on the first {} training samples' detector masks, {} points",
        a.segmenter_epochs, a.segmenter_samples, a.segmenter_points
    );
    let seg_log = segmenter::train(a, &train_dir, &val_dir)?;
    t.segmenter = s.elapsed().as_secs_f64();
    let s = Instant::now();
    eprintln!(
        "[7/7] the trained network on simulated detector masks, without and with the segmenter"
    );
    let raw = segmenter::score(a, &trained, &val, "eval-detector-masks", false)?;
    let purified = segmenter::score(a, &trained, &val, "eval-detector-masks-segmenter", true)?;
    t.eval_masks = s.elapsed().as_secs_f64();

    let overlays = draw_overlays(a, &val, &instances)?;
    let report = report_md(
        a,
        &opts,
        train_samples,
        val_samples,
        &t,
        started.elapsed().as_secs_f64(),
        [&m0, &m1],
        [&e0, &e1],
        &overlays,
        &report::MaskTable {
            true_masks: (&m1, &e1),
            raw: &raw,
            purified: &purified,
            seg_log: &seg_log,
        },
    );
    write_bytes_atomic(&a.out.join("report.md"), report.as_bytes())
        .with_context(|| a.out.join("report.md").display().to_string())?;
    println!("{}", side_by_side([&m0, &m1], [&e0, &e1]));
    eprintln!(
        "wrote {} and {} in {:.0} s",
        a.out.join("report.md").display(),
        a.out.join("metrics.json").display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
