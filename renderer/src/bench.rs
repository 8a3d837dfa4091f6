//! `sarnet bench render`: throughput of 640x480 depth+mask renders of a
//! procedural mug, of a 4-object scene and of file meshes (two-sided, and
//! culled where detected closed), with draw and read-back costs.

use crate::camera::Intrinsics;
use crate::frame::MASK_BACKGROUND;
use crate::gpu::{DepthRenderer, DrawItem, FrameRequest, GpuMesh, Outputs, RenderError};
use crate::mesh::is_closed_outward;
use crate::mesh::load::{load_normalized, LoadOptions};
use crate::scene::{model_matrix, plane_mesh};
use crate::{procedural, Category};
use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Figures of one benchmark case.
#[derive(Debug, Clone, Serialize)]
pub struct BenchCase {
    pub name: String,
    pub images_per_second: f64,
    /// Wall time per image, rendering and read-back pipelined.
    pub ms_per_image: f64,
    /// Per image, rendering alone (no read-back).
    pub ms_per_image_draw: f64,
    /// Per image, mapping and unpacking the read-back buffers.
    pub ms_per_image_readback: f64,
    pub frames: usize,
    pub objects: usize,
    pub triangles_per_image: u64,
    pub width: u32,
    pub height: u32,
    pub peak_rss_mb: f64,
}

/// The result printed as JSON.
#[derive(Debug, Clone, Serialize)]
pub struct RenderBench {
    pub adapter: String,
    pub software_adapter: bool,
    pub cases: Vec<BenchCase>,
    /// Per file mesh found closed and outward facing: images per second culled over
    /// images per second two-sided, measured in this run.
    pub culling_speedup: BTreeMap<String, f64>,
    /// Images per second per case group, the geometric mean over its cases: `procedural`
    /// (mug_single, scene_4_objects), `file_meshes` (as each is drawn now),
    /// `heavy_full` and `heavy_simplified` (the Loop-subdivided fixtures with every
    /// face, and simplified at load as a build would).
    pub groups: BTreeMap<String, f64>,
    /// `scene_4_objects_color` (depth, mask and the shaded colour image) over
    /// `scene_4_objects` (depth and mask), images per second, measured in this run.
    pub color_ratio: f64,
    pub peak_rss_mb: f64,
}

/// Peak resident memory of this process in MiB (Linux; 0 elsewhere).
pub fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok()))
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// A random rotation (row-major): about a random axis by up to `max_angle`
/// radians times the axis draw's length (the benchmarks' object poses).
pub fn random_rotation(rng: &mut impl rand::Rng, max_angle: f64) -> [[f64; 3]; 3] {
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    let m = *Rotation3::from_scaled_axis(axis * max_angle).matrix();
    std::array::from_fn(|a| std::array::from_fn(|b| m[(a, b)]))
}

/// A random pose looking at the object from 0.5 to 0.9 m.
fn random_model(rng: &mut rand_chacha::ChaCha8Rng, scale: f64, offset: [f64; 2]) -> [[f64; 4]; 4] {
    let rot = random_rotation(rng, 3.0);
    let t = [
        offset[0] + rng.random_range(-0.03..0.03),
        offset[1] + rng.random_range(-0.03..0.03),
        rng.random_range(0.5..0.9),
    ];
    model_matrix(&rot, scale, &t)
}

fn run_case(
    renderer: &mut DepthRenderer,
    name: &str,
    frames: &[FrameRequest],
) -> Result<BenchCase, RenderError> {
    run_case_with(renderer, name, frames, Outputs::default())
}

