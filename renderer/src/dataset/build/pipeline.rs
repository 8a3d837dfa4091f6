//! One shard file: place the objects of its images, render them on a
//! thread of its own, extract the samples of each frame on rayon, fold
//! them in image order and write the sidecar and the shard.
//!
//! Frames go from the render thread to the extraction through a bounded
//! channel of [`FRAMES_IN_FLIGHT`] frames (memory stays bounded; the
//! renderer waits when extraction lags). Extraction runs in the calling
//! thread's rayon pool, which the calling thread joins, so a one-thread
//! pool cannot deadlock.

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
use rayon::iter::{IntoParallelIterator, ParallelBridge, ParallelIterator};
use std::sync::{mpsc, Mutex, PoisonError};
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

/// The run's progress bar and what it has counted before this file.
pub(super) struct Progress<'a> {
    pub bar: &'a ProgressBar,
    pub samples_before: u64,
    pub run_start: Instant,
}

/// Builds shard file `k`.
pub(super) fn build_file(
    scene: &FileScene,
    k: usize,
    renderer: &mut DepthRenderer,
    progress: &Progress,
) -> Result<FileOutcome, DatasetError> {
    let FileScene { plan, opts, models, .. } = *scene;
    let images = plan.images_of(k);
    let first = images.start;
    let plans: Vec<(Vec<ModelKey>, ImagePlan)> = images
        .into_par_iter()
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
    let requests = frame_requests(scene, first, &plans);
    let most = plans.len() * opts.objects_per_image.1 as usize;
    let seg_points = if opts.segmentation { opts.config.detector_mask.points } else { 0 };
    let acc =
        Accumulator::new(opts.config.instance.points, seg_points, most, progress.samples_before);
    let folder = Mutex::new(Folder { acc, ready: (0..plans.len()).map(|_| None).collect() });
    let process = |j: usize, frame: Frame| process_frame(scene, k, first, j, &plans[j], frame);

    let (tx, rx) = mpsc::sync_channel::<(usize, Frame)>(FRAMES_IN_FLIGHT);
    let outputs = Outputs { nocs: opts.keep_images, color: opts.keep_images };
    let rendered = std::thread::scope(|threads| {
        let render = threads.spawn(move || {
            renderer.render_batch(&requests, outputs, |j, frame| {
                tx.send((j, frame)).map_err(|_| {
                    DatasetError::Options("the sample extraction stopped early".into())
                })
            })
        });
        rx.into_iter().par_bridge().for_each(|(j, frame)| {
            let out = process(j, frame);
            progress.bar.inc(1);
            let mut f = folder.lock().unwrap_or_else(PoisonError::into_inner);
            f.ready[j] = Some(out);
            f.fold(plan, progress);
        });
        render.join()
    });
    match rendered {
        Ok(r) => r?,
        Err(_) => return Err(DatasetError::Options("the render thread panicked".into())),
    };
    let Folder { acc, ready } = folder.into_inner().unwrap_or_else(PoisonError::into_inner);
    if let Some(Some(Err(e))) = ready.into_iter().nth(acc.next) {
        return Err(e);
    }
    if acc.next != plans.len() {
        return Err(DatasetError::Options(format!(
            "file {k}: only {} of {} images were processed",
            acc.next,
            plans.len()
        )));
    }
    write_file(scene, k, first, plans.len() as u64, acc)
}

/// Finished images waiting to be folded, and the fold so far.
struct Folder {
    acc: Accumulator,
    /// Image j's output once extracted (taken when folded).
    ready: Vec<Option<Result<ImageOutput, DatasetError>>>,
}

impl Folder {
    /// Folds the finished images that come next in image order; stops at
    /// the first missing or failed one.
    fn fold(&mut self, plan: &Plan, progress: &Progress) {
        while let Some(slot) = self.ready.get_mut(self.acc.next) {
            match slot.take() {
                Some(Ok(out)) => self.acc.add(plan, out),
                Some(Err(e)) => {
                    *slot = Some(Err(e));
                    return;
                }
                None => return,
            }
            let secs = progress.run_start.elapsed().as_secs_f64().max(1e-9);
            progress.bar.set_message(format!(
                "{} instances, {:.0} instances/s,",
                self.acc.total_samples,
                self.acc.total_samples as f64 / secs
            ));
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
fn write_file(
    scene: &FileScene,
    k: usize,
    first: u64,
    images: u64,
    acc: Accumulator,
) -> Result<FileOutcome, DatasetError> {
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
