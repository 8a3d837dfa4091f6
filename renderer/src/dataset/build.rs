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

use super::config::DatasetConfig;
use super::error::write_error;
use super::extract::{
    empty_skip_counts, extract_frame, InstanceSpec, Sample, SkipCounts, SkipReason,
};
use super::manifest::{
    claim_build_dir, finalize, BuildParams, Manifest, TemplateEntry, IMAGE_DIR, TEMPLATE_DIR,
};
use super::nocs_files::{write_image_files, MetaLine};
use super::noise::{DepthSource, NoiseKind};
use super::scene_plan::{choose_models, place, ImagePlan, ModelKey};
use super::shard::{
    sha256_bytes, shard_file_name, sidecar_file_name, sidecar_text, write_shard, Columns,
    ShardMeta, SidecarLine, FORMAT_VERSION, MAX_SAMPLES_PER_SHARD,
};
use super::source::{template_model, Catalogue, ModelRef, SourceSpec};
use super::template::{
    read_template, template_file_name, template_from_mesh, template_obj_text, template_path,
    TEMPLATE_SIZES,
};
use super::DatasetError;
use crate::atomic_file::write_bytes_atomic;
use crate::gpu::{DepthRenderer, DrawItem, Frame, FrameRequest, GpuMesh, Outputs, MASK_BACKGROUND};
use crate::mesh::lists::Split;
use crate::mesh::{TriMesh, UpAxis};
use crate::scene::{model_matrix, plane_mesh};
use crate::Category;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::{Condvar, Mutex};
use std::time::Instant;

/// Frames rendered but not yet extracted, at most (bounds memory).
const FRAMES_IN_FLIGHT: usize = 48;
/// Meshes loaded at once before uploading.
const LOAD_CHUNK: usize = 32;

/// Everything `sarnet dataset build` takes.
#[derive(Debug, Clone)]
pub struct BuildOptions {
    pub source: SourceSpec,
    pub split: Split,
    pub out: PathBuf,
    pub images: u64,
    pub seed: u64,
    /// Objects per image, drawn uniformly from [min, max].
    pub objects_per_image: (u32, u32),
    /// (I, N): build the files k ≡ I (mod N). (0, 1) builds everything
    /// and writes the manifest.
    pub shard: (u32, u32),
    /// Folder of reference templates (`{category}_fps_{n}_normalized.obj`);
    /// None samples them from each category's template mesh.
    pub templates: Option<PathBuf>,
    /// Points per template: 16, 36 or 128.
    pub template_points: usize,
    pub keep_images: bool,
    pub noise: NoiseKind,
    pub config: DatasetConfig,
    /// None: ⌊4096 / max objects per image⌋.
    pub images_per_file: Option<u64>,
    /// Folder of model-id lists (`<category>_<split>.txt`).
    pub lists: PathBuf,
    /// Up axis of the source's mesh files.
    pub up_axis: UpAxis,
    /// What the build records as its command line.
    pub command_line: Vec<String>,
    /// Draw progress bars (on a terminal).
    pub progress: bool,
    /// Test hook: abort the process hard (no clean-up) after writing this
    /// many shard files.
    pub abort_after_files: Option<usize>,
}

