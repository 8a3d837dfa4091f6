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

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Matrix4, Vector3};
use sarnet_renderer::camera::Intrinsics;
use sarnet_renderer::dataset::{self, BuildOptions, SourceSpec};
use sarnet_renderer::mesh::lists::Split;
use sarnet_trainer::eval::{
    evaluate_set, write_evaluation, BoxStyle, ErrorSummary, EvalSetOptions, InstanceResult,
    Picture, PinholeCamera,
};
use sarnet_trainer::metrics::{EvalResult, IouMode, Statistic, SummaryMetric};
use sarnet_trainer::model::{load_model, Backend, HostWeights};
use sarnet_trainer::train::{self, Dataset, Init, TrainOptions};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args)]
pub struct DemoArgs {
    /// Output folder: train/ and val/ datasets, run/ (training), eval-untrained/,
    /// eval-trained/, overlays/, report.md, metrics.json.
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Training images to render (1 to 5 objects each).
    #[arg(long, default_value_t = 700)]
    train_images: u64,
    /// Validation images to render (unseen procedural instances).
    #[arg(long, default_value_t = 60)]
    val_images: u64,
    /// Training epochs.
    #[arg(long, default_value_t = 10)]
    epochs: u64,
    /// Points per sample in training and evaluation (the full recipe uses 1024).
    #[arg(long, default_value_t = 256)]
    points: usize,
    /// Samples per batch (the full recipe uses 32).
    #[arg(long, default_value_t = 16)]
    batch: usize,
    /// Initial learning rate (×0.75 every 4 epochs). The demo's 1e-3 is higher than the
    /// reference rule 1e-4 · batch / 8 so that a few thousand steps show learning.
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    /// Weight initialisation: torch (PyTorch's default, which leaves the per-point heads'
    /// plateau within the demo's budget), kaiming (He weights, zero head outputs) or
    /// reference (SAR-Net's N(0, 0.02)); see the README's Training section.
    #[arg(long, default_value = "torch")]
    init: String,
    /// Backend: cpu, wgpu or cuda (GPU ones need the cargo features `wgpu` / `cuda`).
    #[arg(long, default_value = "cpu")]
    backend: String,
    /// Seed of datasets, initialisation, shuffling and RANSAC.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Validation images drawn in overlays/.
    #[arg(long, default_value_t = 4)]
    overlays: u64,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

/// Wall time of each stage, seconds.
#[derive(Default, serde::Serialize)]
struct Timings {
    train_set: f64,
    val_set: f64,
    training: f64,
    eval_untrained: f64,
    eval_trained: f64,
}

/// Images per shard file of the demo's sets (four files each), which also locates the kept
/// validation images.
fn images_per_file(images: u64) -> u64 {
    images.div_ceil(4).clamp(1, 800)
}

fn build_set(
    a: &DemoArgs,
    split: Split,
    images: u64,
    dir: &Path,
    keep_images: bool,
) -> anyhow::Result<usize> {
    let seed = match split {
        Split::Val => a.seed + 1,
        _ => a.seed,
    };
    let mut opts = BuildOptions::new(
        SourceSpec::Procedural,
        split,
        dir.to_path_buf(),
        images,
        seed,
    );
    opts.keep_images = keep_images;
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
    a: &DemoArgs,
    weights: &HostWeights,
    set: &Dataset,
    out: &Path,
    label: &str,
) -> anyhow::Result<(EvalResult, ErrorSummary, Vec<InstanceResult>)> {
    let device = a.backend.parse::<Backend>()?.device()?;
    let model = weights.to_model(&device);
    let opts = EvalSetOptions {
        points: a.points,
        seed: a.seed,
        limit: None,
        batch: 16,
    };
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(set.len() as u64)
    };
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

pub fn run(a: DemoArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut t = Timings::default();
    let train_dir = a.out.join("train");
    let val_dir = a.out.join("val");
    let run_dir = a.out.join("run");

    let s = Instant::now();
    eprintln!(
        "[1/5] training set: {} procedural images (train split)",
        a.train_images
    );
    let train_samples = build_set(&a, Split::Train, a.train_images, &train_dir, false)?;
    t.train_set = s.elapsed().as_secs_f64();
    let s = Instant::now();
    eprintln!(
        "[2/5] validation set: {} images of unseen procedural instances (val split)",
        a.val_images
    );
    let val_samples = build_set(&a, Split::Val, a.val_images, &val_dir, true)?;
    t.val_set = s.elapsed().as_secs_f64();

    let s = Instant::now();
    let mut opts = TrainOptions::new(&train_dir, Some(val_dir.clone()), &run_dir);
    opts.epochs = a.epochs;
    opts.batch = a.batch;
    opts.lr = Some(a.lr);
    opts.points = a.points;
    opts.backend = a.backend.parse::<Backend>()?;
    opts.seed = a.seed;
    opts.init = a.init.parse::<Init>()?;
    opts.checkpoint_every = 1;
    opts.resume = train::checkpoint::latest_checkpoint(&run_dir)?.is_some();
    eprintln!(
        "[3/5] training: {} epochs of {train_samples} samples, {} points, batch {}{}",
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
            e.val
                .as_ref()
                .map_or(String::new(), |v| format!(", val {:.4}", v.total))
                + &e.val_pose.map_or(String::new(), |p| {
                    format!(
                        " ({:.1}°, {:.2} cm median)",
                        p.rotation_deg_median, p.translation_cm_median
                    )
                }),
            e.samples_per_second
        );
    })?;
    t.training = s.elapsed().as_secs_f64();

    let val = Dataset::open(&val_dir)?;
    let s = Instant::now();
    eprintln!("[4/5] evaluating the untrained network on {val_samples} validation instances");
    let (m0, e0, _) = evaluate(
        &a,
        &opts.init.weights(a.seed),
        &val,
        &a.out.join("eval-untrained"),
        "untrained",
    )?;
    t.eval_untrained = s.elapsed().as_secs_f64();
    let s = Instant::now();
    eprintln!("[5/5] evaluating the trained network");
    let trained = load_model(&summary.model)?;
    let (m1, e1, instances) = evaluate(&a, &trained, &val, &a.out.join("eval-trained"), "trained")?;
    t.eval_trained = s.elapsed().as_secs_f64();
    m1.write_metrics_json(&a.out.join("metrics.json"))?;

    let overlays = draw_overlays(&a, &val_dir, &instances)?;
    let report = report_md(
        &a,
        &opts,
        train_samples,
        val_samples,
        &t,
        started.elapsed().as_secs_f64(),
        [&m0, &m1],
        [&e0, &e1],
        &overlays,
    );
    sarnet_trainer::atomic_file::write_atomic(&a.out.join("report.md"), report.as_bytes())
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

