//! `sarnet bench render --vs-blender`: the same scenes rendered by sarnet's
//! wgpu renderer and by Blender Cycles in one run; images per second of
//! each and their ratio, per case group.
//!
//! Every scene is 640x480 ("real" intrinsics), one to three objects on a
//! support plane, seeded poses. The groups ([`Group`]):
//!
//! * `procedural`: 20 scenes of procedural objects of all six categories
//!   (about 20k triangles each), unchanged from the first version of this
//!   benchmark so its figure stays comparable;
//! * `file_meshes`: 12 scenes of the fixture meshes ([`crate::bench_meshes::FIXTURE_MESHES`]),
//!   loaded as a build or `sarnet render` loads them (under the triangle
//!   budget, so every face; back faces culled where detected closed);
//! * `heavy`: 8 scenes of the heavy meshes (the fixtures of
//!   [`crate::bench_meshes::HEAVY_FIXTURES`] Loop-subdivided to 110k-262k triangles), written as
//!   OBJ files. sarnet loads those files as its loader does, simplified
//!   within the default bound (0.05 mm at the drawn scale): that is what a
//!   user gets. Blender imports the same files with every face (it has no
//!   simplification). Fewer scenes than the others keep the run short on
//!   two cores.
//!
//! Ours: the meshes uploaded (per scene for `procedural`, as this benchmark
//! always did; each distinct mesh once for the mesh groups, as a build does),
//! then after a warm-up the group's scenes rendered `repeats` times over
//! (depth + mask, read back): once on one renderer, once split between the
//! renderers of [`renderers_for`] (on lavapipe one per core, at most two),
//! each on its own thread; the rate and the ratio are the latter's, and both
//! are printed. Blender: one process per group, Cycles at one sample per pixel
//! with the cross-check's settings; its rate counts the `render` step of
//! each scene (Cycles plus its EXR write), without Python start-up, mesh
//! import or file conversion, which the wall-clock figure includes. The
//! mask IoU of the two renders of each scene checks that both drew the same
//! scene (simplified meshes: expect at least 0.99).

use super::blender::{Blender, BlenderJob};
use super::compare::{compare, DepthMap, Thresholds};
use super::prepare::MeshWriter;
use super::run::CrosscheckError;
use crate::bench::peak_rss_mb;
use crate::frame::Frame;
use crate::gpu::{
    renderers_for, DepthRenderer, DrawItem, FrameRequest, GpuMesh, Outputs, RenderError,
};
use crate::scene::{model_matrix, plane_mesh, LoadedScene, Scene};

use serde::Serialize;
use std::path::Path;
use std::time::Instant;

mod scenes;
pub use scenes::{bench_scenes, mesh_scenes};
use scenes::{fixture_list, write_heavy, PLANE};

/// A case group of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Group {
    Procedural,
    FileMeshes,
    Heavy,
}

impl Group {
    pub const ALL: [Group; 3] = [Group::Procedural, Group::FileMeshes, Group::Heavy];

    pub fn name(self) -> &'static str {
        match self {
            Group::Procedural => "procedural",
            Group::FileMeshes => "file_meshes",
            Group::Heavy => "heavy",
        }
    }

    /// Scenes rendered by both renderers.
    pub fn scenes(self) -> usize {
        match self {
            Group::Procedural => 20,
            Group::FileMeshes => 12,
            Group::Heavy => 8,
        }
    }

    /// Whether the group needs the fixture meshes.
    pub fn needs_fixtures(self) -> bool {
        self != Group::Procedural
    }
}

impl std::str::FromStr for Group {
    type Err = String;
    fn from_str(s: &str) -> Result<Group, String> {
        Group::ALL
            .into_iter()
            .find(|g| g.name() == s)
            .ok_or_else(|| format!("unknown group '{s}' (procedural, file_meshes, heavy)"))
    }
}

