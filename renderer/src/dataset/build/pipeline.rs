//! The shard files of a run: place the objects of each file's images, render them on a
//! thread of its own, extract the samples of each frame on rayon, fold them in image order,
//! and write each finished file on a thread of its own.
//!
//! The render thread goes from one file to the next without waiting: while the last frames
//! of file k are extracted and its shard is written (its `fsync` alone waited 0.35 s of a
//! 178 MB shard here, both cores idle), file k + 1 is already being rendered. Frames go from
//! the render thread to the extraction through a bounded channel of [`FRAMES_IN_FLIGHT`]
//! frames (memory stays bounded; the renderer waits when extraction lags), and a finished
//! file goes to the writer through a rendezvous channel, so at most one file is written
//! while the next accumulates. Extraction runs in the calling thread's rayon pool, which
//! the calling thread joins, so a one-thread pool cannot deadlock. Each file's bytes depend
//! only on its images, never on how the work overlapped.

use super::accumulate::{Accumulator, FileOutcome, ImageOutput};
use super::models::Models;
use super::options::BuildOptions;
use super::plan::Plan;
use crate::dataset::appearance::image_shading;
use crate::dataset::extract::extract_frame;
use crate::dataset::format::nocs_files::{write_image_files, MetaLine};
use crate::dataset::format::sample::SkipReason;
use crate::dataset::format::shard::{write_shard_files, ShardInfo};
use crate::dataset::format::{image_folder, image_stem};
use crate::dataset::geometry::to_rows;
use crate::dataset::noise::DepthSource;
use crate::dataset::scene_plan::{place, ImagePlan, ModelKey};
use crate::dataset::DatasetError;
use crate::frame::{Frame, MASK_BACKGROUND};
use crate::gpu::{DepthRenderer, DrawItem, FrameRequest, GpuMesh, Outputs};
use crate::scene::model_matrix;
use indicatif::ProgressBar;
use rayon::iter::{ParallelBridge, ParallelIterator};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex, PoisonError};
use std::time::Instant;

/// Frames rendered but not yet extracted, at most (bounds memory).
const FRAMES_IN_FLIGHT: usize = 48;

/// What every file of a run draws from.
pub(super) struct FileScene<'a> {
    pub plan: &'a Plan,
    pub opts: &'a BuildOptions,
    pub models: &'a Models,
    pub table: &'a GpuMesh,
    /// Recorded in every shard file.
    pub build_id: &'a str,
}

/// The run's progress bar and what it has counted.
pub(super) struct Progress<'a> {
    pub bar: &'a ProgressBar,
    /// Samples folded so far, over all files of the run.
    pub samples: AtomicU64,
    pub run_start: Instant,
}

/// One shard file on its way: its images' plans and their fold.
struct FileJob {
    k: usize,
    first: u64,
    plans: Vec<(Vec<ModelKey>, ImagePlan)>,
    folder: Mutex<Folder>,
}

impl FileJob {
    /// Plans the images of file `k` (each image's draws come from its own streams, so the
    /// plans do not depend on the thread that makes them). One image after another: this
    /// runs on the render thread, and a rayon call there would wait for workers that wait
    /// in the frame channel for its frames; placing is under 0.1 % of a build in `perf`.
    fn new(scene: &FileScene, k: usize) -> FileJob {
        let FileScene { plan, opts, models, .. } = *scene;
        let images = plan.images_of(k);
        let first = images.start;
        let plans: Vec<(Vec<ModelKey>, ImagePlan)> = images
            .map(|i| {
                let chosen = plan.choose(opts, i);
                let placed = place(
                    opts.seed,
                    i,
                    &chosen,
                    |slot| models.extents[models.get(&chosen[slot])],
                    &opts.config,
                );
                (chosen, placed)
            })
            .collect();
        let most = plans.len() * opts.objects_per_image.1 as usize;
        let seg_points = if opts.segmentation { opts.config.detector_mask.points } else { 0 };
        let acc = Accumulator::new(opts.config.instance.points, seg_points, most);
        let folder =
            Folder { acc: Some(acc), next: 0, ready: (0..plans.len()).map(|_| None).collect() };
        FileJob { k, first, plans, folder: Mutex::new(folder) }
    }

    /// Whether every image is folded and the fold handed to the writer.
    fn handed_over(&self) -> bool {
        self.folder.lock().unwrap_or_else(PoisonError::into_inner).acc.is_none()
    }
}

