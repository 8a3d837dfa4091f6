//! `sarnet crosscheck` (render scenes with sarnet and Blender Cycles and
//! compare) and `sarnet compare-depth` (the comparison alone).

use anyhow::{bail, Context};
use clap::Args;
use sarnet_renderer::crosscheck::{self, report, Blender, CrosscheckOptions, DepthMap, Thresholds};
use std::path::{Path, PathBuf};

/// Pass limits and the difference image, shared by both commands.
#[derive(Args, Clone)]
pub struct LimitArgs {
    /// Smallest acceptable mask IoU: pixels where both show the same object
    /// over pixels where either shows one (without masks: of the
    /// valid-depth sets).
    #[arg(long, default_value_t = 0.995)]
    min_iou: f64,
    /// Largest acceptable median |Δdepth| in mm over pixels inside both
    /// masks after a one-pixel (3x3) erosion of each.
    #[arg(long, default_value_t = 0.05)]
    max_median_mm: f64,
    /// Largest acceptable 99th percentile of |Δdepth| in mm over the same pixels.
    #[arg(long, default_value_t = 1.0)]
    max_p99_mm: f64,
    /// |Δdepth| in mm at which diff.png saturates to full red (B deeper)
    /// or blue (B nearer).
    #[arg(long, default_value_t = 1.0)]
    diff_scale_mm: f32,
}

impl LimitArgs {
    fn thresholds(&self) -> Thresholds {
        Thresholds {
            min_iou: self.min_iou,
            max_median_mm: self.max_median_mm,
            max_p99_mm: self.max_p99_mm,
        }
    }
}

#[derive(Args)]
pub struct CrosscheckArgs {
    /// Scene JSON file (the schema of `sarnet render`; procedural meshes are
    /// written as OBJ for Blender). Repeat for several scenes: all are
    /// rendered in one Blender process.
    #[arg(long = "scene", required = true, value_name = "SCENE")]
    scenes: Vec<PathBuf>,
    /// Output directory (created). One scene: OUT/report.json, OUT/diff.png,
    /// OUT/sarnet/, OUT/blender/ (depth.exr, mask.png). Several: the same in
    /// OUT/<scene stem>/. Always OUT/summary.json and OUT/blender.log.
    #[arg(long)]
    out: PathBuf,
    /// Python with Blender's bpy module. Default: $SARNET_BLENDER_PYTHON,
    /// else .venv/bin/python of the sarnet checkout (found from this
    /// executable's location, else the source tree it was built from);
    /// scripts/setup_blender.sh installs it.
    #[arg(long, value_name = "PYTHON")]
    blender_python: Option<PathBuf>,
    /// Cycles render threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    blender_threads: usize,
    #[command(flatten)]
    limits: LimitArgs,
}

#[derive(Args)]
pub struct CompareDepthArgs {
    /// Depth EXR of A (channel Z of any part, metres; 0 or non-finite = no hit).
    a: PathBuf,
    /// Depth EXR of B; differences are reported as B − A.
    b: PathBuf,
    /// Instance mask PNG of A (uint8, object k = k + 1, 255 background).
    /// With masks, IoU is per object and erosion respects object boundaries.
    #[arg(long, requires = "mask_b")]
    mask_a: Option<PathBuf>,
    /// Instance mask PNG of B.
    #[arg(long, requires = "mask_a")]
    mask_b: Option<PathBuf>,
    /// Write report.json and diff.png into this directory (created); the
    /// report is printed either way.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    limits: LimitArgs,
}