/// Colour-mapped depth of the first validation images with the predicted (magenta, with
/// axes) and true (white) boxes of every instance. Returns the files relative to `out`.
fn draw_overlays(
    a: &DemoArgs,
    val_dir: &Path,
    instances: &[InstanceResult],
) -> anyhow::Result<Vec<String>> {
    let k = Intrinsics::parse("camera").map_err(anyhow::Error::msg)?;
    let camera = PinholeCamera {
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
    };
    let per_file = images_per_file(a.val_images);
    let dir = a.out.join("overlays");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut files = Vec::new();
    for image in 0..a.overlays.min(a.val_images) {
        let stem = val_dir
            .join("images")
            .join(format!("{:05}", image / per_file))
            .join(format!("{:04}", image % per_file));
        let depth_path = PathBuf::from(format!("{}_depth.png", stem.display()));
        if !depth_path.is_file() {
            continue;
        }
        let (w, h, depth) = super::predict::read_depth_m(&depth_path)?;
        let mask_path = PathBuf::from(format!("{}_mask.png", stem.display()));
        let (_, _, mask) = super::predict::read_mask(&mask_path)?;
        let mut picture =
            Picture::from_depth_masked(w, h, &depth, |i| mask.get(i).is_some_and(|&m| m != 255));
        for inst in instances.iter().filter(|i| i.image_index == image as u32) {
            let size = Vector3::from(inst.gt_extents) * inst.gt_nocs_scale;
            picture.draw_pose(
                &camera,
                &rows(&inst.gt_pose_cv),
                &size,
                BoxStyle::GroundTruth,
            );
            picture.draw_pose(
                &camera,
                &rows(&inst.pred_pose_cv),
                &Vector3::from(inst.pred_size_m),
                BoxStyle::Prediction,
            );
        }
        let name = format!("val-{image:04}.png");
        picture
            .write_png(&dir.join(&name))
            .with_context(|| dir.join(&name).display().to_string())?;
        files.push(format!("overlays/{name}"));
    }
    Ok(files)
}

fn rows(m: &[[f64; 4]; 4]) -> Matrix4<f64> {
    Matrix4::from_fn(|r, c| m[r][c])
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.1}"))
}

