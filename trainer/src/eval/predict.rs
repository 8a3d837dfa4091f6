//! `sarnet predict`: pose and size of one instance of a depth image, from
//! the image files ([`predict_files`]) or from decoded images
//! ([`predict_depth_instance`]).

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::instance::{to_rows, Rows4};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use sarnet_renderer::camera::Intrinsics;
use sarnet_renderer::dataset::format::template::read_template_folder;
use sarnet_renderer::sensor_images::{read_color, read_depth_m, read_mask};
use sarnet_renderer::Category;

use super::observation::{back_project_instance, DepthAndMask, ObservationError, MIN_PIXELS};
use super::overlay::{BoxStyle, Picture};
use super::purify::{purify, PointsKept, Purifier};
use crate::model::architecture::TEMPLATE_POINTS;
use crate::model::error::{Error, Result};
use crate::model::{load_model, predict, Backend, HostInput, HostOutput, SarNet};
use crate::pose::{estimate_pose, InstanceOutputs, PoseEstimate, RotationSource};
use crate::segmenter::load_segmenter;
use sarnet_renderer::normalisation::Normalisation;

/// What `sarnet predict` writes to `pose.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// Category name.
    pub category: &'static str,
    /// Mask id of the instance.
    pub instance_id: u16,
    /// Object to OpenCV camera, unit-scale rotation, metres (row-major 4x4).
    pub pose_cv: Rows4,
    /// Extents along the object x, y, z axes, metres.
    pub size_m: [f64; 3],
    /// How the rotation was found.
    pub rotation_source: RotationSource,
    /// Distinct valid pixels of the instance.
    pub valid_pixels: usize,
    /// Points fed to the network (after purification).
    pub points: usize,
    /// Points left after each stage: back-projected from the mask, labelled "the object" by
    /// the segmenter, kept by the outlier filter (`null` for a stage that did not run).
    pub points_kept: PointsKept,
    /// Mask bounding box `[row_min, col_min, row_max, col_max]`.
    pub bbox: [usize; 4],
    /// Seed of the point subset and RANSAC.
    pub seed: u64,
}

/// Most points `sarnet predict` feeds the network (the reference uses 2048).
pub const MAX_PREDICT_POINTS: usize = 65_536;

/// What `sarnet predict` is asked.
#[derive(Debug, Clone)]
pub struct PredictRequest {
    /// Model file.
    pub model: PathBuf,
    /// Depth image (EXR, 16-bit PNG in mm or NOCS CAMERA RGB PNG).
    pub depth: PathBuf,
    /// Instance mask PNG.
    pub mask: PathBuf,
    /// Instance id in the mask.
    pub instance: u16,
    pub category: Category,
    pub intrinsics: Intrinsics,
    /// Colour image for the overlay; default the depth image.
    pub color: Option<PathBuf>,
    /// Template folder; default the model's run folder.
    pub templates: Option<PathBuf>,
    /// Points back-projected from the mask (the reference uses 2048).
    pub points: usize,
    pub seed: u64,
    /// 3D-GCN segmenter file purifying the mask's points, if any.
    pub segmenter: Option<PathBuf>,
    /// Whether the gap cut runs on the segmenter's output.
    pub gap_cut: bool,
    /// Whether the statistical outlier filter runs.
    pub outlier_filter: bool,
    /// `pose.json` to write.
    pub out: PathBuf,
    /// Overlay PNG to write.
    pub overlay: Option<PathBuf>,
    pub backend: Backend,
}