impl BuildOptions {
    /// Options with the defaults of the command line.
    pub fn new(
        source: SourceSpec,
        split: Split,
        out: PathBuf,
        images: u64,
        seed: u64,
    ) -> BuildOptions {
        BuildOptions {
            source,
            split,
            out,
            images,
            seed,
            objects_per_image: (1, 5),
            shard: (0, 1),
            templates: None,
            template_points: 36,
            keep_images: false,
            noise: NoiseKind::None,
            config: DatasetConfig::builtin(),
            images_per_file: None,
            lists: PathBuf::from("shapenet_lists"),
            up_axis: UpAxis::Y,
            command_line: Vec::new(),
            progress: false,
            abort_after_files: None,
        }
    }
}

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
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| DatasetError::io(&opts.out, format!("cannot create: {e}")))?;
    let (params, template_files) = plan.params(opts);
    claim_build_dir(&opts.out, &params)?;
    for (name, text) in &template_files {
        let path = opts.out.join(TEMPLATE_DIR).join(name);
        std::fs::create_dir_all(path.parent().unwrap_or(&opts.out))
            .map_err(|e| DatasetError::io(&opts.out, e))?;
        if std::fs::read(&path).ok().as_deref() != Some(text.as_slice()) {
            write_bytes_atomic(&path, text).map_err(|e| write_error(&path, e))?;
        }
    }
    let (index, count) = opts.shard;
    let mine: Vec<usize> = (0..plan.files)
        .filter(|k| k % count as usize == index as usize)
        .collect();
    let pending: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|&k| !opts.out.join(shard_file_name(k)).is_file())
        .collect();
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
        let models = plan.load_models(opts, &pending, &mut renderer)?;
        let table = renderer.upload(&plane_mesh(
            [0.0; 3],
            [0.0, 1.0, 0.0],
            opts.config.scene.table_size_m,
        ));
        summary.setup_seconds = start.elapsed().as_secs_f64();
        let total_images: u64 = pending
            .iter()
            .map(|&k| plan.images_of(k).count() as u64)
            .sum();
        let bar = progress_bar(opts.progress, total_images, "images");
        let run_start = Instant::now();
        for &k in &pending {
            let out = plan.run_file(
                opts,
                k,
                &mut renderer,
                &models,
                &table,
                &bar,
                summary.samples_written,
                run_start,
            )?;
            summary.files_built += 1;
            summary.images_rendered += out.images;
            summary.samples_written += out.samples;
            for (r, n) in out.skipped {
                *summary.skipped.entry(r).or_default() += n;
            }
            if opts.abort_after_files == Some(summary.files_built) {
                bar.abandon();
                eprintln!(
                    "SARNET_TEST_ABORT_AFTER_SHARDS: aborting after {} shard files",
                    summary.files_built
                );
                std::process::abort();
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

/// The fixed facts of a build: catalogue, shard unit and templates.
struct Plan {
    catalogue: Catalogue,
    /// (category, weight, models) for `choose_models`, in category order.
    pools: Vec<(Category, f64, usize)>,
    images: u64,
    images_per_file: u64,
    files: usize,
    templates: BTreeMap<Category, (Vec<u8>, String)>,
}

/// The meshes a run uses, on the GPU.
struct Models {
    index: BTreeMap<ModelKey, usize>,
    meshes: Vec<GpuMesh>,
    extents: Vec<[f64; 3]>,
}

impl Models {
    fn get(&self, key: &ModelKey) -> usize {
        self.index[key]
    }
}

/// What one image gave.
#[derive(Default)]
struct ImageOutput {
    samples: Vec<(Sample, ModelKey)>,
    /// Skips indexed by `SkipReason as usize`.
    skipped: [u64; 4],
}

/// What one shard file got.
struct FileOutcome {
    images: u64,
    samples: u64,
    skipped: SkipCounts,
}

impl Plan {
    fn new(opts: &BuildOptions) -> Result<Plan, DatasetError> {
        let bad = |m: String| Err(DatasetError::Options(m));
        if opts.images == 0 {
            return bad("--images must be at least 1".into());
        }
        let (lo, hi) = opts.objects_per_image;
        if lo == 0 || lo > hi || hi > 254 {
            return bad(format!(
                "--objects-per-image {lo}..{hi}: need 1 <= min <= max <= 254"
            ));
        }
        let (index, count) = opts.shard;
        if count == 0 || index >= count {
            return bad(format!("--shard {index}/{count}: need 0 <= I < N"));
        }
        if !TEMPLATE_SIZES.contains(&opts.template_points) {
            return bad(format!(
                "--template-points {}: expected one of 16, 36, 128",
                opts.template_points
            ));
        }
        let max_per_file = (MAX_SAMPLES_PER_SHARD as u64) / u64::from(hi);
        let images_per_file = opts.images_per_file.unwrap_or(max_per_file);
        if images_per_file == 0 || images_per_file > max_per_file {
            return bad(format!(
                "--images-per-file {images_per_file}: must be between 1 and {max_per_file} so a file of {hi}-object images stays within {MAX_SAMPLES_PER_SHARD} samples"
            ));
        }
        let files = opts.images.div_ceil(images_per_file) as usize;
        let wanted: Vec<Category> = opts
            .config
            .categories
            .iter()
            .filter(|(_, c)| c.weight > 0.0)
            .map(|(k, _)| *k)
            .collect();
        let catalogue = Catalogue::new(
            &opts.source,
            opts.split,
            &wanted,
            opts.config.procedural.pool_size,
            &opts.lists,
        )?;
        let pools = catalogue
            .by_category
            .iter()
            .map(|(c, models)| (*c, opts.config.categories[c].weight, models.len()))
            .collect();
        let mut templates = BTreeMap::new();
        for c in catalogue.categories() {
            templates.insert(c, Self::template(opts, c)?);
        }
        Ok(Plan {
            catalogue,
            pools,
            images: opts.images,
            images_per_file,
            files,
            templates,
        })
    }

    /// The template file's bytes and where they came from.
    fn template(opts: &BuildOptions, c: Category) -> Result<(Vec<u8>, String), DatasetError> {
        let n = opts.template_points;
        if let Some(dir) = &opts.templates {
            let path = template_path(dir, c, n);
            read_template(&path, n)?;
            let bytes = std::fs::read(&path).map_err(|e| DatasetError::io(&path, e))?;
            return Ok((bytes, path.display().to_string()));
        }
        let model = template_model(
            &opts.source,
            c,
            opts.config.procedural.pool_size,
            &opts.lists,
        )?;
        let mesh = model.load(opts.up_axis)?;
        let t = &opts.config.templates;
        let points = template_from_mesh(&mesh, c, n, t.surface_samples, t.sampling_seed);
        Ok((template_obj_text(&points).into_bytes(), model.mesh))
    }

    fn params(&self, opts: &BuildOptions) -> (BuildParams, Vec<(String, Vec<u8>)>) {
        let mut entries = BTreeMap::new();
        let mut files = Vec::new();
        for (c, (bytes, from)) in &self.templates {
            let name = template_file_name(*c, opts.template_points);
            entries.insert(
                *c,
                TemplateEntry {
                    file: format!("{TEMPLATE_DIR}/{name}"),
                    from: from.clone(),
                    sha256: sha256_bytes(bytes),
                },
            );
            files.push((name, bytes.clone()));
        }
        let params = BuildParams {
            format_version: FORMAT_VERSION,
            command_line: opts.command_line.clone(),
            seed: opts.seed,
            source: opts.source.to_string(),
            split: opts.split,
            images: opts.images,
            objects_per_image: [opts.objects_per_image.0, opts.objects_per_image.1],
            images_per_file: self.images_per_file,
            files: self.files,
            noise: opts.noise,
            keep_images: opts.keep_images,
            up_axis: opts.up_axis,
            models: self
                .catalogue
                .by_category
                .iter()
                .map(|(c, m)| (*c, m.len()))
                .collect(),
            model_selection: self.catalogue.selection.clone(),
            template_points: opts.template_points,
            templates: entries,
            config: opts.config.clone(),
        };
        (params, files)
    }

    /// The images of file k: [k·M, min((k+1)·M, images)).
    fn images_of(&self, k: usize) -> std::ops::Range<u64> {
        let first = k as u64 * self.images_per_file;
        first..(first + self.images_per_file).min(self.images)
    }

    fn model(&self, key: &ModelKey) -> &ModelRef {
        &self.catalogue.by_category[&key.category][key.index]
    }

    fn choose(&self, opts: &BuildOptions, image: u64) -> Vec<ModelKey> {
        choose_models(opts.seed, image, opts.objects_per_image, &self.pools)
    }

    /// Loads and uploads every model the pending files show.
    fn load_models(
        &self,
        opts: &BuildOptions,
        pending: &[usize],
        renderer: &mut DepthRenderer,
    ) -> Result<Models, DatasetError> {
        let images: Vec<u64> = pending.iter().flat_map(|&k| self.images_of(k)).collect();
        let used: BTreeSet<ModelKey> = images
            .par_iter()
            .map(|&i| self.choose(opts, i))
            .collect::<Vec<_>>()
            .into_iter()
            .flatten()
            .collect();
        let used: Vec<ModelKey> = used.into_iter().collect();
        let bar = progress_bar(opts.progress, used.len() as u64, "meshes");
        let mut models = Models {
            index: BTreeMap::new(),
            meshes: Vec::with_capacity(used.len()),
            extents: Vec::with_capacity(used.len()),
        };
        for chunk in used.chunks(LOAD_CHUNK) {
            let meshes: Vec<TriMesh> = chunk
                .par_iter()
                .map(|key| self.model(key).load(opts.up_axis))
                .collect::<Result<_, _>>()?;
            for (key, mesh) in chunk.iter().zip(meshes) {
                let e = mesh.aabb().map(|b| b.extents()).unwrap_or_default();
                models.index.insert(*key, models.meshes.len());
                models.extents.push(e.map(f64::from));
                let gpu = if self.model(key).is_closed() {
                    renderer.upload_closed(&mesh)
                } else {
                    renderer.upload(&mesh)
                };
                models.meshes.push(gpu);
                bar.inc(1);
            }
        }
        bar.finish_and_clear();
        Ok(models)
    }

    #[allow(clippy::too_many_arguments)]
    fn run_file(
        &self,
        opts: &BuildOptions,
        k: usize,
        renderer: &mut DepthRenderer,
        models: &Models,
        table: &GpuMesh,
        bar: &ProgressBar,
        samples_before: u64,
        run_start: Instant,
    ) -> Result<FileOutcome, DatasetError> {
        let images = self.images_of(k);
        let first = images.start;
        let config = &opts.config;
        let intrinsics = config.intrinsics();
        let plans: Vec<(Vec<ModelKey>, ImagePlan)> = images
            .clone()
            .into_par_iter()
            .map(|i| {
                let chosen = self.choose(opts, i);
                let plan = place(
                    opts.seed,
                    i,
                    &chosen,
                    |slot| models.extents[models.get(&chosen[slot])],
                    config,
                );
                (chosen, plan)
            })
            .collect();
        let requests: Vec<FrameRequest> = plans
            .iter()
            .map(|(chosen, plan)| {
                let mut items: Vec<DrawItem> = plan
                    .objects
                    .iter()
                    .enumerate()
                    .map(|(j, o)| DrawItem {
                        mesh: &models.meshes[models.get(&chosen[o.slot])],
                        model: model_matrix(
                            &super::geometry::to_rows(&o.rot_cv),
                            o.nocs_scale,
                            &[o.t_cv.x, o.t_cv.y, o.t_cv.z],
                        ),
                        mask_id: (j + 1) as u8,
                        nocs: true,
                    })
                    .collect();
                items.push(DrawItem {
                    mesh: table,
                    model: plan.camera.world_to_camera(),
                    mask_id: MASK_BACKGROUND,
                    nocs: false,
                });
                FrameRequest { intrinsics, items }
            })
            .collect();

        let noise = opts.noise.model(&config.noise);
        let process = |j: usize, frame: Frame| -> Result<ImageOutput, DatasetError> {
            let image = first + j as u64;
            let (chosen, plan) = &plans[j];
            let instances: Vec<InstanceSpec> = plan
                .objects
                .iter()
                .enumerate()
                .map(|(n, o)| {
                    let key = chosen[o.slot];
                    InstanceSpec {
                        instance_id: (n + 1) as u8,
                        category: key.category,
                        nocs_scale: o.nocs_scale,
                        extents: models.extents[models.get(&key)],
                        rot_cv: o.rot_cv,
                        t_cv: o.t_cv,
                    }
                })
                .collect();
            let depth = DepthSource::new(&frame.depth, frame.width, noise, opts.seed, image);
            let mut out = ImageOutput::default();
            out.skipped[SkipReason::Unplaced as usize] = plan.unplaced as u64;
            for (n, r) in extract_frame(
                &frame,
                &depth,
                &intrinsics,
                &instances,
                config,
                opts.seed,
                image,
            )
            .into_iter()
            .enumerate()
            {
                match r {
                    Ok(s) => out.samples.push((s, chosen[plan.objects[n].slot])),
                    Err(reason) => out.skipped[reason as usize] += 1,
                }
            }
            if opts.keep_images {
                let lines: Vec<MetaLine> = instances
                    .iter()
                    .zip(&plan.objects)
                    .map(|(s, o)| MetaLine {
                        instance_id: s.instance_id,
                        category: s.category,
                        model_id: &self.model(&chosen[o.slot]).model_id,
                    })
                    .collect();
                let dir = opts.out.join(IMAGE_DIR).join(format!("{k:05}"));
                write_image_files(&dir, &format!("{j:04}"), &frame, &depth.image(), &lines)?;
            }
            Ok(out)
        };

        // Frames go from the render sink (this thread) to rayon workers; at
        // most FRAMES_IN_FLIGHT wait. Finished images are folded into the
        // columns in image order as soon as they are ready.
        let permits = Permits::new(FRAMES_IN_FLIGHT);
        let results: Mutex<Vec<Option<Result<ImageOutput, DatasetError>>>> =
            Mutex::new((0..plans.len()).map(|_| None).collect());
        let most = plans.len() * opts.objects_per_image.1 as usize;
        let mut acc = Accumulator::new(config.instance.points, most, samples_before);
        let drain = |acc: &mut Accumulator| -> Result<(), DatasetError> {
            loop {
                let next = {
                    let mut r = results
                        .lock()
                        .map_err(|_| DatasetError::Options("a worker panicked".into()))?;
                    match r.get_mut(acc.next) {
                        Some(slot @ Some(_)) => slot.take(),
                        _ => None,
                    }
                };
                let Some(out) = next else { return Ok(()) };
                acc.add(self, out?);
                let secs = run_start.elapsed().as_secs_f64().max(1e-9);
                bar.set_message(format!(
                    "{} instances, {:.0} instances/s,",
                    acc.total_samples,
                    acc.total_samples as f64 / secs
                ));
            }
        };
        let render = rayon::in_place_scope(|scope| {
            renderer.render_batch(
                &requests,
                Outputs {
                    nocs: opts.keep_images,
                },
                |j, frame| {
                    let permit = permits.acquire();
                    let (process, results) = (&process, &results);
                    scope.spawn(move |_| {
                        let r = process(j, frame);
                        if let Ok(mut slots) = results.lock() {
                            slots[j] = Some(r);
                        }
                        bar.inc(1);
                        drop(permit);
                    });
                    drain(&mut acc)
                },
            )
        });
        render?;
        drain(&mut acc)?;
        if acc.next != plans.len() {
            return Err(DatasetError::Options(format!(
                "file {k}: only {} of {} images were processed",
                acc.next,
                plans.len()
            )));
        }
        let sidecar = sidecar_text(&acc.sidecar);
        let sidecar_path = opts.out.join(sidecar_file_name(k));
        write_bytes_atomic(&sidecar_path, sidecar.as_bytes())
            .map_err(|e| write_error(&sidecar_path, e))?;
        let meta = ShardMeta {
            format_version: FORMAT_VERSION,
            file_index: k,
            first_image: first,
            images: plans.len() as u64,
            samples: acc.columns.len(),
            skipped: acc.skipped.clone(),
            sidecar_sha256: sha256_bytes(sidecar.as_bytes()),
        };
        write_shard(&opts.out.join(shard_file_name(k)), &acc.columns, &meta)?;
        Ok(FileOutcome {
            images: plans.len() as u64,
            samples: acc.columns.len() as u64,
            skipped: acc.skipped,
        })
    }
}

/// Samples of one file, gathered in image order.
struct Accumulator {
    next: usize,
    columns: Columns,
    sidecar: Vec<SidecarLine>,
    skipped: SkipCounts,
    total_samples: u64,
}

impl Accumulator {
    /// Room for `most` samples up front: no reallocation copies (untouched
    /// capacity costs no resident memory).
    fn new(points: usize, most: usize, samples_before: u64) -> Accumulator {
        Accumulator {
            next: 0,
            columns: Columns::with_capacity(points, most),
            sidecar: Vec::with_capacity(most),
            skipped: empty_skip_counts(),
            total_samples: samples_before,
        }
    }

    fn add(&mut self, plan: &Plan, out: ImageOutput) {
        for (s, key) in &out.samples {
            self.columns.push(s);
            let m = plan.model(key);
            self.sidecar.push(SidecarLine {
                image_index: s.image_index,
                instance_id: s.instance_id,
                category: m.category,
                model_id: m.model_id.clone(),
                mesh: m.mesh.clone(),
            });
        }
        for (reason, n) in SkipReason::ALL.iter().zip(out.skipped) {
            *self.skipped.entry(reason.name().to_string()).or_default() += n;
        }
        self.total_samples += out.samples.len() as u64;
        self.next += 1;
    }
}

/// A counting semaphore; a permit is given back when dropped.
struct Permits {
    free: Mutex<usize>,
    freed: Condvar,
}

struct Permit<'a>(&'a Permits);

impl Permits {
    fn new(n: usize) -> Permits {
        Permits {
            free: Mutex::new(n),
            freed: Condvar::new(),
        }
    }

    /// Waits for a permit. On a rayon worker (a build run inside a pool's
    /// `install`) it runs pending jobs meanwhile, so a one-thread pool
    /// cannot deadlock.
    fn acquire(&self) -> Permit<'_> {
        loop {
            let mut free = self.free.lock().unwrap_or_else(|e| e.into_inner());
            if *free > 0 {
                *free -= 1;
                return Permit(self);
            }
            drop(free);
            if rayon::yield_now() == Some(rayon::Yield::Executed) {
                continue;
            }
            let free = self.free.lock().unwrap_or_else(|e| e.into_inner());
            if *free == 0 {
                let _ = self
                    .freed
                    .wait_timeout(free, std::time::Duration::from_millis(5));
            }
        }
    }
}