/// The untrained-vs-trained table (markdown).
fn side_by_side(m: [&EvalResult; 2], e: [&ErrorSummary; 2]) -> String {
    let mut s = String::from("| validation set | untrained | trained |\n|---|---:|---:|\n");
    let rows: [(&str, fn(&ErrorSummary) -> f64); 4] = [
        ("median rotation error (°)", |e| e.all.rotation_deg_median),
        ("median translation error (cm)", |e| {
            e.all.translation_cm_median
        }),
        ("median size error (%)", |e| e.all.size_percent_median),
        ("within 10° and 5 cm (%)", |e| {
            e.all.within_10deg_5cm_percent
        }),
    ];
    for (name, f) in rows {
        let _ = writeln!(s, "| {name} | {:.2} | {:.2} |", f(e[0]), f(e[1]));
    }
    for metric in SummaryMetric::AP {
        let v = |r: &EvalResult| fmt(r.value(Statistic::Ap, metric, None).map(|x| x * 100.0));
        let _ = writeln!(
            s,
            "| mAP {} (%) | {} | {} |",
            metric.key(),
            v(m[0]),
            v(m[1])
        );
    }
    s
}

#[allow(clippy::too_many_arguments)]
fn report_md(
    a: &DemoArgs,
    opts: &TrainOptions,
    train_samples: usize,
    val_samples: usize,
    t: &Timings,
    total: f64,
    m: [&EvalResult; 2],
    e: [&ErrorSummary; 2],
    overlays: &[String],
) -> String {
    let mut s = String::from("# sarnet demo\n\n");
    let _ = writeln!(
        s,
        "SAR-Net trained and evaluated on the built-in procedural meshes of the six NOCS \
         categories, on the `{}` backend, in {:.1} minutes.\n",
        a.backend,
        total / 60.0
    );
    s.push_str("## What ran\n\n");
    let _ = writeln!(
        s,
        "- Training set: {} rendered images, {train_samples} instances of the procedural train \
         split (`train/`).",
        a.train_images
    );
    let _ = writeln!(
        s,
        "- Validation set: {} images, {val_samples} instances of procedural meshes never seen in \
         training (the val split, `val/`).",
        a.val_images
    );
    let lr = opts.lr.unwrap_or(1e-4 * opts.batch as f64 / 8.0);
    let _ = writeln!(
        s,
        "- Network: the full SAR-Net architecture (4,620,872 parameters), `{}` initialisation. \
         Reduced against the reference recipe (1024 points, batch 32, 623,143 samples, many \
         epochs): {} points per sample, batch {}, {} epochs over {train_samples} samples, \
         learning rate {lr:.1e} (×0.75 every 4 epochs). `sarnet demo --backend wgpu --points \
         1024 --batch 32 --epochs 100 --train-images 20800 --init reference --lr 4e-4` is \
         the full recipe.",
        opts.init.name(),
        opts.points,
        opts.batch,
        opts.epochs
    );
    let _ = writeln!(
        s,
        "- Wall time: training set {:.0} s, validation set {:.0} s, training {:.0} s, \
         evaluation {:.0} s + {:.0} s.\n",
        t.train_set, t.val_set, t.training, t.eval_untrained, t.eval_trained
    );
    s.push_str("## Untrained vs trained\n\n");
    s.push_str(
        "The untrained network is the initialisation training started from. Errors are over \
         all validation instances (rotation about y only for bottle, bowl, can and mugs with a \
         hidden handle); mAP values are means over the six classes, in percent.\n\n",
    );
    s.push_str(&side_by_side(m, e));
    s.push_str("\n## Trained model, per class\n\nNOCS metrics (`eval-trained/metrics.json`, also `metrics.json`):\n\n```\n");
    s.push_str(&m[1].table());
    s.push_str("```\n\nPose errors (`eval-trained/errors.json`):\n\n```\n");
    s.push_str(&e[1].table());
    s.push_str("```\n\nThe same for the untrained network:\n\n```\n");
    s.push_str(&e[0].table());
    s.push_str("```\n\n## Loss curves\n\n![loss curves](run/curves.png)\n\n");
    s.push_str("AP curves of the trained model: `eval-trained/*.png`.\n\n## Overlays\n\n");
    s.push_str("Validation images (depth: objects in colour, near yellow to far blue; the table in gray): predicted box in magenta with the object axes (x red, y green, z blue), true box in white.\n\n");
    for f in overlays {
        let _ = writeln!(s, "![{f}]({f})");
    }
    s
}