/// Reads the images and the templates, predicts, writes `pose.json` (and
/// the overlay). Every error names the file.
pub fn predict_files(req: &PredictRequest) -> anyhow::Result<Prediction> {
    if !(MIN_PIXELS..=MAX_PREDICT_POINTS).contains(&req.points) {
        bail!("--points must be between {MIN_PIXELS} and {MAX_PREDICT_POINTS}, got {}", req.points);
    }
    let k = req.intrinsics;
    // Every image must have the camera's size, checked from its header
    // before anything is decoded.
    let size = Some((k.width, k.height));
    let camera = || {
        format!(
            "the intrinsics are for {}x{} images (give width,height,fx,fy,cx,cy for another \
             camera)",
            k.width, k.height
        )
    };
    let depth = read_depth_m(&req.depth, size).with_context(camera)?;
    let (w, h) = (depth.width, depth.height);
    let mask = read_mask(&req.mask, size).with_context(camera)?;
    let template_dir = match &req.templates {
        Some(d) => d.clone(),
        None => req.model.parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    let templates = read_template_folder(&template_dir, TEMPLATE_POINTS)
        .context("reading templates (pass --templates with the training set's folder)")?;
    let template: &[[f32; 3]; TEMPLATE_POINTS] = templates
        .get(&req.category)
        .and_then(|t| t.as_slice().try_into().ok())
        .with_context(|| {
            format!(
                "{}: no {} template of {TEMPLATE_POINTS} points",
                template_dir.display(),
                req.category
            )
        })?;
    let device = req.backend.device()?;
    let model = load_model(&req.model)?.to_model(&device);
    let segmenter = match &req.segmenter {
        Some(path) => {
            let file = load_segmenter(path)?;
            file.check_category(req.category, path)?;
            Some(file.weights.to_model(&device))
        }
        None => None,
    };
    let purifier = Purifier {
        segmenter: segmenter.as_ref().map(|net| (net, req.seed)),
        gap_cut: req.gap_cut,
        outlier_filter: req.outlier_filter,
    };
    let image = DepthAndMask {
        width: w as usize,
        height: h as usize,
        depth_m: &depth.values,
        mask: &mask.values,
    };
    let (prediction, estimate) = predict_depth_instance(
        &model,
        template,
        req.category.index(),
        &image,
        req.instance,
        &k,
        req.points,
        req.seed,
        &purifier,
    )
    .with_context(|| format!("{} / {}", req.depth.display(), req.mask.display()))?;
    let json = serde_json::to_string_pretty(&prediction)?;
    sarnet_renderer::atomic_file::write_bytes_atomic(&req.out, json.as_bytes())?;
    if let Some(path) = &req.overlay {
        let mut picture = match &req.color {
            Some(c) => {
                let rgb = read_color(c, size).with_context(camera)?;
                Picture { width: w, height: h, rgb: rgb.values }
            }
            None => {
                Picture::from_depth_masked(w, h, &depth.values, |i| mask.values[i] == req.instance)
            }
        };
        picture.draw_pose(&k, &estimate.pose_cv(), &estimate.size_m, BoxStyle::Prediction);
        picture.write_png(path)?;
    }
    Ok(prediction)
}

/// The pose of the single instance of `input` from the network's output `out` (test mode),
/// with the two normalisation frames of its cloud; None when the output is not finite.
pub fn estimate_one<R: rand::Rng + ?Sized>(
    input: &HostInput,
    out: &HostOutput,
    obs: &Normalisation,
    seg: &Normalisation,
    rng: &mut R,
) -> Option<PoseEstimate> {
    let v3 = |s: &[f32]| -> Vec<Vector3<f64>> {
        s.chunks_exact(3).map(|p| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect()
    };
    let (k, sa, votes) = (v3(&input.template), v3(&out.sa), v3(&out.oc));
    let size = Vector3::new(out.os[0] as f64, out.os[1] as f64, out.os[2] as f64);
    estimate_pose(&InstanceOutputs { template: &k, sa: &sa, votes: &votes, size }, obs, seg, rng)
}

/// Predicts instance `id` of category `category` (0..=5) with `template` (36 points).
/// `points` are back-projected from the mask (the reference uses 2048), then purified by
/// `purifier`; what is left is the network input.
#[allow(clippy::too_many_arguments)]
pub fn predict_depth_instance(
    model: &SarNet,
    template: &[[f32; 3]; 36],
    category: usize,
    image: &DepthAndMask<'_>,
    id: u16,
    camera: &Intrinsics,
    points: usize,
    seed: u64,
    purifier: &Purifier<'_>,
) -> Result<(Prediction, PoseEstimate)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let back_projected = back_project_instance(image, id, camera, points, &mut rng)
        .map_err(|e: ObservationError| Error::Invalid(e.to_string()))?;
    let (cloud, points_kept) = purify(back_projected, category, purifier)
        .map_err(|e| Error::Invalid(format!("instance {id}: {e}")))?;
    let input = HostInput {
        batch: 1,
        points_per_sample: cloud.points.len(),
        points: cloud.points.iter().flat_map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect(),
        template: template.iter().flatten().copied().collect(),
        categories: vec![category],
    };
    let out = predict(model, &input);
    let estimate = estimate_one(&input, &out, &cloud.obs, &cloud.seg, &mut rng)
        .ok_or_else(|| Error::Invalid("the network output is not finite".into()))?;
    let (r0, c0, r1, c1) = cloud.bbox;
    Ok((
        Prediction {
            category: Category::from_index(category).map_or("unknown", Category::name),
            instance_id: id,
            pose_cv: to_rows(&estimate.pose_cv()),
            size_m: estimate.size_m.into(),
            rotation_source: estimate.rotation_source,
            valid_pixels: cloud.valid_pixels,
            points: cloud.points.len(),
            points_kept,
            bbox: [r0, c0, r1, c1],
            seed,
        },
        estimate,
    ))
}