/// Prints one line per scene and fails when a scene misses a threshold.
pub fn run_crosscheck(a: CrosscheckArgs) -> anyhow::Result<()> {
    let blender = Blender::locate(a.blender_python.as_deref())?;
    let opts = CrosscheckOptions {
        thresholds: a.limits.thresholds(),
        diff_scale_mm: a.limits.diff_scale_mm,
        blender_threads: a.blender_threads,
    };
    let (summary, _) = crosscheck::crosscheck(&a.scenes, &a.out, &blender, &opts)?;
    for row in &summary.scenes {
        let s = row.abs_diff_mm;
        eprintln!(
            "{} {}: IoU {:.5}, |Δ| median {} mm, p99 {} mm, max {} mm{}",
            if row.pass { "ok  " } else { "FAIL" },
            row.scene.display(),
            row.mask_iou,
            s.map_or("-".into(), |s| format!("{:.4}", s.median)),
            s.map_or("-".into(), |s| format!("{:.4}", s.p99)),
            s.map_or("-".into(), |s| format!("{:.3}", s.max)),
            if row.failures.is_empty() {
                String::new()
            } else {
                format!(" ({})", row.failures.join("; "))
            }
        );
    }
    super::print_json(&summary)?;
    if summary.failed > 0 {
        bail!(
            "{} of {} scenes failed the cross-check (see {})",
            summary.failed,
            summary.scenes.len(),
            a.out.join("summary.json").display()
        );
    }
    Ok(())
}

/// Prints the report; fails when a threshold is missed.
pub fn run_compare_depth(a: CompareDepthArgs) -> anyhow::Result<()> {
    let da = DepthMap::read(&a.a, a.mask_a.as_deref())?;
    let db = DepthMap::read(&a.b, a.mask_b.as_deref())?;
    let c = crosscheck::compare(&da, &db, a.limits.thresholds())
        .map_err(|e| anyhow::anyhow!("{} vs {}: {e}", a.a.display(), a.b.display()))?;
    let inputs: Vec<PathBuf> = [Some(&a.a), a.mask_a.as_ref(), Some(&a.b), a.mask_b.as_ref()]
        .into_iter()
        .flatten()
        .cloned()
        .collect();
    let name = |p: &Path| p.display().to_string();
    let json = match &a.out {
        Some(dir) => {
            let file =
                report::write(dir, &name(&a.a), &name(&a.b), inputs, &c, a.limits.diff_scale_mm)
                    .with_context(|| format!("writing the report into {}", dir.display()))?;
            serde_json::to_string_pretty(&file)?
        }
        None => serde_json::to_string_pretty(&c.report)?,
    };
    println!("{json}");
    if !c.report.pass {
        bail!("the depth maps differ beyond the limits: {}", c.report.failures.join("; "));
    }
    Ok(())
}

/// `sarnet bench render --vs-blender`: the scenes of `groups` with both renderers, in a
/// temporary directory that is removed afterwards (kept on failure). Groups that need the
/// fixture meshes are left out (and named on stderr) when `groups` was not given and the
/// fixture folder is missing.
pub fn bench_vs_blender(groups: &[crosscheck::bench::Group]) -> anyhow::Result<()> {
    use crosscheck::bench::Group;
    use sarnet_renderer::bench_meshes::FIXTURE_DIR;
    let blender = Blender::locate(None)?;
    let fixtures = Path::new(FIXTURE_DIR);
    let groups: Vec<Group> = if groups.is_empty() {
        let have = fixtures.is_dir();
        if !have {
            eprintln!(
                "{FIXTURE_DIR} not found: only the procedural group is run (file_meshes and heavy \
                 need the fixture meshes)"
            );
        }
        Group::ALL.into_iter().filter(|g| have || !g.needs_fixtures()).collect()
    } else {
        if let Some(g) = groups.iter().find(|g| g.needs_fixtures() && !fixtures.is_dir()) {
            bail!("group {g} needs the fixture meshes in {FIXTURE_DIR} (run from the checkout)");
        }
        groups.to_vec()
    };
    let work = std::env::temp_dir().join(format!("sarnet-bench-vs-blender-{}", std::process::id()));
    std::fs::create_dir_all(&work).with_context(|| format!("creating {}", work.display()))?;
    let result = crosscheck::bench::bench_vs_blender(&groups, 10, &blender, fixtures, &work)
        .with_context(|| format!("benchmark files kept in {}", work.display()))?;
    super::print_json(&result)?;
    std::fs::remove_dir_all(&work).with_context(|| format!("removing {}", work.display()))?;
    Ok(())
}