impl std::fmt::Display for Group {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Figures of one case group.
#[derive(Debug, Clone, Serialize)]
pub struct GroupFigures {
    pub group: String,
    pub scenes: usize,
    /// Triangles drawn by sarnet per image (objects and plane), mean over the scenes.
    pub triangles_per_image_mean: f64,
    /// Triangles of the meshes as loaded before simplification (what Blender draws).
    pub triangles_per_image_original_mean: f64,
    /// With every renderer of `sarnet_renderers` drawing its share of the frames at once.
    pub sarnet_images_per_second: f64,
    /// Renderers (devices, each on its own thread) the frames were split between.
    pub sarnet_renderers: usize,
    /// The same frames on one renderer.
    pub sarnet_images_per_second_one_renderer: f64,
    pub sarnet_frames_timed: usize,
    pub blender_images_per_second: f64,
    /// Blender including Python and bpy start-up, scene building, mesh import
    /// and file conversion: scenes / process wall time.
    pub blender_images_per_second_wall: f64,
    pub blender_startup_s: f64,
    /// sarnet_images_per_second / blender_images_per_second.
    pub ratio: f64,
    /// The smallest mask IoU between the two renders of a scene (a check
    /// that both rendered the same scenes).
    pub min_mask_iou: f64,
    pub mean_mask_iou: f64,
    /// Meshes sarnet simplified at load: the largest measured deviation from the
    /// original surface and the bound, mm at the drawn scale (None: none simplified).
    pub simplify_max_error_mm: Option<f64>,
    pub simplify_bound_mm: Option<f64>,
}

/// Figures printed by the benchmark. The top-level group fields are the
/// `procedural` group's (as the benchmark printed before it had groups), absent when
/// that group is not run.
#[derive(Debug, Clone, Serialize)]
pub struct VsBlender {
    #[serde(flatten)]
    pub procedural: Option<GroupFigures>,
    pub groups: Vec<GroupFigures>,
    pub width: u32,
    pub height: u32,
    pub adapter: String,
    pub blender: String,
    pub cpu_threads: usize,
    pub peak_rss_mb: f64,
}

/// Each group's meshes uploaded to one renderer: per scene for `procedural`, all at once
/// (one loaded scene) for the mesh groups.
type Uploads = Vec<Vec<GpuMesh>>;

/// The frame requests of a group's scenes on one renderer, and the triangles of the meshes as
/// loaded before simplification.
fn group_requests<'a>(
    group: Group,
    scenes: &[Scene],
    loaded: &[LoadedScene],
    gpu: &'a Uploads,
    plane: &'a GpuMesh,
    work: &Path,
) -> Result<(Vec<FrameRequest<'a>>, u64), CrosscheckError> {
    let mut requests: Vec<FrameRequest> = Vec::new();
    let mut triangles_before = 0u64;
    if group == Group::Procedural {
        for (l, meshes) in loaded.iter().zip(gpu) {
            let r = l.frame_request(meshes, Some(plane), false);
            triangles_before += r.items.iter().map(|d| u64::from(d.mesh.triangles())).sum::<u64>();
            requests.push(r);
        }
        return Ok((requests, triangles_before));
    }
    let (group_meshes, meshes) = (&loaded[0], &gpu[0]);
    let mut objects = group_meshes.objects.iter();
    for s in scenes {
        let mut items: Vec<DrawItem> = Vec::new();
        for (k, o) in s.objects.iter().enumerate() {
            let index = objects.next().expect("one loaded object per scene object").mesh_index;
            triangles_before += group_meshes.simplified[index]
                .map_or(group_meshes.meshes[index].indices.len(), |r| r.triangles_before)
                as u64;
            items.push(DrawItem {
                mesh: &meshes[index],
                model: model_matrix(&o.rotation, o.nocs_scale, &o.translation),
                mask_id: (k + 1) as u8,
                nocs: false,
            });
        }
        triangles_before += u64::from(plane.triangles());
        items.push(DrawItem::scenery(plane));
        let k = s
            .camera
            .intrinsics()
            .map_err(|message| CrosscheckError::Invalid { path: work.to_path_buf(), message })?;
        requests.push(FrameRequest { intrinsics: k, items, shading: None });
    }
    Ok((requests, triangles_before))
}

