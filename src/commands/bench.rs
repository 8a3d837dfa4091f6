//! `sarnet bench …`: benchmark commands printing one JSON object.

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Renderer throughput: 640x480 depth+mask of a procedural mug (~20k
    /// triangles) and of a 4-object scene on a support plane; images per
    /// second, ms per image split into draw and read-back, peak memory; also the fixture
    /// meshes and heavy meshes. `--vs-blender`: against Blender Cycles per case group.
    Render(RenderBenchArgs),
    /// Dataset build throughput end to end (procedural meshes, rendering,
    /// extraction, writing): instances per second and peak memory.
    Dataset(super::dataset::DatasetBenchArgs),
    /// Training throughput of SAR-Net (forward + backward + Adam step at
    /// the given batch and points) and single-instance inference time;
    /// `--vs-torch` also runs the PyTorch version of the network
    /// (scripts/bench_torch_reference.py) and prints the ratios.
    Train(TrainBenchArgs),
    /// Inference pipeline per instance on a synthetic frame (a sphere on a table, a loose
    /// mask): milliseconds of backproject, segmenter (with the gap cut), outlier_filter,
    /// sarnet, pose and total (medians), at --points back-projected points; `--vs-torch` also
    /// times the two networks in PyTorch on the same inputs and prints the ratios.
    Predict(PredictBenchArgs),
}

#[derive(Args)]
pub struct PredictBenchArgs {
    /// Points back-projected from the mask (the segmenter's input; the reference uses 2048).
    #[arg(long, default_value_t = 2048)]
    points: usize,
    /// Timed runs (after one warm-up run); the medians are printed.
    #[arg(long, default_value_t = 10)]
    runs: usize,
    /// Compute backend (cpu, or wgpu / cuda where built in).
    #[arg(long, default_value = "cpu")]
    backend: sarnet_trainer::model::Backend,
    /// Then run the 3D-GCN and SAR-Net in PyTorch (scripts/bench_torch_predict.py, written
    /// from the spec; its --check-fixture shows it computes the reference segmenter) on the
    /// last run's inputs, as many runs, CPU only, and print {"sarnet", "torch", "ratio"}:
    /// torch ms over ours per network, on equal arithmetic (`segmenter`, `sarnet`: the
    /// heads' first layers split as sarnet computes them) and against the reference's own
    /// formulation (`*_reference_formulation`); above 1 means sarnet is faster.
    #[arg(long)]
    vs_torch: bool,
    /// Python with torch for --vs-torch [default: ~/.cache/sarnet-torch-venv/bin/python].
    #[arg(long, requires = "vs_torch")]
    torch_python: Option<PathBuf>,
    #[command(flatten)]
    torch_malloc: TorchMallocArgs,
}

/// The PyTorch run's allocator, for both `--vs-torch` benchmarks.
#[derive(Args)]
pub struct TorchMallocArgs {
    /// With --vs-torch: run PyTorch with glibc's default malloc settings. By default the
    /// script gets the settings sarnet gives itself for the command (the mmap and trim
    /// thresholds and, when it trains, one arena; as `MALLOC_*` variables), so that both run
    /// on the same allocator: with glibc's defaults PyTorch's CPU training spends most of its
    /// time in page faults.
    #[arg(long, requires = "vs_torch")]
    torch_default_malloc: bool,
}

/// The PyTorch script of `bench predict --vs-torch`, relative to the repository root.
const TORCH_PREDICT_SCRIPT: &str = "scripts/bench_torch_predict.py";

