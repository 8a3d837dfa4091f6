//! `sarnet dataset …`: build, merge, check, preview and export SAR-Net training sets.

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use sarnet_renderer::dataset::config::{DatasetConfig, DEFAULT_CONFIG_JSON};
use sarnet_renderer::dataset::export::{export, ExportFormat, ExportOptions};
use sarnet_renderer::dataset::format::manifest::recorded_command_line;
use sarnet_renderer::dataset::preview::{load_sample, write_ply, write_preview_png, Layers};
use sarnet_renderer::dataset::{self, BuildOptions, NoiseKind, SourceSpec};
use sarnet_renderer::mesh::lists::Split;
use sarnet_renderer::mesh::UpAxis;
use std::path::PathBuf;

/// The environment variable of the kill-and-resume test hook.
const ABORT_HOOK: &str = "SARNET_TEST_ABORT_AFTER_SHARDS";

#[derive(Subcommand)]
pub enum DatasetCommand {
    /// Render random tabletop scenes and write SAR-Net training samples
    /// (observed cloud, SC, R, OC, OS, ...) as safetensors shards with a
    /// manifest. Deterministic: the same options give the same bytes.
    /// Rerunning an interrupted build finishes it; `--shard I/N` builds one
    /// share of the files, `sarnet dataset merge` joins the shares.
    Build(BuildArgs),
    /// Join the shard files of `--shard` builds into OUT and write
    /// OUT/manifest.json (identical to a single-machine build's).
    Merge(MergeArgs),
    /// Verify a dataset: checksums, counts, and per sample R orthonormal
    /// with det 1, the SC relation, OC/OS against the pose, positive sizes,
    /// normalized points, no NaN. Names the bad shard and sample.
    Check(CheckArgs),
    /// Draw one sample: observed cloud (blue), SC (orange), the template
    /// rotated by R (green) and the box (red), camera and top views.
    Preview(PreviewArgs),
    /// Print the built-in dataset config (a starting point for --config).
    Config,
    /// Write a finished build in a layout other tools read: `nocs` (the NOCS CAMERA
    /// release, for SPD, DPDN and the methods on their preprocessing) or
    /// `sarnet-reference` (the SAR-Net reference trainer's processed files and json).
    /// Streams, resumes (rerun the same command), takes `--shard I/N`; prints JSON.
    Export(ExportArgs),
}

