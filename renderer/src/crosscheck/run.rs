//! The cross-check of scene files: each is rendered by sarnet's wgpu
//! renderer and by Blender Cycles (all scenes in one Blender process), and
//! the two outputs are compared.
//!
//! Layout of the output directory `OUT` for one scene:
//! `report.json`, `diff.png`, `sarnet/` (our depth.exr, depth.png,
//! mask.png, meta.json), `blender/` (depth.exr, mask.png, blender.json),
//! `blender_scene.json` (the scene as Blender got it); for several scenes
//! the same per scene in `OUT/<scene file stem>/`. Always `OUT/summary.json`
//! (one row per scene), `OUT/meshes/` (procedural meshes as OBJ) and the
//! Blender run's `blender_jobs.json`, `blender_summary.json`, `blender.log`.

use super::blender::{Blender, BlenderError, BlenderJob, BlenderSummary};
use super::compare::{compare, CompareError, DepthMap, Thresholds};
use super::prepare::{absolute, MeshWriter};
use super::report::{self, ReportFile};
use super::stats::DiffStats;
use crate::atomic_file::write_bytes_atomic;
use crate::gpu::{DepthRenderer, Outputs, RenderError};
use crate::scene::{LoadedScene, SceneError};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::io;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Names of the two sides in reports.
pub const SIDE_SARNET: &str = "sarnet (wgpu rasterizer)";
pub const SIDE_BLENDER: &str = "blender cycles";

/// Errors of a cross-check; each names its file.
#[derive(Debug, thiserror::Error)]
pub enum CrosscheckError {
    #[error(transparent)]
    Blender(#[from] BlenderError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Compare(#[from] CompareError),
    #[error(transparent)]
    Io(#[from] io::Error),
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

/// How to cross-check.
#[derive(Debug, Clone)]
pub struct CrosscheckOptions {
    pub thresholds: Thresholds,
    /// |Δ| in mm at which diff.png saturates.
    pub diff_scale_mm: f32,
    /// Cycles threads (0 = all cores).
    pub blender_threads: usize,
}

impl Default for CrosscheckOptions {
    fn default() -> Self {
        CrosscheckOptions {
            thresholds: Thresholds::default(),
            diff_scale_mm: 1.0,
            blender_threads: 0,
        }
    }
}

/// One row of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneRow {
    pub scene: PathBuf,
    /// Directory holding this scene's report.json.
    pub dir: PathBuf,
    pub mask_iou: f64,
    pub valid_in_one_only: f64,
    pub compared_pixels: usize,
    /// Over object pixels inside both eroded masks (the gated figures).
    pub abs_diff_mm: Option<DiffStats>,
    /// Over every pixel valid in both after erosion, the plane included.
    pub abs_diff_mm_all_valid: Option<DiffStats>,
    pub pass: bool,
    pub failures: Vec<String>,
}

/// `summary.json` of a cross-check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub scenes: Vec<SceneRow>,
    pub passed: usize,
    pub failed: usize,
    pub thresholds: Thresholds,
    /// Seconds of our renders (GPU set-up and mesh loading excluded).
    pub sarnet_render_s: f64,
    /// Seconds of the Blender process (Python and bpy start-up included).
    pub blender_process_s: f64,
    pub blender: String,
}

/// Output directories of the scenes: OUT itself for a single scene, else
/// OUT/<stem> (with a numeric suffix if two stems collide).
fn scene_dirs(scenes: &[PathBuf], out: &Path) -> Vec<PathBuf> {
    if scenes.len() == 1 {
        return vec![out.to_path_buf()];
    }
    let mut used = HashSet::new();
    scenes
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let stem = s
                .file_stem()
                .map(|x| x.to_string_lossy().into_owned())
                .unwrap_or_else(|| format!("scene_{i}"));
            let mut name = stem.clone();
            let mut k = 1;
            while !used.insert(name.clone()) {
                k += 1;
                name = format!("{stem}_{k}");
            }
            out.join(name)
        })
        .collect()
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> io::Result<()> {
    let mut json = serde_json::to_string_pretty(value).map_err(io::Error::other)?;
    json.push('\n');
    write_bytes_atomic(path, json.as_bytes())
}