fn predict(a: PredictBenchArgs) -> anyhow::Result<()> {
    if a.vs_torch && a.backend != sarnet_trainer::model::Backend::Cpu {
        bail!("--vs-torch compares CPU timings; leave --backend at cpu");
    }
    let python = if a.vs_torch { Some(torch_python(a.torch_python)?) } else { None };
    let report = sarnet_trainer::eval::bench::bench_predict(a.points, a.runs, a.backend)?;
    let Some(python) = python else {
        super::print_json(&report)?;
        return Ok(());
    };
    let inputs = std::env::temp_dir()
        .join(format!("sarnet-bench-predict-{}.safetensors", std::process::id()));
    let bytes =
        sarnet_trainer::model::storage::safetensors_bytes(&report.network_inputs, "{}", &inputs)?;
    std::fs::write(&inputs, bytes).with_context(|| format!("writing {}", inputs.display()))?;
    let args =
        ["--inputs".into(), inputs.display().to_string(), "--runs".into(), a.runs.to_string()];
    let env = torch_env(a.torch_malloc.torch_default_malloc, false);
    let torch = run_script(&python, TORCH_PREDICT_SCRIPT, &args, &env);
    let _ = std::fs::remove_file(&inputs);
    let torch = torch?;
    let ours = &report.ms_per_instance;
    let ratio =
        |key: &str, stage: &str| -> Option<f64> { Some(torch[key].as_f64()? / ours[stage]) };
    let json = serde_json::json!({
        "sarnet": report,
        "torch": torch,
        "torch_malloc": env_json(&env),
        "ratio": {
            "segmenter": ratio("segmenter_ms_split", "segmenter"),
            "segmenter_reference_formulation": ratio("segmenter_ms", "segmenter"),
            "sarnet": ratio("sarnet_ms_split", "sarnet"),
            "sarnet_reference_formulation": ratio("sarnet_ms", "sarnet"),
        },
    });
    super::print_json(&json)
}

#[derive(Args)]
pub struct TrainBenchArgs {
    #[command(flatten)]
    compute: super::devices::DeviceArgs,
    /// Samples per training step.
    #[arg(long, default_value_t = 32)]
    batch: usize,
    /// Points per sample.
    #[arg(long, default_value_t = 1024)]
    points: usize,
    /// Timed training steps (after one warm-up step).
    #[arg(long, default_value_t = 3)]
    steps: usize,
    /// Timed single-instance inference runs (after two warm-up runs).
    #[arg(long, default_value_t = 10)]
    infer_runs: usize,
    /// Then run scripts/bench_torch_reference.py (PyTorch, written from the
    /// spec) with the same batch, points, steps and runs on this machine
    /// (device cpu, or cuda for a GPU backend) and print
    /// {"sarnet": .., "torch": .., "ratio": ..}; a ratio above 1 means
    /// sarnet is faster (train: ours/torch samples/s, infer: torch/ours ms).
    #[arg(long)]
    vs_torch: bool,
    /// Python with torch for --vs-torch [default: ~/.cache/sarnet-torch-venv/bin/python,
    /// the venv the script's docstring says how to create].
    #[arg(long, requires = "vs_torch")]
    torch_python: Option<PathBuf>,
    /// With --vs-torch: let the PyTorch network compute each head's first layer
    /// as sarnet does (global features multiplied once per sample, not per
    /// point), to compare the frameworks on the same arithmetic.
    #[arg(long, requires = "vs_torch")]
    torch_split_heads: bool,
    #[command(flatten)]
    torch_malloc: TorchMallocArgs,
}

/// The PyTorch benchmark script, relative to the repository root.
const TORCH_SCRIPT: &str = "scripts/bench_torch_reference.py";
/// Its venv's Python, relative to the home folder.
const TORCH_VENV_PYTHON: &str = ".cache/sarnet-torch-venv/bin/python";

/// The script `script` (relative to a checkout's root) of the checkout that holds it: the
/// first of the executable's ancestors (target/…/sarnet), the current folder's, and the
/// folder this crate was built from.
fn find_script(script: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().ok();
    let cwd = std::env::current_dir().ok();
    let built = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut roots = exe.iter().flat_map(|e| e.ancestors().skip(1));
    let mut here = cwd.iter().flat_map(|c| c.ancestors());
    let found = roots
        .find(|d| d.join(script).is_file())
        .or_else(|| here.find(|d| d.join(script).is_file()))
        .map(Path::to_path_buf)
        .or_else(|| built.join(script).is_file().then(|| built.clone()));
    match found {
        Some(root) => Ok(root.join(script)),
        None => bail!(
            "{script} not found above the executable ({}), above the current folder ({}) or in \
             the checkout sarnet was built from ({}): run sarnet from inside a sarnet checkout",
            exe.as_deref().unwrap_or(Path::new("?")).display(),
            cwd.as_deref().unwrap_or(Path::new("?")).display(),
            built.display()
        ),
    }
}