/// Renders `frames` frames, cycling through each renderer's `requests` (the same scenes on
/// every renderer), split between the renderers, each on its own thread and in one call
/// (so its passes overlap); returns the wall time.
fn render_shared(
    renderers: &mut [DepthRenderer],
    requests: &[Vec<FrameRequest>],
    frames: usize,
) -> Result<f64, RenderError> {
    let parts = renderers.len();
    let start = Instant::now();
    std::thread::scope(|scope| {
        let threads: Vec<_> = renderers
            .iter_mut()
            .zip(requests)
            .enumerate()
            .map(|(r, (renderer, own))| {
                let share: Vec<FrameRequest> = (r * frames / parts..(r + 1) * frames / parts)
                    .map(|i| own[i % own.len()].clone())
                    .collect();
                scope
                    .spawn(move || renderer.render_batch(&share, Outputs::default(), |_, _| Ok(())))
            })
            .collect();
        threads.into_iter().try_for_each(|t| t.join().expect("a render thread panicked").map(drop))
    })?;
    Ok(start.elapsed().as_secs_f64())
}

/// Renders one group's scenes with both renderers (work files under `work`). Ours is timed on
/// one renderer and on all of `renderers` (see [`renderers_for`]).
fn run_group(
    group: Group,
    scenes: &[Scene],
    repeats: usize,
    renderers: &mut [DepthRenderer],
    blender: &Blender,
    work: &Path,
) -> Result<(GroupFigures, String), CrosscheckError> {
    let work = work.join(group.name());
    std::fs::create_dir_all(&work)?;
    // The plane is the same in every scene: one upload.
    assert!(scenes.iter().all(|s| s.plane == Some(PLANE)), "benchmark scenes share PLANE");
    let plane_tris = plane_mesh(PLANE.point, PLANE.normal, PLANE.size);
    let mut reports = Vec::new();
    let load = |s: Scene| LoadedScene::load(s, &work, &work.join("bench_scene.json"));
    let loaded: Vec<LoadedScene> = if group == Group::Procedural {
        // As this benchmark always did: each scene loaded and uploaded on its own.
        scenes.iter().map(|s| load(s.clone())).collect::<Result<_, _>>()?
    } else {
        // As a build does: each distinct mesh loaded and uploaded once, so the group's
        // objects are loaded as one scene (the loader keeps one copy of each mesh, simplified
        // for the largest scale it is drawn at) and drawn scene by scene.
        let all = Scene {
            objects: scenes.iter().flat_map(|s| s.objects.iter().cloned()).collect(),
            ..scenes[0].clone()
        };
        let l = load(all)?;
        reports.extend(l.simplified.iter().flatten().copied());
        vec![l]
    };
    let planes: Vec<GpuMesh> = renderers.iter().map(|r| r.upload(&plane_tris)).collect();
    let gpu: Vec<Uploads> = renderers
        .iter()
        .map(|r| {
            loaded
                .iter()
                .map(|l| {
                    l.meshes.iter().zip(&l.closed).map(|(m, &c)| r.upload_with(m, c)).collect()
                })
                .collect()
        })
        .collect();
    let built = gpu
        .iter()
        .zip(&planes)
        .map(|(uploads, plane)| group_requests(group, scenes, &loaded, uploads, plane, &work))
        .collect::<Result<Vec<_>, _>>()?;
    // The same scenes on every renderer: the same count.
    let triangles_before = built[0].1;
    let requests: Vec<Vec<FrameRequest>> = built.into_iter().map(|(r, _)| r).collect();
    let triangles: u64 = requests[0]
        .iter()
        .flat_map(|r| r.items.iter().map(|i| u64::from(i.mesh.triangles())))
        .sum();
    let mut ours: Vec<Frame> = Vec::with_capacity(requests[0].len());
    renderers[0].render_batch(&requests[0], Outputs::default(), |_, f| {
        ours.push(f);
        Ok::<(), RenderError>(())
    })?;
    for (renderer, own) in renderers.iter_mut().zip(&requests).skip(1) {
        renderer.render_batch(own, Outputs::default(), |_, _| Ok::<(), RenderError>(()))?;
    }
    let frames = requests[0].len() * repeats.max(1);
    let one_s = render_shared(&mut renderers[..1], &requests[..1], frames)?;
    let sarnet_s = render_shared(renderers, &requests, frames)?;

    // Blender's side: the same scenes, procedural meshes as OBJ files, every
    // other mesh path as given (absolute).
    let mut writer = MeshWriter::new(&work.join("meshes"));
    let mut jobs = Vec::new();
    for (i, s) in scenes.iter().enumerate() {
        let rewritten = writer
            .rewrite(s, &work)
            .map_err(|message| CrosscheckError::Invalid { path: work.to_path_buf(), message })?;
        let path = work.join(format!("scene_{i:02}.json"));
        let json = serde_json::to_string_pretty(&rewritten).map_err(std::io::Error::other)?;
        crate::atomic_file::write_bytes_atomic(&path, json.as_bytes())?;
        jobs.push(BlenderJob { scene: path, out: work.join(format!("blender_{i:02}")) });
    }
    let summary = blender.render(&jobs, &work, 0)?;
    let blender_render_s: f64 = summary.jobs.iter().map(|j| j.seconds.render).sum();

    let (mut min_iou, mut sum_iou) = (1.0f64, 0.0f64);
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
        sum_iou += c.report.mask_iou;
    }
    let n = requests[0].len();
    let sarnet_ips = frames as f64 / sarnet_s;
    let blender_ips = jobs.len() as f64 / blender_render_s;
    let max_of = |f: fn(&crate::mesh::simplify::SimplifyReport) -> f64| {
        reports.iter().map(f).reduce(f64::max)
    };
    let figures = GroupFigures {
        group: group.name().into(),
        scenes: n,
        triangles_per_image_mean: triangles as f64 / n as f64,
        triangles_per_image_original_mean: triangles_before as f64 / n as f64,
        sarnet_images_per_second: sarnet_ips,
        sarnet_renderers: renderers.len(),
        sarnet_images_per_second_one_renderer: frames as f64 / one_s,
        sarnet_frames_timed: frames,
        blender_images_per_second: blender_ips,
        blender_images_per_second_wall: jobs.len() as f64 / summary.process_s,
        blender_startup_s: summary.startup_s,
        ratio: sarnet_ips / blender_ips,
        min_mask_iou: min_iou,
        mean_mask_iou: sum_iou / n as f64,
        simplify_max_error_mm: max_of(|r| r.error_mm),
        simplify_bound_mm: max_of(|r| r.bound_mm),
    };
    Ok((figures, summary.blender))
}