fn run_case_with(
    renderer: &mut DepthRenderer,
    name: &str,
    frames: &[FrameRequest],
    outputs: Outputs,
) -> Result<BenchCase, RenderError> {
    // Warm up: the first frames compile shaders and fault in memory.
    renderer
        .render_batch(&frames[..frames.len().min(32)], outputs, |_, _| Ok::<(), RenderError>(()))?;
    let draw = renderer.draw_only(frames, outputs)?;
    let mut checksum = 0usize;
    let stats = renderer.render_batch(frames, outputs, |_, f| {
        checksum += f.count_mask(1);
        Ok::<(), RenderError>(())
    })?;
    if checksum == 0 {
        return Err(RenderError::Gpu(format!("{name}: no object pixel rendered")));
    }
    let n = frames.len() as f64;
    let secs = stats.total.as_secs_f64();
    Ok(BenchCase {
        name: name.into(),
        images_per_second: n / secs,
        ms_per_image: 1000.0 * secs / n,
        ms_per_image_draw: 1000.0 * draw.as_secs_f64() / n,
        ms_per_image_readback: 1000.0 * stats.readback.as_secs_f64() / n,
        frames: frames.len(),
        objects: frames[0].items.iter().filter(|i| i.mask_id != MASK_BACKGROUND).count(),
        triangles_per_image: frames[0].items.iter().map(|i| u64::from(i.mesh.triangles())).sum(),
        width: frames[0].intrinsics.width,
        height: frames[0].intrinsics.height,
        peak_rss_mb: peak_rss_mb(),
    })
}

/// A case name for a mesh file: its stem, or for ShapeNet's `ID/models/model_normalized.obj`
/// and other generic stems, the folder that names the model.
fn case_name(path: &std::path::Path) -> String {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let mut dirs =
        path.ancestors().skip(1).filter_map(|d| d.file_name()).map(|d| d.to_string_lossy());
    match stem.as_str() {
        "model_normalized" | "textured" | "model" | "mesh" => {
            let model = dirs.find(|d| d != "models").unwrap_or_default();
            format!("{model}_{stem}")
        }
        _ => stem,
    }
}

/// One frame a model matrix, each showing `mesh` alone.
fn one_object_requests<'a>(
    mesh: &'a GpuMesh,
    models: &[[[f64; 4]; 4]],
    k: Intrinsics,
) -> Vec<FrameRequest<'a>> {
    let item = |model| DrawItem { mesh, model, mask_id: 1, nocs: true };
    models
        .iter()
        .map(|&m| FrameRequest { intrinsics: k, items: vec![item(m)], shading: None })
        .collect()
}

/// A heavy benchmark mesh: a fixture file, its category and up axis.
pub type HeavySource = (PathBuf, Category, crate::mesh::UpAxis);