fn torch_python(given: Option<PathBuf>) -> anyhow::Result<PathBuf> {
    if let Some(python) = given {
        if !python.is_file() {
            bail!("--torch-python {}: no such file", python.display());
        }
        return Ok(python);
    }
    let home = std::env::var_os("HOME").filter(|h| !h.is_empty()).map(PathBuf::from);
    let python = home
        .map(|h| h.join(TORCH_VENV_PYTHON))
        .unwrap_or_else(|| PathBuf::from("~").join(TORCH_VENV_PYTHON));
    if !python.is_file() {
        bail!(
            "the PyTorch venv for --vs-torch is missing ({} not found). Create it with\n  \
             python3 -m venv ~/.cache/sarnet-torch-venv\n  \
             ~/.cache/sarnet-torch-venv/bin/pip install torch==2.15.0 numpy safetensors\n\
             (see {TORCH_SCRIPT}), or pass --torch-python PATH",
            python.display()
        );
    }
    Ok(python)
}

/// Runs the PyTorch training benchmark and returns the JSON object it prints last.
fn run_torch(
    python: &Path,
    opts: &sarnet_trainer::train::BenchOptions,
    split_heads: bool,
    env: &[(&str, String)],
) -> anyhow::Result<serde_json::Value> {
    let device = if opts.backend == sarnet_trainer::model::Backend::Cpu { "cpu" } else { "cuda" };
    let mut args: Vec<String> = [
        ("--device", device.to_string()),
        ("--batch", opts.batch.to_string()),
        ("--points", opts.points.to_string()),
        ("--warmup", opts.warmup.to_string()),
        ("--steps", opts.steps.to_string()),
        ("--infer-runs", opts.infer_runs.to_string()),
    ]
    .into_iter()
    .flat_map(|(k, v)| [k.to_string(), v])
    .collect();
    if split_heads {
        args.push("--split-heads".into());
    }
    run_script(python, TORCH_SCRIPT, &args, env)
}

/// The malloc environment of the PyTorch run: sarnet's own settings for the command (see
/// `train/memory.rs`), or none with `default_malloc`.
fn torch_env(default_malloc: bool, one_arena: bool) -> Vec<(&'static str, String)> {
    if default_malloc {
        Vec::new()
    } else {
        sarnet_trainer::train::malloc_env(one_arena)
    }
}

/// How the report names the PyTorch run's malloc settings.
fn env_json(env: &[(&str, String)]) -> serde_json::Value {
    if env.is_empty() {
        return "as the environment sets it (glibc's defaults unless MALLOC_* is set)".into();
    }
    env.iter().map(|(k, v)| (k.to_string(), serde_json::Value::from(v.as_str()))).collect()
}

/// Runs a Python benchmark script of the repository with `args` and returns the JSON object
/// it prints last.
fn run_script(
    python: &Path,
    script: &str,
    args: &[String],
    env: &[(&str, String)],
) -> anyhow::Result<serde_json::Value> {
    let script = find_script(script)?;
    let mut cmd = Command::new(python);
    cmd.arg(&script).args(args).stdin(Stdio::null()).stderr(Stdio::inherit());
    cmd.envs(env.iter().map(|(k, v)| (k, v)));
    let out = cmd.output().with_context(|| format!("cannot run {}", python.display()))?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        bail!("{} {} failed ({}): {stdout}", python.display(), script.display(), out.status);
    }
    let line = stdout.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("");
    serde_json::from_str(line)
        .with_context(|| format!("{} printed no JSON object: {stdout}", script.display()))
}