/// Cross-checks `scenes`, writing everything under `out`. Returns the
/// summary (also in `out/summary.json`) and the per-scene reports; a scene
/// that fails a threshold is reported, not an error.
pub fn crosscheck(
    scenes: &[PathBuf],
    out: &Path,
    blender: &Blender,
    opts: &CrosscheckOptions,
) -> Result<(Summary, Vec<ReportFile>), CrosscheckError> {
    if scenes.is_empty() {
        return Err(CrosscheckError::Invalid {
            path: out.to_path_buf(),
            message: "no scene to cross-check".into(),
        });
    }
    std::fs::create_dir_all(out)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", out.display())))?;
    let out = absolute(out);
    let dirs = scene_dirs(scenes, &out);
    let loaded: Vec<LoadedScene> =
        scenes.iter().map(|s| LoadedScene::read(s)).collect::<Result<_, _>>()?;

    // Blender's copies of the scenes first: a bad mesh fails before any render.
    let mut writer = MeshWriter::new(&out.join("meshes"));
    let mut jobs = Vec::new();
    for ((path, l), dir) in scenes.iter().zip(&loaded).zip(&dirs) {
        let base = path.parent().unwrap_or(Path::new("."));
        let rewritten = writer
            .rewrite(&l.scene, base)
            .map_err(|message| CrosscheckError::Invalid { path: path.clone(), message })?;
        std::fs::create_dir_all(dir)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
        let scene_file = dir.join("blender_scene.json");
        write_json(&scene_file, &rewritten)?;
        jobs.push(BlenderJob { scene: scene_file, out: dir.join("blender") });
    }

    let mut renderer = DepthRenderer::new()?;
    let mut sarnet_render_s = 0.0;
    for (l, dir) in loaded.iter().zip(&dirs) {
        let start = Instant::now();
        let rendered = l.render(&mut renderer, Outputs::default())?;
        sarnet_render_s += start.elapsed().as_secs_f64();
        rendered.write(&dir.join("sarnet"))?;
    }

    let summary: BlenderSummary = blender.render(&jobs, &out, opts.blender_threads)?;

    let mut rows = Vec::new();
    let mut reports = Vec::new();
    for (path, dir) in scenes.iter().zip(&dirs) {
        let inputs = [
            dir.join("sarnet/depth.exr"),
            dir.join("sarnet/mask.png"),
            dir.join("blender/depth.exr"),
            dir.join("blender/mask.png"),
        ];
        let a = DepthMap::read(&inputs[0], Some(&inputs[1]))?;
        let b = DepthMap::read(&inputs[2], Some(&inputs[3]))?;
        let c = compare(&a, &b, opts.thresholds)
            .map_err(|message| CrosscheckError::Invalid { path: inputs[2].clone(), message })?;
        let file =
            report::write(dir, SIDE_SARNET, SIDE_BLENDER, inputs.to_vec(), &c, opts.diff_scale_mm)?;
        let r = &file.report;
        rows.push(SceneRow {
            scene: path.clone(),
            dir: dir.clone(),
            mask_iou: r.mask_iou,
            valid_in_one_only: r.valid_in_one_only,
            compared_pixels: r.compared_pixels,
            abs_diff_mm: r.abs_diff_mm,
            abs_diff_mm_all_valid: r.abs_diff_mm_all_valid,
            pass: r.pass,
            failures: r.failures.clone(),
        });
        reports.push(file);
    }
    let passed = rows.iter().filter(|r| r.pass).count();
    let result = Summary {
        failed: rows.len() - passed,
        passed,
        scenes: rows,
        thresholds: opts.thresholds,
        sarnet_render_s,
        blender_process_s: summary.process_s,
        blender: summary.blender,
    };
    write_json(&out.join("summary.json"), &result)?;
    Ok((result, reports))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_directories_are_unique() {
        let out = Path::new("/o");
        assert_eq!(scene_dirs(&[PathBuf::from("a/s.json")], out), vec![PathBuf::from("/o")]);
        let d = scene_dirs(
            &[PathBuf::from("a/s.json"), PathBuf::from("b/s.json"), PathBuf::from("t.json")],
            out,
        );
        assert_eq!(d, vec![PathBuf::from("/o/s"), PathBuf::from("/o/s_2"), PathBuf::from("/o/t")]);
    }
}