#[derive(Args)]
pub struct ExportArgs {
    /// The finished dataset folder (with manifest.json). `nocs` copies the colour, mask
    /// and coord images a --keep-images build kept and derives the depth files from its
    /// kept depth; for a build without kept images it first renders them again (the
    /// same bytes the build would have kept) into ROOT/.sarnet_render/, removed when the
    /// export completes (every --shard task renders all images: SPD's numbering needs
    /// each image's mask). The printed JSON says which ("rendered").
    #[arg(long)]
    data: PathBuf,
    /// nocs: ROOT/CAMERA/{split}/{05d}/{04d}_{color,depth,mask,coord}.png and _meta.txt
    /// (10 images a folder, numbered without gaps over the images SPD keeps),
    /// ROOT/camera_full_depths, ROOT/obj_models/{split}/{synset}/{model}/model.obj and
    /// bbox.txt, ROOT/camera -> CAMERA, empty Real/ folders, for a val build
    /// ROOT/results/nocs_results/val/*.pkl (numpy, via scripts/nocs_results_pkl.py with
    /// $SARNET_PYTHON, .venv/bin/python or python3), and ROOT/sarnet_export.json (which
    /// build image each exported image is). Export a train and a val build into one ROOT
    /// to fill both splits. sarnet-reference: ROOT/camera_{split}_processed/<category>/
    /// <model_id>/<k>_{obsv.obj,SA.obj,SC.obj,rot.txt,sOC.txt,OS.txt},
    /// ROOT/template_FPS/ and ROOT/camera_{split}.json (entry k = sample k).
    #[arg(long)]
    format: ExportFormat,
    /// The export root (created).
    #[arg(long)]
    out: PathBuf,
    /// Export only share I of N (nocs: the 10-image folders f with f mod N = I;
    /// sarnet-reference: the samples k with k mod N = I), for cluster array jobs.
    #[arg(long, default_value = "0/1", value_parser = parse_shard)]
    shard: (u32, u32),
    /// Draw no progress bars.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
pub struct BuildArgs {
    /// Meshes: procedural (a generated pool per category; mesh i has seed
    /// 2i in train, 2i+1 in val), shapenet:ROOT (ShapeNetCore v2 or v1),
    /// nocs:ROOT (obj_models/<split>/) or dir:ROOT:CATEGORY (a folder of
    /// .obj/.gltf/.glb meshes of one category).
    #[arg(long)]
    source: SourceSpec,
    /// Split: train or val. Picks the procedural seeds, the NOCS folder and
    /// the model-id lists (<lists>/<category>_<split>.txt).
    #[arg(long)]
    split: Split,
    /// Output folder (created; rerun with the same options to resume).
    #[arg(long)]
    out: PathBuf,
    /// Number of images to render.
    #[arg(long)]
    images: u64,
    /// Seed: every draw of image i comes from streams of (seed, i).
    #[arg(long)]
    seed: u64,
    /// Objects per image: N, or MIN..MAX drawn uniformly.
    #[arg(long, default_value = "1..5", value_parser = parse_range)]
    objects_per_image: (u32, u32),
    /// Build only the shard files k with k mod N = I (for cluster jobs;
    /// then run `sarnet dataset merge`). Not recorded in the manifest.
    #[arg(long, default_value = "0/1", value_parser = parse_shard)]
    shard: (u32, u32),
    /// Folder of reference templates <category>_fps_<points>_normalized.obj
    /// (e.g. bottle_fps_36_normalized.obj, as in SAR-Net's
    /// data/NOCS/template_FPS); read, checked and copied into the dataset.
    /// Default: farthest-point sampling of the first train model of each
    /// category.
    #[arg(long)]
    templates: Option<PathBuf>,
    /// Points per template: 16, 36 or 128.
    #[arg(long, default_value_t = 36)]
    template_points: usize,
    /// Also write NOCS CAMERA-style images/<file>/<frame>_color.png (a lit,
    /// shaded render with lights and colours drawn per image), _depth.png,
    /// _mask.png, _coord.png and _meta.txt.
    #[arg(long)]
    keep_images: bool,
    /// Also store the 3D-GCN segmenter's training fields per instance:
    /// `seg_points` [Q, 3] (the points of a simulated detector mask, normalised
    /// by their own centroid and max radius), `seg_labels` [Q] (1 = the
    /// instance's own pixel), `seg_centroid`, `seg_radius`; Q and the detector
    /// errors are in the config's `detector_mask` section.
    #[arg(long)]
    segmentation: bool,
    /// Depth-sensor model: none (clean float depth), kinect or realsense
    /// (axial noise, stereo shadows, edge dropout and mixed pixels, missing
    /// pixels, 1 mm steps; see the config).
    #[arg(long, default_value = "none")]
    noise: NoiseKind,
    /// Dataset config file (JSON; `sarnet dataset config` prints the
    /// built-in one). Default: the built-in config.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Images per shard file (default 4096 / max objects per image, so no
    /// file holds more than 4096 samples). Part of what a build is.
    #[arg(long)]
    images_per_file: Option<u64>,
    /// Folder of model-id lists for shapenet/nocs/dir sources; a category
    /// without a list uses every model found.
    #[arg(long, default_value = "shapenet_lists")]
    lists: PathBuf,
    /// Up axis of the source's mesh files: y (ShapeNet, NOCS) or z.
    #[arg(long, default_value = "y")]
    up_axis: UpAxis,
    /// Draw no progress bars (they go to stderr, and only when it is a terminal).
    #[arg(long)]
    quiet: bool,
    /// Override the config's `simplify` settings (recorded in the manifest's config
    /// when they differ from the built-in ones).
    #[command(flatten)]
    simplify: super::SimplifyArgs,
}

#[derive(Args)]
pub struct MergeArgs {
    /// The dataset folder to complete (created if needed).
    #[arg(long)]
    out: PathBuf,
    /// Folders of `--shard` builds to copy in (none: OUT holds them all).
    inputs: Vec<PathBuf>,
}

#[derive(Args)]
pub struct CheckArgs {
    /// Dataset folder (with manifest.json).
    dir: PathBuf,
}

#[derive(Args)]
pub struct PreviewArgs {
    /// Dataset folder (with manifest.json).
    dir: PathBuf,
    /// Sample index, counted across the shards in order.
    #[arg(long)]
    index: u64,
    /// PNG to write (two 480x480 orthographic panels).
    #[arg(long)]
    out: PathBuf,
    /// Also write the points and box edges as an ASCII PLY for a viewer.
    #[arg(long)]
    ply: Option<PathBuf>,
}

/// `N` or `MIN..MAX`.
fn parse_range(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("'{s}': expected N or MIN..MAX (e.g. 1..5)");
    let (lo, hi) = match s.split_once("..") {
        Some((a, b)) => {
            (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?)
        }
        None => {
            let n = s.trim().parse().map_err(|_| bad())?;
            (n, n)
        }
    };
    if lo == 0 || lo > hi {
        return Err(format!("'{s}': need 1 <= MIN <= MAX"));
    }
    Ok((lo, hi))
}

/// `I/N` with I < N.
fn parse_shard(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("'{s}': expected I/N with 0 <= I < N (e.g. 0/8)");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (u32, u32) =
        (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

pub fn run(c: DatasetCommand) -> anyhow::Result<()> {
    match c {
        DatasetCommand::Build(a) => build(a),
        DatasetCommand::Merge(a) => {
            let m = dataset::merge(&a.out, &a.inputs)?;
            println!(
                "{}",
                serde_json::json!({"out": a.out, "shards": m.shards.len(), "samples": m.samples, "manifest": a.out.join("manifest.json")})
            );
            Ok(())
        }
        DatasetCommand::Check(a) => {
            let r = dataset::check(&a.dir)?;
            for p in &r.problems {
                eprintln!("{p}");
            }
            println!(
                "{}",
                serde_json::json!({"dir": a.dir, "shards": r.shards, "samples": r.samples, "problems": r.problems.len()})
            );
            if !r.problems.is_empty() {
                bail!("{}: {} problems found", a.dir.display(), r.problems.len());
            }
            Ok(())
        }
        DatasetCommand::Preview(a) => {
            let s = load_sample(&a.dir, a.index)?;
            let layers = Layers::new(&s);
            write_preview_png(&layers, &a.out)?;
            if let Some(ply) = &a.ply {
                write_ply(&layers, ply)?;
            }
            println!(
                "{}",
                serde_json::json!({
                    "out": a.out, "ply": a.ply, "shard": s.shard, "sample_in_shard": s.index_in_shard,
                    "category": s.model.category, "model_id": s.model.model_id, "mesh": s.model.mesh,
                    "image_index": s.sample.image_index, "instance_id": s.sample.instance_id,
                    "num_valid": s.sample.num_valid, "handle_visible": s.sample.handle_visible,
                })
            );
            Ok(())
        }
        DatasetCommand::Config => {
            print!("{DEFAULT_CONFIG_JSON}");
            Ok(())
        }
        DatasetCommand::Export(a) => {
            let opts = ExportOptions {
                data: a.data,
                format: a.format,
                out: a.out,
                shard: a.shard,
                progress: !a.quiet,
            };
            let summary = export(&opts)?;
            println!("{}", serde_json::to_string(&summary)?);
            Ok(())
        }
    }
}

fn build(a: BuildArgs) -> anyhow::Result<()> {
    let mut config = match &a.config {
        Some(p) => DatasetConfig::read(p)?,
        None => DatasetConfig::builtin(),
    };
    config.simplify = a.simplify.apply(config.simplify)?;
    let abort_after_files = match std::env::var(ABORT_HOOK) {
        Ok(v) => Some(
            v.parse::<usize>()
                .with_context(|| format!("{ABORT_HOOK}={v}: expected a number of shard files"))?,
        ),
        Err(_) => None,
    };
    let args: Vec<String> = std::env::args().collect();
    let opts = BuildOptions {
        objects_per_image: a.objects_per_image,
        shard: a.shard,
        templates: a.templates,
        template_points: a.template_points,
        keep_images: a.keep_images,
        segmentation: a.segmentation,
        noise: a.noise,
        config,
        images_per_file: a.images_per_file,
        lists: a.lists,
        up_axis: a.up_axis,
        command_line: recorded_command_line(&args),
        progress: !a.quiet,
        abort_after_files,
        ..BuildOptions::new(a.source, a.split, a.out, a.images, a.seed)
    };
    let s = dataset::build(&opts)?;
    let note = match &s.manifest {
        Some(_) => "complete: manifest.json written".to_string(),
        None => format!(
            "shard {}/{} done; run `sarnet dataset merge --out {}` once every shard has run",
            opts.shard.0,
            opts.shard.1,
            opts.out.display()
        ),
    };
    let mut summary = serde_json::to_value(&s)?;
    summary["note"] = note.into();
    if let Some(m) = &s.manifest {
        summary["dataset_samples"] = m.samples.into();
    }
    println!("{summary}");
    Ok(())
}

#[derive(Args)]
pub struct DatasetBenchArgs {
    /// Images to build (procedural train split, seed 0).
    #[arg(long, default_value_t = 1000)]
    images: u64,
    /// Objects per image: N or MIN..MAX.
    #[arg(long, default_value = "1..5", value_parser = parse_range)]
    objects_per_image: (u32, u32),
    /// Depth-sensor model: none, kinect or realsense.
    #[arg(long, default_value = "none")]
    noise: NoiseKind,
    /// Also write the segmenter's fields (simulated detector masks), as `dataset build
    /// --segmentation`.
    #[arg(long)]
    segmentation: bool,
    /// Keep the dataset in this folder (default: a temporary folder, removed).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `sarnet bench dataset`: prints the figures as JSON.
pub fn bench(a: DatasetBenchArgs) -> anyhow::Result<()> {
    let mut opts =
        BuildOptions::new(SourceSpec::Procedural, Split::Train, PathBuf::new(), a.images, 0);
    opts.objects_per_image = a.objects_per_image;
    opts.command_line = vec!["sarnet".into(), "bench".into(), "dataset".into()];
    let plain = opts.clone();
    opts.noise = a.noise;
    opts.segmentation = a.segmentation;
    let r = sarnet_renderer::dataset::bench::bench_dataset_vs_plain(opts, plain, a.out)?;
    super::print_json(&r)
}
