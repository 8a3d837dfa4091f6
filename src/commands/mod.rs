//! Subcommands, one module each.

mod bench;
mod crosscheck;
mod dataset;
mod demo;
mod devices;
mod eval;
mod meshes;
mod metrics;
mod predict;
mod render;
mod segment;
mod train;

use clap::{Args, Parser, Subcommand};
use sarnet_renderer::mesh::simplify::SimplifyConfig;

/// sarnet: train category-level 6D object pose and size estimators
/// (SAR-Net) from synthetic depth.
#[derive(Parser)]
#[command(name = "sarnet", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file to depth.exr, depth.png, mask.png, coord.png and meta.json.
    Render(render::RenderArgs),
    /// Mesh tools: write procedural meshes, inspect a mesh file, write model-id lists.
    #[command(subcommand)]
    Meshes(meshes::MeshesCommand),
    /// SAR-Net training sets: build, merge, check, preview, config.
    #[command(subcommand)]
    Dataset(dataset::DatasetCommand),
    /// Train SAR-Net on a dataset (checkpoints, resume, log.jsonl).
    Train(train::TrainArgs),
    /// Convert a reference PyTorch checkpoint into a sarnet file: SAR-Net into a model file,
    /// 3D-GCN into a segmenter file (told apart by the state dict's keys).
    ImportTorch(train::ImportArgs),
    /// Run the network in test mode on points, templates and categories from a safetensors file.
    Forward(train::ForwardArgs),
    /// Run the 3D-GCN segmenter on points and categories from a safetensors file (logits).
    SegmentForward(segment::SegmentForwardArgs),
    /// Train the 3D-GCN segmenter on a `--segmentation` dataset (checkpoints, resume,
    /// log.jsonl with validation accuracy and object IoU).
    TrainSegmenter(segment::TrainSegmenterArgs),
    /// Predict every instance of a dataset folder with a model and score it:
    /// results.json, per-instance errors, metrics.json, plots.
    Eval(eval::EvalArgs),
    /// Pose and size of one instance of a depth image and its mask (pose.json,
    /// optional overlay PNG).
    Predict(predict::PredictArgs),
    /// The whole product on the built-in procedural meshes: build train and
    /// validation sets, train a reduced SAR-Net, evaluate it against the
    /// untrained network, write report.md and metrics.json.
    Demo(demo::DemoArgs),
    /// Score a results file with the NOCS metrics (mAP at IoU 25/50/75 and
    /// degree/cm thresholds, accuracies): table, metrics.json, PNG plots.
    Metrics(metrics::MetricsArgs),
    /// Benchmarks that print JSON figures.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Render scene files with sarnet and with Blender Cycles and compare
    /// depth and masks (report.json, diff.png per scene).
    Crosscheck(crosscheck::CrosscheckArgs),
    /// Compare two depth EXRs (and optionally their masks): IoU, pixels
    /// valid in one only, |Δdepth| statistics; report.json and diff.png.
    CompareDepth(crosscheck::CompareDepthArgs),
}

impl Cli {
    /// Whether the command trains a network (malloc is tuned for it: `train/memory.rs`).
    pub fn trains(&self) -> bool {
        matches!(
            self.command,
            Command::Train(_)
                | Command::TrainSegmenter(_)
                | Command::Demo(_)
                | Command::Bench(bench::BenchCommand::Train(_))
        )
    }
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Render(a) => render::run(a),
        Command::Meshes(c) => meshes::run(c),
        Command::Dataset(c) => dataset::run(c),
        Command::Bench(c) => bench::run(c),
        Command::Metrics(a) => metrics::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Predict(a) => predict::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Train(a) => train::train(a),
        Command::ImportTorch(a) => train::import_torch(a),
        Command::Forward(a) => train::forward(a),
        Command::SegmentForward(a) => segment::forward(a),
        Command::TrainSegmenter(a) => segment::train(a),
        Command::Crosscheck(a) => crosscheck::run_crosscheck(a),
        Command::CompareDepth(a) => crosscheck::run_compare_depth(a),
    }
}

/// Error-bounded simplification of heavy file meshes at load, shared by the commands that
/// load mesh files for rendering.
#[derive(Args, Clone, Debug)]
pub struct SimplifyArgs {
    /// Simplify each file mesh with more triangles than --simplify-above as far as its
    /// surface stays within this many millimetres of the original, on the object at its
    /// largest NOCS scale (so a bound on the depth difference of every view; 0.05 mm at
    /// 0.4 m is 0.07 px). The NOCS frame, extents and ground truth stay the original
    /// mesh's. 0 turns it off. [default: the config's simplify.error_mm, else 0.05]
    #[arg(long, value_name = "MM")]
    simplify_error_mm: Option<f64>,
    /// Triangle budget: only file meshes with more triangles than this are simplified
    /// (procedural meshes never are). [default: the config's simplify.above_triangles,
    /// else 60000, above every procedural and fixture mesh]
    #[arg(long, value_name = "TRIANGLES")]
    simplify_above: Option<usize>,
    /// Draw every face of every mesh (the same as --simplify-error-mm 0).
    #[arg(long, conflicts_with = "simplify_error_mm")]
    no_simplify: bool,
}

impl SimplifyArgs {
    /// `base` (a config's settings, or the defaults) with the options given applied.
    pub fn apply(&self, base: SimplifyConfig) -> anyhow::Result<SimplifyConfig> {
        let mut s = base;
        if let Some(mm) = self.simplify_error_mm {
            s.error_mm = mm;
        }
        if let Some(n) = self.simplify_above {
            s.above_triangles = n;
        }
        if self.no_simplify {
            s.error_mm = 0.0;
        }
        s.validate().map_err(|e| anyhow::anyhow!("--simplify-error-mm: {e}"))?;
        Ok(s)
    }
}

/// Prints a command's machine-readable result: pretty JSON on standard output, one value.
pub fn print_json(value: &impl serde::Serialize) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}