#[derive(Args)]
pub struct RenderBenchArgs {
    /// Images rendered per case (after a warm-up). The cases: a single mug, four objects on
    /// a plane, the same four with the colour image (`color_ratio`: its images per second
    /// over the depth-only case's, same run), and the mesh files.
    #[arg(long, default_value_t = 512)]
    frames: usize,
    /// Instead: render the same scenes with sarnet and with Blender Cycles (one sample, the
    /// cross-check's settings) and print, per case group, images per second of each and
    /// the ratio, with the smallest mask IoU of the two renders (the check that both drew
    /// the same scene). Groups: `procedural` (20 scenes of procedural objects, the
    /// original figure, also printed at the top level), `file_meshes` (12 scenes of the
    /// fixture meshes as a build loads them) and `heavy` (8 scenes of the fixtures
    /// Loop-subdivided to 110k-262k triangles and written as OBJ: sarnet loads them
    /// simplified within the default bound, as a user gets them; Blender gets every
    /// face). Scenes have one to three objects on a support plane, seeded. On a software
    /// adapter (lavapipe) sarnet's frames are split between one renderer per core, two at
    /// most, each on its own thread (`sarnet_renderers`; the one-renderer rate is printed
    /// too as `sarnet_images_per_second_one_renderer`). Needs the
    /// Blender Python (see `sarnet crosscheck --help`; $SARNET_BLENDER_PYTHON or
    /// .venv/bin/python) and, for the mesh groups, ../shared/fixtures/meshes.
    #[arg(long)]
    vs_blender: bool,
    /// With --vs-blender: the groups to run, comma-separated or repeated (procedural,
    /// file_meshes, heavy) [default: all; only procedural without the fixture folder].
    #[arg(long, value_delimiter = ',', requires = "vs_blender")]
    groups: Vec<sarnet_renderer::crosscheck::bench::Group>,
    /// Mesh files (OBJ, glTF, GLB) to add as cases, each drawn two-sided and, when it is
    /// closed and outward facing, with back faces culled (`culling_speedup` gives the
    /// ratio); repeatable. Default: the fixture meshes in ../shared/fixtures/meshes when
    /// that folder exists. From that folder also three heavy meshes (the YCB mug, water
    /// bottle and ShapeNet bowl Loop-subdivided to 262k, 110k and 227k triangles), each
    /// with every face (`heavy_*_full`) and simplified at load as a build does
    /// (`heavy_*_simplified`), a quarter of --frames each; `groups` gives each group's
    /// images per second (geometric mean).
    #[arg(long = "mesh")]
    meshes: Vec<std::path::PathBuf>,
}

pub fn run(c: BenchCommand) -> anyhow::Result<()> {
    match c {
        BenchCommand::Render(a) if a.vs_blender => super::crosscheck::bench_vs_blender(&a.groups),
        BenchCommand::Render(a) => {
            let meshes = if a.meshes.is_empty() { fixture_meshes() } else { a.meshes };
            let heavy = heavy_meshes();
            let result = sarnet_renderer::bench::bench_render(a.frames, &meshes, &heavy)?;
            super::print_json(&result)
        }
        BenchCommand::Dataset(a) => super::dataset::bench(a),
        BenchCommand::Predict(a) => predict(a),
        BenchCommand::Train(a) => {
            let opts = sarnet_trainer::train::BenchOptions {
                backend: a.compute.backend,
                devices: a.compute.devices.unwrap_or_default(),
                micro_batch: a.compute.micro_batch,
                batch: a.batch,
                points: a.points,
                steps: a.steps,
                infer_runs: a.infer_runs,
                ..Default::default()
            };
            // Before our run, so a missing venv fails at once.
            let python = if a.vs_torch { Some(torch_python(a.torch_python)?) } else { None };
            let report = sarnet_trainer::train::bench_train(&opts)?;
            let json = match python {
                Some(python) => {
                    let env = torch_env(a.torch_malloc.torch_default_malloc, true);
                    let torch = run_torch(&python, &opts, a.torch_split_heads, &env)?;
                    let mut json = serde_json::to_value(sarnet_trainer::train::torch_comparison(
                        &report, torch,
                    )?)?;
                    json["torch_malloc"] = env_json(&env);
                    serde_json::to_string_pretty(&json)?
                }
                None => serde_json::to_string_pretty(&report)?,
            };
            println!("{json}");
            Ok(())
        }
    }
}

/// The OBJ/glTF/GLB files under ../shared/fixtures/meshes (sorted), if that folder exists.
fn fixture_meshes() -> Vec<std::path::PathBuf> {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p
                .extension()
                .is_some_and(|x| ["obj", "gltf", "glb"].contains(&&*x.to_string_lossy()))
            {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(std::path::Path::new(sarnet_renderer::bench_meshes::FIXTURE_DIR), &mut out);
    out.sort();
    out
}

/// The heavy benchmark meshes' sources (`bench_meshes::HEAVY_FIXTURES`), where the
/// fixture folder exists.
fn heavy_meshes() -> Vec<sarnet_renderer::bench::HeavySource> {
    use sarnet_renderer::bench_meshes::{FIXTURE_DIR, FIXTURE_MESHES, HEAVY_FIXTURES};
    HEAVY_FIXTURES
        .iter()
        .map(|&i| FIXTURE_MESHES[i])
        .map(|(rel, c, up)| (std::path::Path::new(FIXTURE_DIR).join(rel), c, up))
        .filter(|(p, _, _)| p.is_file())
        .collect()
}
