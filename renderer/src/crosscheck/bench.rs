//! `sarnet bench render --vs-blender`: the same scenes rendered by sarnet's
//! wgpu renderer and by Blender Cycles in one run; images per second of
//! each and their ratio.
//!
//! The scenes: 640x480 ("real" intrinsics), one to three procedural objects
//! of all six categories (about 20k triangles each) on a support plane,
//! seeded poses. Ours: after a warm-up, every scene rendered as one batch
//! (depth + mask, read back), `repeats` times. Blender: Cycles at one sample
//! per pixel with the cross-check's settings; its rate counts the
//! `render` step of each scene (Cycles plus its EXR write), without Python
//! start-up, mesh import or file conversion, which the wall-clock figure
//! includes.

use super::blender::Blender;
use super::compare::{compare, DepthMap, Thresholds};
use super::prepare::MeshWriter;
use super::run::CrosscheckError;
use crate::bench::{peak_rss_mb, random_rotation};
use crate::camera::Intrinsics;
use crate::gpu::{DepthRenderer, FrameRequest, Outputs, RenderError};
use crate::scene::{plane_mesh, CameraSpec, LoadedScene, Plane, Scene, SceneObject};
use crate::Category;

use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Figures printed by the benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct VsBlender {
    pub scenes: usize,
    pub width: u32,
    pub height: u32,
    pub triangles_per_image_mean: f64,
    pub adapter: String,
    pub sarnet_images_per_second: f64,
    pub sarnet_frames_timed: usize,
    pub blender_images_per_second: f64,
    /// Blender including Python and bpy start-up, scene building and file
    /// conversion: scenes / process wall time.
    pub blender_images_per_second_wall: f64,
    pub blender_startup_s: f64,
    /// sarnet_images_per_second / blender_images_per_second.
    pub ratio: f64,
    /// The smallest mask IoU between the two renders of a scene (a check
    /// that both rendered the same scenes).
    pub min_mask_iou: f64,
    pub blender: String,
    pub cpu_threads: usize,
    pub peak_rss_mb: f64,
}

/// `n` seeded benchmark scenes.
pub fn bench_scenes(n: usize, seed: u64) -> Vec<Scene> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let offsets = [[-0.11, -0.02], [0.11, -0.02], [0.0, 0.05]];
    (0..n)
        .map(|i| {
            let count = 1 + i % 3;
            let objects = (0..count)
                .map(|j| {
                    let category = Category::ALL[(i + j) % 6];
                    let rotation = random_rotation(&mut rng, 2.0);
                    let off = if count == 1 { [0.0, 0.0] } else { offsets[j] };
                    SceneObject {
                        mesh: format!("procedural:{}:{}", category.name(), (i / 6) as u64),
                        category,
                        nocs_scale: 0.2,
                        rotation,
                        translation: [
                            off[0] + rng.random_range(-0.02..0.02),
                            off[1] + rng.random_range(-0.02..0.02),
                            rng.random_range(0.65..0.8),
                        ],
                        up_axis: Default::default(),
                    }
                })
                .collect();
            Scene {
                camera: CameraSpec::Preset { preset: "real".into() },
                objects,
                plane: Some(Plane {
                    point: [0.0, 0.15, 0.8],
                    normal: [0.0, -1.0, -0.2],
                    size: 20.0,
                }),
            }
        })
        .collect()
}

