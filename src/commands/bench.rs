//! `sarnet bench …`: benchmark commands printing one JSON object.

use clap::{Args, Subcommand};

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Renderer throughput: 640x480 depth+mask of a procedural mug (~20k
    /// triangles) and of a 4-object scene on a support plane; images per
    /// second, ms per image split into draw and read-back, peak memory.
    Render(RenderBenchArgs),
    /// Dataset build throughput end to end (procedural meshes, rendering,
    /// extraction, writing): instances per second and peak memory.
    Dataset(super::dataset::DatasetBenchArgs),
    /// Training throughput of SAR-Net (forward + backward + Adam step at
    /// the given batch and points) and single-instance inference time.
    Train(TrainBenchArgs),
}

#[derive(Args)]
pub struct TrainBenchArgs {
    /// Backend: cpu, wgpu or cuda.
    #[arg(long, default_value = "cpu")]
    backend: String,
    /// Samples per training step.
    #[arg(long, default_value_t = 32)]
    batch: usize,
    /// Points per sample.
    #[arg(long, default_value_t = 1024)]
    points: usize,
    /// Timed training steps (after one warm-up step).
    #[arg(long, default_value_t = 3)]
    steps: usize,
}

#[derive(Args)]
pub struct RenderBenchArgs {
    /// Images rendered per case (after a warm-up).
    #[arg(long, default_value_t = 512)]
    frames: usize,
    /// Instead: render the same 20 scenes with sarnet and with Blender
    /// Cycles (one sample, the cross-check's settings) and print images per
    /// second of each and the ratio. Needs the Blender Python (see `sarnet
    /// crosscheck --help`; $SARNET_BLENDER_PYTHON or .venv/bin/python).
    #[arg(long)]
    vs_blender: bool,
}

pub fn run(c: BenchCommand) -> anyhow::Result<()> {
    match c {
        BenchCommand::Render(a) if a.vs_blender => super::crosscheck::bench_vs_blender(),
        BenchCommand::Render(a) => {
            let result = sarnet_renderer::bench::bench_render(a.frames)?;
            println!("{}", serde_json::to_string_pretty(&result)?);
            Ok(())
        }
        BenchCommand::Dataset(a) => super::dataset::bench(a),
        BenchCommand::Train(a) => {
            let opts = sarnet_trainer::train::BenchOptions {
                backend: a.backend.parse()?,
                batch: a.batch,
                points: a.points,
                steps: a.steps,
                ..Default::default()
            };
            let report = sarnet_trainer::train::bench_train(&opts)?;
            println!("{}", serde_json::to_string_pretty(&report)?);
            Ok(())
        }
    }
}
