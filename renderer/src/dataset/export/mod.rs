//! `sarnet dataset export`: a finished build in the layouts the field's
//! PyTorch methods read. `nocs` ([`nocs`]) is the NOCS CAMERA release's
//! layout (SPD, DPDN and the methods built on their preprocessing);
//! `sarnet-reference` ([`reference`]) is what the SAR-Net reference trainer
//! reads.
//!
//! Both stream (one image or sample at a time, in parallel), write every
//! file atomically, skip what a previous run finished (rerun the same
//! command to resume), take `--shard I/N` like the builder (NOCS: the
//! 10-image folders f ≡ I mod N; reference: the samples k ≡ I mod N) and
//! lock the output per split and shard against a second writer. The
//! scenes are recovered from the build's `build.json` ([`rebuild`]), so
//! ground truth covers every object rendered, not only those that gave a
//! training sample. A NOCS export copies the kept images of a build made
//! with `--keep-images`; for a build without them it first renders them
//! again ([`rendered_images`]): the same bytes the build would have kept.

mod export_index;
pub mod kept_image;
pub mod nocs;
pub mod obj_models;
pub mod rebuild;
pub mod reference;
mod results_pkl;

use crate::dataset::build::progress::progress_bar;
use crate::dataset::format::kept_image as kept_image_stem;
use crate::dataset::format::manifest::read_build;
use crate::dataset::DatasetError;
use crate::output_lock::lock_output_dir;
use rayon::prelude::*;
use rebuild::RebuiltSet;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The layouts `dataset export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    Nocs,
    SarnetReference,
}

impl std::str::FromStr for ExportFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "nocs" => Ok(ExportFormat::Nocs),
            "sarnet-reference" => Ok(ExportFormat::SarnetReference),
            _ => Err(format!("unknown format '{s}' (expected nocs or sarnet-reference)")),
        }
    }
}

/// What `dataset export` takes.
#[derive(Debug, Clone)]
pub struct ExportOptions {
    pub data: PathBuf,
    pub format: ExportFormat,
    pub out: PathBuf,
    /// (I, N): this run's share.
    pub shard: (u32, u32),
    pub progress: bool,
}

/// One image of a NOCS export: its number there and its index in the build.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct ExportedImage {
    pub number: u64,
    pub image_index: u64,
}

/// What an export run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ExportSummary {
    pub format: String,
    pub split: String,
    pub out: PathBuf,
    /// Images (NOCS) or samples (reference) of the whole export.
    pub items_total: u64,
    /// Of those, in this run's share.
    pub items_mine: u64,
    /// Written by this run (the rest of the share was there already).
    pub items_written: u64,
    /// Build images left out because SPD would drop them (NOCS only).
    pub images_left_out: u64,
    pub seconds: f64,
    pub items_per_second: f64,
    /// Wall time of each stage (NOCS: `render` renders the images of a build without
    /// kept ones, `check` reads every kept mask and depth, `setup`
    /// recovers the scenes and writes obj_models, `write` the images, `ground_truth` the
    /// val pickles).
    pub stage_seconds: BTreeMap<String, f64>,
    /// Whether the images were rendered again (a build without `--keep-images`; stage
    /// `render`) rather than copied from the build.
    pub rendered: bool,
}

impl ExportSummary {
    /// The counts of a run; `export` fills in the rest.
    fn counts(total: u64, mine: u64, written: u64, left_out: u64) -> ExportSummary {
        ExportSummary {
            format: String::new(),
            split: String::new(),
            out: PathBuf::new(),
            items_total: total,
            items_mine: mine,
            items_written: written,
            images_left_out: left_out,
            seconds: 0.0,
            items_per_second: 0.0,
            stage_seconds: BTreeMap::new(),
            rendered: false,
        }
    }
}

/// Runs an export (or the share `--shard` names).
pub fn export(opts: &ExportOptions) -> Result<ExportSummary, DatasetError> {
    let (index, count) = opts.shard;
    if count == 0 || index >= count {
        return Err(DatasetError::Options(format!("--shard {index}/{count}: need 0 <= I < N")));
    }
    let start = Instant::now();
    let split = read_build(&opts.data)?.split.name().to_string();
    let format_name = match opts.format {
        ExportFormat::Nocs => "nocs",
        ExportFormat::SarnetReference => "sarnet-reference",
    };
    let _lock = lock_output_dir(
        &opts.out,
        Some(&format!("export-{format_name}-{split}-shard-{index}-of-{count}")),
        &format!(
            "dataset export --format {format_name} --data {} --shard {index}/{count}",
            opts.data.display()
        ),
    )?;
    let mut summary = match opts.format {
        ExportFormat::Nocs => export_nocs(RebuiltSet::open(&opts.data)?, opts, &split)?,
        ExportFormat::SarnetReference => reference::export_reference(opts)?,
    };
    summary.format = format_name.into();
    summary.split = split;
    summary.out = opts.out.clone();
    summary.seconds = start.elapsed().as_secs_f64();
    summary.items_per_second = summary.items_written as f64 / summary.seconds.max(1e-9);
    Ok(summary)
}

fn export_nocs(
    mut set: RebuiltSet,
    opts: &ExportOptions,
    split: &str,
) -> Result<ExportSummary, DatasetError> {
    let p = set.params().clone();
    let (index, count) = opts.shard;
    let mut stages = BTreeMap::new();
    let mut clock = Instant::now();
    let mut lap = |name: &str, stages: &mut BTreeMap<String, f64>| {
        stages.insert(name.to_string(), clock.elapsed().as_secs_f64());
        clock = Instant::now();
    };
    let staging = (!p.keep_images)
        .then(|| opts.out.join(RENDER_DIR).join(format!("{split}-shard-{index}-of-{count}")));
    if let Some(dir) = &staging {
        rendered_images(&set, dir, opts.progress)?;
        lap("render", &mut stages);
    }
    let images = staging.clone().unwrap_or_else(|| set.dir.clone());
    // Pass 1: which images SPD keeps (all of them, so every share numbers them alike).
    let bar = progress_bar(opts.progress, p.images, "images checked");
    let checked: Vec<Option<Vec<kept_image::InstanceBox>>> = (0..p.images)
        .into_par_iter()
        .map(|g| {
            let stem = kept_image_stem(&images, p.images_per_file, g);
            let (mask, depth) = kept_image::read_mask_and_depth(&stem)?;
            let boxes = kept_image::instances(&mask, &depth);
            bar.inc(1);
            Ok(kept_image::usable(&boxes).then_some(boxes))
        })
        .collect::<Result<_, DatasetError>>()?;
    bar.finish_and_clear();
    lap("check", &mut stages);
    let exported: Vec<(ExportedImage, &Vec<kept_image::InstanceBox>)> = checked
        .iter()
        .enumerate()
        .filter_map(|(g, b)| b.as_ref().map(|b| (g as u64, b)))
        .enumerate()
        .map(|(n, (g, b))| (ExportedImage { number: n as u64, image_index: g }, b))
        .collect();
    let mine: Vec<&(ExportedImage, &Vec<kept_image::InstanceBox>)> = exported
        .iter()
        .filter(|(e, _)| (e.number / 10) % u64::from(count) == u64::from(index))
        .collect();

    nocs::prepare_root(&opts.out, split)?;
    set.load_meshes(0..p.images)?;
    nocs::write_obj_models(&set, &opts.out, split)?;
    lap("setup", &mut stages);

    let bar = progress_bar(opts.progress, mine.len() as u64, "images exported");
    let written = AtomicU64::new(0);
    mine.par_iter().try_for_each(|(e, _)| {
        if nocs::write_image(&set, &images, &opts.out, split, e)? {
            written.fetch_add(1, Ordering::Relaxed);
        }
        bar.inc(1);
        Ok::<(), DatasetError>(())
    })?;
    bar.finish_and_clear();
    lap("write", &mut stages);

    if split == "val" {
        let handles = handle_visibility(&opts.data)?;
        let records = mine
            .iter()
            .map(|(e, boxes)| nocs::gt_record(&set, &opts.out, e, boxes, &handles))
            .collect::<Result<Vec<_>, _>>()?;
        results_pkl::write(&opts.out, &format!("{index}-of-{count}"), &records)?;
        lap("ground_truth", &mut stages);
    }
    let records: Vec<ExportedImage> = exported.iter().map(|(e, _)| *e).collect();
    export_index::update(&opts.out, split, &opts.data, &p, &records)?;
    let mut summary = ExportSummary::counts(
        exported.len() as u64,
        mine.len() as u64,
        written.into_inner(),
        p.images - exported.len() as u64,
    );
    summary.stage_seconds = stages;
    summary.rendered = staging.is_some();
    if let Some(dir) = staging {
        // The share is complete: the rendered images are not needed again.
        std::fs::remove_dir_all(&dir).map_err(|e| DatasetError::io(&dir, e))?;
    }
    Ok(summary)
}

/// Where an export renders the images of a build made without `--keep-images`
/// (below the export root; removed when the share is complete).
pub const RENDER_DIR: &str = ".sarnet_render";

/// Renders every image of `set` into `dir` in the kept-images layout, by building the
/// same set again with `--keep-images` there: each image's depth, mask, NOCS map,
/// colour and meta come from the streams of (seed, image) alone, so they are the bytes
/// the build would have kept. Resumes like any build; every share renders all images,
/// because SPD's numbering needs every image's mask and depth.
fn rendered_images(
    set: &RebuiltSet,
    dir: &std::path::Path,
    progress: bool,
) -> Result<(), DatasetError> {
    let mut o = set.build_options().clone();
    o.out = dir.to_path_buf();
    o.keep_images = true;
    o.shard = (0, 1);
    o.progress = progress;
    o.abort_after_files = None;
    crate::dataset::build::build(&o)?;
    Ok(())
}

/// Handle visibility of every stored sample, by (image, instance id).
fn handle_visibility(data: &std::path::Path) -> Result<BTreeMap<(u64, u8), u8>, DatasetError> {
    let reader = crate::dataset::DatasetReader::open(data)?;
    let mut out = BTreeMap::new();
    for i in 0..reader.len() {
        let s = reader.sample(i)?;
        out.insert((u64::from(s.image_index), s.instance_id), s.handle_visible);
    }
    Ok(out)
}