/// Renders the scenes of `groups` with both renderers (work files under `work`;
/// the fixture meshes under `fixtures`) and returns the figures; ours is timed
/// over `repeats` batches of each group's scenes.
pub fn bench_vs_blender(
    groups: &[Group],
    repeats: usize,
    blender: &Blender,
    fixtures: &Path,
    work: &Path,
) -> Result<VsBlender, CrosscheckError> {
    let mut renderers = renderers_for(DepthRenderer::new()?)?;
    let mut figures = Vec::new();
    let mut version = String::new();
    for &group in groups {
        let scenes = match group {
            Group::Procedural => bench_scenes(group.scenes(), 11),
            Group::FileMeshes => mesh_scenes(group.scenes(), 12, &fixture_list(fixtures)),
            Group::Heavy => {
                let heavy = write_heavy(fixtures, &work.join("heavy_meshes"))?;
                mesh_scenes(group.scenes(), 13, &heavy)
            }
        };
        let (f, v) = run_group(group, &scenes, repeats, &mut renderers, blender, work)?;
        figures.push(f);
        version = v;
    }
    let k = crate::camera::Intrinsics::preset("real").expect("preset");
    Ok(VsBlender {
        procedural: figures.iter().find(|f| f.group == Group::Procedural.name()).cloned(),
        groups: figures,
        width: k.width,
        height: k.height,
        adapter: renderers[0].context().describe(),
        blender: version,
        cpu_threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        peak_rss_mb: peak_rss_mb(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_parse_by_name() {
        for g in Group::ALL {
            assert_eq!(g.name().parse::<Group>().unwrap(), g);
        }
        assert!("heavy_full".parse::<Group>().unwrap_err().contains("file_meshes"));
    }
}
