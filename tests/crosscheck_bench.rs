//! `sarnet bench render --vs-blender`: its options and the JSON of one case group.

mod crosscheck_common;

use crosscheck_common::{blender_python, fixture, sarnet, text};
use serde_json::Value;

#[test]
fn groups_need_vs_blender_and_known_names() {
    let o = sarnet().args(["bench", "render", "--groups", "heavy"]).output().unwrap();
    assert!(!o.status.success() && text(&o).contains("--vs-blender"), "{}", text(&o));
    let o = sarnet().args(["bench", "render", "--vs-blender", "--groups", "heavy_full"]).output();
    let o = o.unwrap();
    assert!(!o.status.success() && text(&o).contains("file_meshes"), "{}", text(&o));
}

/// The file-mesh group alone: both renderers drew the same 12 scenes, and the top-level
/// fields (the procedural group's) are absent because that group did not run.
#[test]
fn vs_blender_file_mesh_group_prints_its_figures() {
    let Some(python) = blender_python() else {
        return;
    };
    fixture(sarnet_renderer::bench_meshes::FIXTURE_MESHES[0].0);
    let o = sarnet()
        .args(["bench", "render", "--vs-blender", "--groups", "file_meshes"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("SARNET_BLENDER_PYTHON", &python)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v.get("ratio").is_none(), "{v}");
    let groups = v["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 1);
    let g = &groups[0];
    assert_eq!(g["group"], "file_meshes");
    assert_eq!(g["scenes"], 12);
    assert!(g["min_mask_iou"].as_f64().unwrap() >= 0.999, "{g}");
    // No fixture mesh is over the simplification budget: every face drawn.
    assert_eq!(g["triangles_per_image_mean"], g["triangles_per_image_original_mean"]);
    assert!(g["simplify_max_error_mm"].is_null(), "{g}");
    for key in [
        "sarnet_images_per_second",
        "sarnet_images_per_second_one_renderer",
        "blender_images_per_second",
        "ratio",
    ] {
        assert!(g[key].as_f64().unwrap() > 0.0, "{key}: {g}");
    }
    // lavapipe: a renderer per core, at most the set's limit.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if v["adapter"].as_str().unwrap().contains("llvmpipe") {
        let most = sarnet_renderer::gpu::MAX_SOFTWARE_RENDERERS;
        assert_eq!(g["sarnet_renderers"], cores.min(most), "{g}");
    }
}
