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

use clap::{Parser, Subcommand};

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