/// Runs the procedural cases, one or two per file of `mesh_files` (`frames` images
/// each) and two per heavy mesh made from `heavy` (full and simplified, `frames / 4`
/// images each).
pub fn bench_render(
    frames: usize,
    mesh_files: &[PathBuf],
    heavy: &[HeavySource],
) -> Result<RenderBench, RenderError> {
    let frames = frames.max(16);
    let mut renderer = DepthRenderer::new()?;
    let k = Intrinsics::preset("camera").expect("preset");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);

    let mug = renderer.upload_closed(&procedural::generate(Category::Mug, 0).mesh);
    let single: Vec<FrameRequest> = (0..frames)
        .map(|_| FrameRequest {
            intrinsics: k,
            items: vec![DrawItem {
                mesh: &mug,
                model: random_model(&mut rng, 0.15, [0.0, 0.0]),
                mask_id: 1,
                nocs: true,
            }],
            shading: None,
        })
        .collect();
    let mut cases = vec![run_case(&mut renderer, "mug_single", &single)?];

    let cats = [Category::Mug, Category::Bottle, Category::Bowl, Category::Laptop];
    let meshes: Vec<GpuMesh> =
        cats.iter().map(|c| renderer.upload_closed(&procedural::generate(*c, 1).mesh)).collect();
    let plane = renderer.upload(&plane_mesh([0.0, 0.12, 0.7], [0.0, -1.0, 0.0], 20.0));
    let offsets = [[-0.12, -0.05], [0.12, -0.05], [-0.12, 0.07], [0.12, 0.07]];
    let scenes: Vec<FrameRequest> = (0..frames)
        .map(|_| {
            let mut items: Vec<DrawItem> = meshes
                .iter()
                .zip(offsets)
                .enumerate()
                .map(|(j, (m, off))| DrawItem {
                    mesh: m,
                    model: random_model(&mut rng, 0.2, off),
                    mask_id: j as u8 + 1,
                    nocs: true,
                })
                .collect();
            items.push(DrawItem::scenery(&plane));
            FrameRequest { intrinsics: k, items, shading: None }
        })
        .collect();
    cases.push(run_case(&mut renderer, "scene_4_objects", &scenes)?);
    let color = Outputs { nocs: false, color: true };
    cases.push(run_case_with(&mut renderer, "scene_4_objects_color", &scenes, color)?);
    let n = cases.len();
    let color_ratio = cases[n - 1].images_per_second / cases[n - 2].images_per_second;

    // File meshes, each drawn two-sided (as every file mesh was) and, where it is detected
    // closed and outward facing, culled (as it is drawn now): the same poses for both.
    let mut culling_speedup = BTreeMap::new();
    let mut groups = BTreeMap::new();
    let mut group = |name: &str, cases: &[BenchCase]| {
        let logs: Vec<f64> = cases.iter().map(|c| c.images_per_second.ln()).collect();
        if !logs.is_empty() {
            groups.insert(name.to_string(), (logs.iter().sum::<f64>() / logs.len() as f64).exp());
        }
    };
    group("procedural", &cases[..2]);
    let mut drawn_now = Vec::new();
    for path in mesh_files {
        let name = case_name(path);
        let mesh = load_normalized(path, &LoadOptions::default())
            .map_err(|e| RenderError::Request(e.to_string()))?
            .mesh;
        let models: Vec<[[f64; 4]; 4]> =
            (0..frames).map(|_| random_model(&mut rng, 0.2, [0.0, 0.0])).collect();
        let requests = |gpu| one_object_requests(gpu, &models, k);
        let two_sided = renderer.upload(&mesh);
        let base =
            run_case(&mut renderer, &format!("file_{name}_two_sided"), &requests(&two_sided))?;
        if is_closed_outward(&mesh) {
            let culled = renderer.upload_closed(&mesh);
            let case = run_case(&mut renderer, &format!("file_{name}_culled"), &requests(&culled))?;
            culling_speedup.insert(name, case.images_per_second / base.images_per_second);
            cases.push(base);
            drawn_now.push(case.clone());
            cases.push(case);
        } else {
            drawn_now.push(base.clone());
            cases.push(base);
        }
    }
    group("file_meshes", &drawn_now);

    // Heavy meshes: every face, then simplified at load as a build does.
    let config = crate::dataset::DatasetConfig::builtin();
    let heavy_frames = (frames / 4).max(16);
    let (mut full, mut simplified) = (Vec::new(), Vec::new());
    for (path, category, up_axis) in heavy {
        let name = case_name(path);
        let mesh = crate::bench_meshes::heavy_mesh(path, *up_axis)
            .map_err(|e| RenderError::Request(e.to_string()))?;
        let mut light = mesh.clone();
        if let Some(s) = config.simplify_for(*category) {
            crate::mesh::simplify::simplify(&mut light, &s);
        }
        let models: Vec<[[f64; 4]; 4]> =
            (0..heavy_frames).map(|_| random_model(&mut rng, 0.2, [0.0, 0.0])).collect();
        for (m, label, out) in [(&mesh, "full", &mut full), (&light, "simplified", &mut simplified)]
        {
            let gpu = renderer.upload_with(m, is_closed_outward(m));
            let requests = one_object_requests(&gpu, &models, k);
            let case = run_case(&mut renderer, &format!("heavy_{name}_{label}"), &requests)?;
            out.push(case.clone());
            cases.push(case);
        }
    }
    group("heavy_full", &full);
    group("heavy_simplified", &simplified);

    let ctx = renderer.context();
    Ok(RenderBench {
        adapter: ctx.describe(),
        software_adapter: ctx.is_software(),
        cases,
        culling_speedup,
        groups,
        color_ratio,
        peak_rss_mb: peak_rss_mb(),
    })
}