/// Renders `n` scenes with both renderers (work files under `work`) and
/// returns the figures; ours is timed over `repeats` batches.
pub fn bench_vs_blender(
    n: usize,
    repeats: usize,
    blender: &Blender,
    work: &Path,
) -> Result<VsBlender, CrosscheckError> {
    let scenes = bench_scenes(n.max(1), 11);
    let mut renderer = DepthRenderer::new()?;
    let loaded: Vec<LoadedScene> = scenes
        .iter()
        .map(|s| LoadedScene::load(s.clone(), work, &work.join("bench_scene.json")))
        .collect::<Result<_, _>>()?;
    let k: Intrinsics = loaded[0].intrinsics;

    // Our side: every scene's meshes on the GPU once, then timed batches.
    let gpu: Vec<Vec<_>> = loaded
        .iter()
        .map(|l| {
            l.meshes
                .iter()
                .zip(&l.closed)
                .map(
                    |(m, &closed)| {
                        if closed {
                            renderer.upload_closed(m)
                        } else {
                            renderer.upload(m)
                        }
                    },
                )
                .collect()
        })
        .collect();
    let planes: Vec<_> = scenes
        .iter()
        .map(|s| s.plane.as_ref().map(|p| renderer.upload(&plane_mesh(p.point, p.normal, p.size))))
        .collect();
    let requests: Vec<FrameRequest> = loaded
        .iter()
        .enumerate()
        .map(|(i, l)| l.frame_request(&gpu[i], planes[i].as_ref(), false))
        .collect();
    let triangles: u64 =
        requests.iter().flat_map(|r| r.items.iter().map(|i| u64::from(i.mesh.triangles()))).sum();
    let mut ours = Vec::with_capacity(requests.len());
    renderer.render_batch(&requests, Outputs::default(), |_, f| {
        ours.push(f);
        Ok::<(), RenderError>(())
    })?;
    let repeats = repeats.max(1);
    let start = Instant::now();
    for _ in 0..repeats {
        renderer.render_batch(&requests, Outputs::default(), |_, _| Ok::<(), RenderError>(()))?;
    }
    let sarnet_s = start.elapsed().as_secs_f64();

    // Blender's side: the same scenes, procedural meshes as OBJ files.
    let mut writer = MeshWriter::new(&work.join("meshes"));
    let mut jobs = Vec::new();
    for (i, s) in scenes.iter().enumerate() {
        let rewritten = writer
            .rewrite(s, work)
            .map_err(|message| CrosscheckError::Invalid { path: work.to_path_buf(), message })?;
        let path = work.join(format!("scene_{i:02}.json"));
        let json = serde_json::to_string_pretty(&rewritten).map_err(std::io::Error::other)?;
        crate::atomic_file::write_bytes_atomic(&path, json.as_bytes())?;
        jobs.push(super::blender::BlenderJob {
            scene: path,
            out: work.join(format!("blender_{i:02}")),
        });
    }
    let summary = blender.render(&jobs, work, 0)?;
    let blender_render_s: f64 = summary.jobs.iter().map(|j| j.seconds.render).sum();

    let mut min_iou = 1.0f64;
    for (f, job) in ours.iter().zip(&jobs) {
        let a = DepthMap {
            width: f.width,
            height: f.height,
            depth: f.depth.clone(),
            mask: Some(f.mask.clone()),
        };
        let b = DepthMap::read(&job.out.join("depth.exr"), Some(&job.out.join("mask.png")))?;
        let c = compare(&a, &b, Thresholds::default())
            .map_err(|message| CrosscheckError::Invalid { path: job.out.clone(), message })?;
        min_iou = min_iou.min(c.report.mask_iou);
    }
    let sarnet_ips = (requests.len() * repeats) as f64 / sarnet_s;
    let blender_ips = jobs.len() as f64 / blender_render_s;
    Ok(VsBlender {
        scenes: requests.len(),
        width: k.width,
        height: k.height,
        triangles_per_image_mean: triangles as f64 / requests.len() as f64,
        adapter: renderer.context().describe(),
        sarnet_images_per_second: sarnet_ips,
        sarnet_frames_timed: requests.len() * repeats,
        blender_images_per_second: blender_ips,
        blender_images_per_second_wall: jobs.len() as f64 / summary.process_s,
        blender_startup_s: summary.startup_s,
        ratio: sarnet_ips / blender_ips,
        min_mask_iou: min_iou,
        blender: summary.blender,
        cpu_threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        peak_rss_mb: peak_rss_mb(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_scenes_are_valid_and_cover_all_categories() {
        let scenes = bench_scenes(20, 11);
        assert_eq!(scenes.len(), 20);
        let mut seen = std::collections::HashSet::new();
        for s in &scenes {
            s.validate().unwrap();
            seen.extend(s.objects.iter().map(|o| o.category));
        }
        assert_eq!(seen.len(), 6);
        assert_eq!(bench_scenes(3, 11), bench_scenes(3, 11));
    }
}
