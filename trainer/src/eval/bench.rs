//! `sarnet bench predict`: milliseconds per instance of each stage of the paper's inference
//! pipeline on the CPU (or another backend), on a synthetic depth frame: a 10 cm sphere
//! 60 cm away in front of a table plane, its mask 3 px loose as a detector's, 640 × 480 at
//! the `camera` intrinsics. The networks carry the reference initialisation (their timings
//! do not depend on the weights).

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use sarnet_renderer::camera::Intrinsics;
use sarnet_renderer::normalisation::Normalisation;

use super::gap_cut::{gap_cut_inliers, GAP_RATIO};
use super::observation::{back_project_instance, DepthAndMask};
use super::outlier_filter::{statistical_inliers, OUTLIER_NEIGHBOURS, OUTLIER_STD_RATIO};
use super::predict::estimate_one;
use super::purify::keep;
use crate::model::error::{Error, Result};
use crate::model::storage::NamedF32;
use crate::model::{predict, Backend, HostInput, HostWeights};
use crate::segmenter::{logits, object_mask, PoolDraws, SegWeights};

/// The stages timed, in pipeline order.
pub const STAGES: [&str; 5] = ["backproject", "segmenter", "outlier_filter", "sarnet", "pose"];

/// What `bench predict` prints.
#[derive(Debug, Clone, Serialize)]
pub struct PredictBench {
    /// Points back-projected from the mask (the segmenter's input).
    pub points: usize,
    /// Timed runs (after one warm-up run).
    pub runs: usize,
    /// Points the segmenter and the gap cut kept, and the filter kept, in the last run.
    pub points_kept: [usize; 2],
    /// Median milliseconds of each stage, and of the whole pipeline (`total`).
    pub ms_per_instance: BTreeMap<String, f64>,
    pub backend: Backend,
    /// The two networks' inputs of the last run, for `--vs-torch` (f32 tensors:
    /// `seg_points` [1, N, 3], `category` [1], `pool_index_1` [N/4], `pool_index_2` [N/16],
    /// `sarnet_points` [1, M, 3], `template` [36, 3]).
    #[serde(skip)]
    pub network_inputs: Vec<NamedF32>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs the pipeline `runs + 1` times on `backend`, the first untimed.
pub fn bench_predict(points: usize, runs: usize, backend: Backend) -> Result<PredictBench> {
    if runs == 0 {
        return Err(Error::Invalid("--runs must be at least 1".into()));
    }
    crate::segmenter::graph::check_point_count(points)
        .map_err(|m| Error::Invalid(format!("--points: {m}")))?;
    let cam = Intrinsics::preset("camera").expect("the camera preset exists");
    let (w, h) = (cam.width as usize, cam.height as usize);
    let (centre, radius, table) = (Vector3::new(0.0, 0.02, 0.6), 0.05, 0.8);
    let mut depth = vec![table as f32; w * h];
    let mut mask = vec![0u16; w * h];
    for v in 0..h {
        for u in 0..w {
            let ray = Vector3::new((u as f64 - cam.cx) / cam.fx, (v as f64 - cam.cy) / cam.fy, 1.0);
            // Ray–sphere: |t·ray − c|² = r².
            let (a, b) = (ray.norm_squared(), -2.0 * ray.dot(&centre));
            let c = centre.norm_squared() - radius * radius;
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                depth[v * w + u] = ((-b - disc.sqrt()) / (2.0 * a)) as f32;
                mask[v * w + u] = 1;
            }
        }
    }
    // Loose by 3 px, as a detector's mask: table pixels come in.
    let inside = mask.clone();
    for v in 3..h - 3 {
        for u in 3..w - 3 {
            if (0..7).any(|dv| (0..7).any(|du| inside[(v + dv - 3) * w + u + du - 3] == 1)) {
                mask[v * w + u] = 1;
            }
        }
    }
    let image = DepthAndMask { width: w, height: h, depth_m: &depth, mask: &mask };
    let device = backend.device()?;
    let sarnet = HostWeights::reference_init(0).to_model(&device);
    let segmenter = SegWeights::reference_init(0).to_model(&device);
    let template: Vec<[f32; 3]> = (0..36)
        .map(|i| {
            let t = i as f32 * 0.7;
            [0.3 * t.cos(), (i as f32 / 35.0) - 0.5, 0.3 * t.sin()]
        })
        .collect();
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); STAGES.len() + 1];
    let mut kept = [0usize; 2];
    let mut network_inputs = Vec::new();
    for run in 0..=runs {
        let mut rng = ChaCha8Rng::seed_from_u64(run as u64);
        let mut t = Instant::now();
        let mut lap = |k: usize, t: &mut Instant| {
            if run > 0 {
                times[k].push(t.elapsed().as_secs_f64() * 1000.0);
            }
            *t = Instant::now();
        };
        let bp = back_project_instance(&image, 1, &cam, points, &mut rng)
            .map_err(|e| Error::Invalid(e.to_string()))?;
        lap(0, &mut t);
        let seg = Normalisation::fit(&bp.cloud_gl).expect("a sphere's points");
        let cloud = seg.normalise_all(&bp.cloud_gl);
        let flat: Vec<f32> =
            cloud.iter().flat_map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect();
        let draws = PoolDraws::seeded(points, run as u64);
        let l = logits(&segmenter, &flat, points, &[5], &draws);
        let object = object_mask(&l, 5);
        // An untrained segmenter keeps an arbitrary share; keep at least the mask's half so
        // the later stages see a realistic count.
        let mut cloud = keep(cloud, &object);
        if cloud.len() < points / 2 {
            cloud = seg.normalise_all(&bp.cloud_gl);
        }
        let inliers = gap_cut_inliers(&cloud, GAP_RATIO);
        let cloud = keep(cloud, &inliers);
        kept[0] = cloud.len();
        lap(1, &mut t);
        let inliers = statistical_inliers(&cloud, OUTLIER_NEIGHBOURS, OUTLIER_STD_RATIO);
        let cloud = keep(cloud, &inliers);
        kept[1] = cloud.len();
        lap(2, &mut t);
        let obs = Normalisation::fit(&cloud).expect("points left");
        let input = HostInput {
            batch: 1,
            points_per_sample: cloud.len(),
            points: obs
                .normalise_all(&cloud)
                .iter()
                .flat_map(|p| [p.x as f32, p.y as f32, p.z as f32])
                .collect(),
            template: template.iter().flatten().copied().collect(),
            categories: vec![5],
        };
        let out = predict(&sarnet, &input);
        lap(3, &mut t);
        if run == runs {
            let rows = |r: &[usize]| r.iter().map(|&i| i as f32).collect::<Vec<_>>();
            let m = input.points_per_sample;
            network_inputs = vec![
                ("seg_points".into(), vec![1, points, 3], flat.clone()),
                ("category".into(), vec![1], vec![5.0]),
                ("pool_index_1".into(), vec![draws.first.len()], rows(&draws.first)),
                ("pool_index_2".into(), vec![draws.second.len()], rows(&draws.second)),
                ("sarnet_points".into(), vec![1, m, 3], input.points.clone()),
                ("template".into(), vec![36, 3], input.template.clone()),
            ];
        }
        let _ = estimate_one(&input, &out, &obs, &seg, &mut rng);
        lap(4, &mut t);
    }
    for r in 0..runs {
        let total = (0..STAGES.len()).map(|k| times[k][r]).sum();
        times[STAGES.len()].push(total);
    }
    let mut ms = BTreeMap::new();
    for (k, name) in STAGES.iter().chain(&["total"]).enumerate() {
        ms.insert(name.to_string(), median(times[k].clone()));
    }
    Ok(PredictBench {
        points,
        runs,
        points_kept: kept,
        ms_per_instance: ms,
        backend,
        network_inputs,
    })
}