impl Drop for Permit<'_> {
    fn drop(&mut self) {
        let mut free = self.0.free.lock().unwrap_or_else(|e| e.into_inner());
        *free += 1;
        self.0.freed.notify_one();
    }
}

/// A progress bar over `len` things called `unit` (hidden unless `show`).
fn progress_bar(show: bool, len: u64, unit: &str) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    let template = format!(
        "{{elapsed_precise}} [{{bar:32}}] {{pos}}/{{len}} {unit} ({{per_sec}}) {{msg}} ETA {{eta}}"
    );
    let style = ProgressStyle::with_template(&template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
    bar.set_style(style);
    bar
}

/// Removes temporary files a killed run left for shard file k (its own
/// files only, so parallel shard runs in one folder are untouched).
fn remove_stale_temp_files(out: &Path, k: usize) -> Result<(), DatasetError> {
    let prefixes = [
        format!(".{}.tmp", shard_file_name(k)),
        format!(".{}.tmp", sidecar_file_name(k)),
    ];
    remove_matching(out, |name| {
        prefixes.iter().any(|p| name.starts_with(p.as_str()))
    })?;
    let images = out.join(IMAGE_DIR).join(format!("{k:05}"));
    if images.is_dir() {
        remove_matching(&images, |name| {
            name.starts_with('.') && name.contains(".tmp")
        })?;
    }
    Ok(())
}

fn remove_matching(dir: &Path, matches: impl Fn(&str) -> bool) -> Result<(), DatasetError> {
    let entries = std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| DatasetError::io(dir, e))?;
        if entry.file_name().to_str().is_some_and(&matches) {
            std::fs::remove_file(entry.path()).map_err(|e| {
                DatasetError::io(
                    &entry.path(),
                    format!("cannot remove stale temporary file: {e}"),
                )
            })?;
        }
    }
    Ok(())
}
