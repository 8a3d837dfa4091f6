//! `sarnet dataset build`: scenes rendered on one GPU context, instances
//! extracted in parallel on rayon, samples written shard file by shard
//! file.
//!
//! The shard unit makes sharding, resuming and merging exact: file k
//! covers images [k·M, (k+1)·M) with M = `images_per_file` (default
//! ⌊4096 / max objects per image⌋, so no file exceeds 4096 samples), and
//! every draw of an image comes from streams of (seed, image index). A
//! `--shard I/N` run builds the files k ≡ I (mod N). A file is written to
//! a temporary name and renamed, sidecar first, so a file that exists is
//! complete; a rerun of the same command skips those and rebuilds the
//! rest, giving the bytes of an uninterrupted build. Images are rendered
//! per file in the same tile order every time, so even the rasterizer sees
//! the same work.
//!
//! The parts: `options` (what a build takes), `plan` (catalogue, shard unit,
//! templates, build.json), `models` (meshes on the GPU), `pipeline` (the
//! files of a run: render, extract in parallel, fold in image order, write,
//! the next file rendered while the last one's shard is written),
//! `accumulate`, `progress`, `stale` (temporary files of killed runs).

mod accumulate;
mod models;
mod options;
mod pipeline;
pub(crate) mod plan;
pub(crate) mod progress;
mod stale;

pub use options::BuildOptions;

use super::error::write_error;
use super::format::manifest::{claim_build_dir, finalize, Manifest};
use super::format::sample::{empty_skip_counts, SkipCounts};
use super::format::shard::{recorded_checksum, verify_finished_shard};
use super::format::{shard_file_name, TEMPLATE_DIR};
use super::DatasetError;
use crate::atomic_file::write_bytes_atomic;
use crate::gpu::DepthRenderer;
use crate::output_lock::lock_output_dir;
use crate::scene::plane_mesh;
use accumulate::FileOutcome;
use models::load_models;
use pipeline::{build_files, FileScene, Progress};
use plan::Plan;
use progress::progress_bar;
use rayon::prelude::*;
use stale::remove_stale_temp_files;
use std::path::PathBuf;
use std::sync::atomic::AtomicU64;
use std::time::Instant;

/// What a build run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BuildSummary {
    pub out: PathBuf,
    pub files_total: usize,
    /// Files of this run's share that were already complete.
    pub files_present: usize,
    pub files_built: usize,
    pub images_rendered: u64,
    pub samples_written: u64,
    pub skipped: SkipCounts,
    /// Catalogue, templates, mesh loading and GPU start-up.
    pub setup_seconds: f64,
    /// Everything, setup included.
    pub total_seconds: f64,
    pub adapter: Option<String>,
    /// Written when the whole build is present (unsharded runs).
    #[serde(skip)]
    pub manifest: Option<Manifest>,
}

/// Runs a build (or the share `--shard` names) and, for an unsharded
/// build, writes the manifest.
pub fn build(opts: &BuildOptions) -> Result<BuildSummary, DatasetError> {
    let start = Instant::now();
    let plan = Plan::new(opts)?;
    // One lock per shard task: the N tasks of a `--shard I/N` build write
    // side by side; a second copy of one task stops here, naming the first.
    let (index, count) = opts.shard;
    let _lock = lock_output_dir(
        &opts.out,
        Some(&format!("shard-{index}-of-{count}")),
        &format!("dataset build --shard {index}/{count} --out {}", opts.out.display()),
    )?;
    let (params, template_files) = plan.params(opts);
    let build_id = claim_build_dir(&opts.out, &params)?.build_id();
    for (name, text) in &template_files {
        let path = opts.out.join(TEMPLATE_DIR).join(name);
        std::fs::create_dir_all(path.parent().unwrap_or(&opts.out))
            .map_err(|e| DatasetError::io(&opts.out, e))?;
        if std::fs::read(&path).ok().as_deref() != Some(text.as_slice()) {
            write_bytes_atomic(&path, text).map_err(|e| write_error(&path, e))?;
        }
    }
    let mine: Vec<usize> =
        (0..plan.files).filter(|k| k % count as usize == index as usize).collect();
    let pending = unfinished_files(&opts.out, &mine, &build_id);
    let mut summary = BuildSummary {
        out: opts.out.clone(),
        files_total: plan.files,
        files_present: mine.len() - pending.len(),
        files_built: 0,
        images_rendered: 0,
        samples_written: 0,
        skipped: empty_skip_counts(),
        setup_seconds: 0.0,
        total_seconds: 0.0,
        adapter: None,
        manifest: None,
    };
    if !pending.is_empty() {
        for &k in &pending {
            remove_stale_temp_files(&opts.out, k)?;
        }
        let mut renderer = DepthRenderer::new()?;
        summary.adapter = Some(renderer.context().describe());
        let models = load_models(&plan, opts, &pending, &mut renderer)?;
        let table =
            renderer.upload(&plane_mesh([0.0; 3], [0.0, 1.0, 0.0], opts.config.scene.table_size_m));
        summary.setup_seconds = start.elapsed().as_secs_f64();
        let total_images: u64 = pending.iter().map(|&k| plan.images_of(k).count() as u64).sum();
        let bar = progress_bar(opts.progress, total_images, "images");
        let progress =
            Progress { bar: &bar, samples: AtomicU64::new(0), run_start: Instant::now() };
        let scene =
            FileScene { plan: &plan, opts, models: &models, table: &table, build_id: &build_id };
        let mut files_written = 0;
        let written = |_: &FileOutcome| {
            files_written += 1;
            if opts.abort_after_files == Some(files_written) {
                bar.abandon();
                eprintln!(
                    "SARNET_TEST_ABORT_AFTER_SHARDS: aborting after {files_written} shard files"
                );
                std::process::abort();
            }
        };
        for out in build_files(&scene, &pending, &mut renderer, &progress, written)? {
            summary.files_built += 1;
            summary.images_rendered += out.images;
            summary.samples_written += out.samples;
            for (r, n) in out.skipped {
                *summary.skipped.entry(r).or_default() += n;
            }
        }
        bar.finish_and_clear();
    }
    if count == 1 {
        summary.manifest = Some(finalize(&opts.out)?);
    }
    summary.total_seconds = start.elapsed().as_secs_f64();
    Ok(summary)
}

/// The files of `mine` still to build. A finished file (its checksum record
/// written) is re-verified: its bytes against the SHA-256 recorded when it
/// was written and its build id against this build; one that fails is
/// built again, and said so. A file without a record was interrupted.
fn unfinished_files(out: &std::path::Path, mine: &[usize], build_id: &str) -> Vec<usize> {
    let check = |&k: &usize| {
        if !out.join(shard_file_name(k)).is_file() || recorded_checksum(out, k).is_none() {
            return true;
        }
        match verify_finished_shard(out, k, build_id) {
            Ok(_) => false,
            Err(why) => {
                eprintln!("warning: {why}; building it again");
                true
            }
        }
    };
    mine.par_iter().filter(|k| check(k)).copied().collect()
}