/// A finished file's fold, for the writer.
struct Finished {
    k: usize,
    first: u64,
    images: u64,
    acc: Accumulator,
}

/// Builds the shard files `files` in this order; `written` is told of each file once it is
/// written (in the order they finish). Returns each written file's outcome, or the first
/// error: an image's (in file order), then the writer's, then the renderer's.
pub(super) fn build_files(
    scene: &FileScene,
    files: &[usize],
    renderer: &mut DepthRenderer,
    progress: &Progress,
    mut written: impl FnMut(&FileOutcome) + Send,
) -> Result<Vec<FileOutcome>, DatasetError> {
    let opts = scene.opts;
    let outputs = Outputs { nocs: opts.keep_images, color: opts.keep_images };
    // Set when something failed: the renderer then stops at its next frame.
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::sync_channel::<(Arc<FileJob>, usize, Frame)>(FRAMES_IN_FLIGHT);
    let (to_writer, finished) = mpsc::sync_channel::<Finished>(0);
    let (rendered, wrote) = std::thread::scope(|threads| {
        let stop = &stop;
        let render = threads.spawn(move || {
            let mut jobs = Vec::with_capacity(files.len());
            for &k in files {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                // Finished files are the writer's: only the others are kept, for their errors.
                jobs.retain(|job: &Arc<FileJob>| !job.handed_over());
                let job = Arc::new(FileJob::new(scene, k));
                jobs.push(job.clone());
                let requests = frame_requests(scene, job.first, &job.plans);
                let sent = renderer.render_batch(&requests, outputs, |j, frame| {
                    if stop.load(Ordering::Relaxed) {
                        return Err(DatasetError::Options("the build stopped early".into()));
                    }
                    tx.send((job.clone(), j, frame)).map_err(|_| {
                        DatasetError::Options("the sample extraction stopped early".into())
                    })
                });
                if let Err(e) = sent {
                    return (jobs, Err(e));
                }
            }
            (jobs, Ok(()))
        });
        let writer = threads.spawn(move || {
            let mut outcomes = Vec::new();
            for f in finished {
                match write_file(scene, f) {
                    Ok(out) => {
                        written(&out);
                        outcomes.push(out);
                    }
                    Err(e) => {
                        stop.store(true, Ordering::Relaxed);
                        return (outcomes, Err(e));
                    }
                }
            }
            (outcomes, Ok(()))
        });
        rx.into_iter().par_bridge().for_each(|(job, j, frame)| {
            let out = process_frame(scene, job.k, job.first, j, &job.plans[j], frame);
            if out.is_err() {
                stop.store(true, Ordering::Relaxed);
            }
            progress.bar.inc(1);
            let done = {
                let mut f = job.folder.lock().unwrap_or_else(PoisonError::into_inner);
                f.ready[j] = Some(out);
                f.fold(scene.plan, progress);
                (f.next == job.plans.len()).then(|| f.acc.take()).flatten()
            };
            if let Some(acc) = done {
                let images = job.plans.len() as u64;
                let f = Finished { k: job.k, first: job.first, images, acc };
                // The writer only leaves early after a failure, which it returns itself.
                let _ = to_writer.send(f);
            }
        });
        drop(to_writer);
        (render.join(), writer.join())
    });
    let Ok((jobs, rendered)) = rendered else {
        return Err(DatasetError::Options("the render thread panicked".into()));
    };
    let Ok((outcomes, wrote)) = wrote else {
        return Err(DatasetError::Options("the shard writer panicked".into()));
    };
    for job in &jobs {
        let mut f = job.folder.lock().unwrap_or_else(PoisonError::into_inner);
        let next = f.next;
        if let Some(Some(Err(e))) = f.ready.get_mut(next).map(Option::take) {
            return Err(e);
        }
    }
    wrote?;
    rendered?;
    if let Some(job) = jobs.iter().find(|job| !job.handed_over()) {
        let next = job.folder.lock().unwrap_or_else(PoisonError::into_inner).next;
        return Err(DatasetError::Options(format!(
            "file {}: only {next} of {} images were processed",
            job.k,
            job.plans.len()
        )));
    }
    if outcomes.len() != files.len() {
        return Err(DatasetError::Options(format!(
            "only {} of {} shard files were written",
            outcomes.len(),
            files.len()
        )));
    }
    Ok(outcomes)
}

/// Finished images waiting to be folded, and the fold so far.
struct Folder {
    /// None once the file is finished and handed to the writer.
    acc: Option<Accumulator>,
    /// Images folded.
    next: usize,
    /// Image j's output once extracted (taken when folded).
    ready: Vec<Option<Result<ImageOutput, DatasetError>>>,
}

impl Folder {
    /// Folds the finished images that come next in image order; stops at
    /// the first missing or failed one.
    fn fold(&mut self, plan: &Plan, progress: &Progress) {
        let Some(acc) = self.acc.as_mut() else { return };
        while let Some(slot) = self.ready.get_mut(self.next) {
            match slot.take() {
                Some(Ok(out)) => {
                    let samples = out.samples.len() as u64;
                    acc.add(plan, out);
                    self.next += 1;
                    let total = progress.samples.fetch_add(samples, Ordering::Relaxed) + samples;
                    let secs = progress.run_start.elapsed().as_secs_f64().max(1e-9);
                    progress.bar.set_message(format!(
                        "{total} instances, {:.0} instances/s,",
                        total as f64 / secs
                    ));
                }
                Some(Err(e)) => {
                    *slot = Some(Err(e));
                    return;
                }
                None => return,
            }
        }
    }
}

/// The draw list of every image (`first`, `first + 1`, …): its objects, then the table,
/// and, for kept images, the colour image's shading.
fn frame_requests<'a>(
    scene: &FileScene<'a>,
    first: u64,
    plans: &[(Vec<ModelKey>, ImagePlan)],
) -> Vec<FrameRequest<'a>> {
    let intrinsics = scene.opts.config.intrinsics();
    plans
        .iter()
        .zip(first..)
        .map(|((chosen, plan), image)| {
            let mut items: Vec<DrawItem> = plan
                .objects
                .iter()
                .enumerate()
                .map(|(j, o)| DrawItem {
                    mesh: &scene.models.meshes[scene.models.get(&chosen[o.slot])],
                    model: model_matrix(
                        &to_rows(&o.rot_cv),
                        o.nocs_scale,
                        &[o.t_cv.x, o.t_cv.y, o.t_cv.z],
                    ),
                    mask_id: (j + 1) as u8,
                    nocs: true,
                })
                .collect();
            items.push(DrawItem {
                mesh: scene.table,
                model: plan.camera.world_to_camera(),
                mask_id: MASK_BACKGROUND,
                nocs: false,
            });
            let shading = scene
                .opts
                .keep_images
                .then(|| image_shading(scene.opts.seed, image, plan.objects.len()));
            FrameRequest { intrinsics, items, shading }
        })
        .collect()
}

/// The samples and skips of image `first + j` (the `j`-th of file `k`),
/// and its kept files.
fn process_frame(
    scene: &FileScene,
    k: usize,
    first: u64,
    j: usize,
    (chosen, plan): &(Vec<ModelKey>, ImagePlan),
    frame: Frame,
) -> Result<ImageOutput, DatasetError> {
    let FileScene { opts, models, .. } = *scene;
    let config = &opts.config;
    let image = first + j as u64;
    let instances = plan.instances(chosen, |slot| models.extents[models.get(&chosen[slot])]);
    let noise = opts.noise.model(&config.noise);
    let intrinsics = config.intrinsics();
    let depth = DepthSource::new(&frame.depth, frame.width, intrinsics.fx, noise, opts.seed, image);
    let mut out = ImageOutput::default();
    out.skipped[SkipReason::Unplaced as usize] = plan.unplaced as u64;
    let samples = extract_frame(
        &frame,
        &depth,
        &intrinsics,
        &instances,
        config,
        opts.seed,
        image,
        opts.segmentation,
    );
    for (n, r) in samples.into_iter().enumerate() {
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
                model_id: &scene.plan.model(&chosen[o.slot]).model_id,
            })
            .collect();
        let dir = image_folder(&opts.out, k);
        write_image_files(&dir, &image_stem(j as u64), &frame, &depth.image(), &lines)?;
    }
    Ok(out)
}

/// Writes the shard's files (sidecar, shard, checksum record).
fn write_file(scene: &FileScene, f: Finished) -> Result<FileOutcome, DatasetError> {
    let Finished { k, first, images, acc } = f;
    let info = ShardInfo {
        file_index: k,
        first_image: first,
        images,
        skipped: acc.skipped.clone(),
        build_id: scene.build_id.to_string(),
    };
    write_shard_files(&scene.opts.out, info, &acc.columns, &acc.sidecar)?;
    Ok(FileOutcome { images, samples: acc.columns.len() as u64, skipped: acc.skipped })
}
