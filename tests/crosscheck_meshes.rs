//! The CI cross-check: procedural meshes of all six categories and the six
//! fixture meshes of ../shared/fixtures/meshes (OBJ and glTF; the YCB mug
//! with up_axis "z"), three poses each, rendered by sarnet and by Blender
//! Cycles in one `sarnet crosscheck` run (one Blender process). Every scene
//! must reach mask IoU ≥ 0.995, median |Δdepth| ≤ 0.05 mm and 99th
//! percentile ≤ 1 mm over the object pixels inside both masks after a
//! one-pixel erosion.

mod crosscheck_common;

use crosscheck_common::{
    blender_python, crosscheck, fixture, mul, object, read_json, rotation, text, write_scene,
};
use serde_json::{json, Value};
use std::time::Instant;

/// (name, mesh, category, up axis)
fn meshes() -> Vec<(String, String, &'static str, &'static str)> {
    let mut out: Vec<_> = ["bottle", "bowl", "camera", "can", "laptop", "mug"]
        .iter()
        .map(|c| (format!("proc_{c}"), format!("procedural:{c}:5"), *c, "y"))
        .collect();
    let fixtures = [
        (
            "shapenet_bottle",
            "ShapeNetCore.v2/02876657/ryeoryeon_bottle/models/model_normalized.obj",
            "bottle",
            "y",
        ),
        (
            "shapenet_bowl",
            "ShapeNetCore.v2/02880940/ryeoryeon_bowl/models/model_normalized.obj",
            "bowl",
            "y",
        ),
        ("gltf_waterbottle", "gltf/khronos_waterbottle/WaterBottle.glb", "bottle", "y"),
        ("gltf_evo_bowl", "gltf/tri_evo_bowl/evo_bowl.gltf", "bowl", "y"),
        ("gltf_laptop", "gltf/kenney_laptop/laptop.glb", "laptop", "y"),
        ("ycb_mug", "obj/ycb_025_mug/textured.obj", "mug", "z"),
    ];
    for (name, rel, cat, up) in fixtures {
        out.push((name.to_string(), fixture(rel).display().to_string(), cat, up));
    }
    out
}

/// Three poses: seen from slightly above, tilted and turned, and an
/// arbitrary rotation on a tilted support plane with another camera.
/// Camera, rotation, translation and support plane of one pose.
type Pose = (Value, [[f64; 3]; 3], [f64; 3], Option<Value>);

fn poses() -> Vec<Pose> {
    let deg = std::f64::consts::PI / 180.0;
    vec![
        (
            json!({"preset": "real"}),
            mul(rotation([1.0, 0.0, 0.0], -20.0 * deg), rotation([0.0, 1.0, 0.0], 30.0 * deg)),
            [0.0, 0.0, 0.7],
            None,
        ),
        (
            json!({"preset": "real"}),
            mul(
                rotation([0.0, 0.0, 1.0], 25.0 * deg),
                mul(rotation([1.0, 0.0, 0.0], 40.0 * deg), rotation([0.0, 1.0, 0.0], -60.0 * deg)),
            ),
            [0.03, -0.02, 0.65],
            None,
        ),
        (
            json!({"preset": "d435"}),
            rotation([1.0, 2.0, 3.0], 2.5),
            [-0.02, 0.03, 0.75],
            Some(json!({"point": [0.0, 0.16, 0.9], "normal": [0.0, -1.0, -0.3]})),
        ),
    ]
}

#[test]
fn sarnet_and_blender_agree_on_every_mesh_and_pose() {
    let Some(python) = blender_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut scenes = Vec::new();
    let mut names = Vec::new();
    for (name, mesh, category, up) in meshes() {
        for (p, (camera, r, t, plane)) in poses().into_iter().enumerate() {
            let scene = dir.path().join(format!("{name}_pose{p}.json"));
            write_scene(&scene, camera, vec![object(&mesh, category, up, 0.25, r, t)], plane);
            scenes.push(scene);
            names.push(format!("{name}_pose{p}"));
        }
    }
    let out = dir.path().join("out");
    let start = Instant::now();
    let o = crosscheck(&python, &scenes, &out);
    let secs = start.elapsed().as_secs_f64();
    let summary_path = out.join("summary.json");
    if !summary_path.is_file() {
        panic!("sarnet crosscheck wrote no summary: {}", text(&o));
    }
    let summary = read_json(&summary_path);
    let rows = summary["scenes"].as_array().unwrap();
    assert_eq!(rows.len(), names.len());
    eprintln!(
        "{:24} {:>9} {:>8} {:>10} {:>9} {:>9} {:>9}",
        "scene", "IoU", "pixels", "one-only", "median", "p99", "max"
    );
    let mut failures = Vec::new();
    for (row, name) in rows.iter().zip(&names) {
        let s = &row["abs_diff_mm"];
        let report = read_json(&out.join(name).join("report.json"));
        let pixels = report["objects"][0]["pixels_a"].as_u64().unwrap_or(0);
        eprintln!(
            "{name:24} {:>9.5} {pixels:>8} {:>10.6} {:>9.5} {:>9.5} {:>9.4}",
            row["mask_iou"].as_f64().unwrap(),
            row["valid_in_one_only"].as_f64().unwrap(),
            s["median"].as_f64().unwrap_or(f64::NAN),
            s["p99"].as_f64().unwrap_or(f64::NAN),
            s["max"].as_f64().unwrap_or(f64::NAN)
        );
        // The object must be well in view for the comparison to mean anything.
        if pixels < 3000 {
            failures.push(format!("{name}: only {pixels} object pixels"));
        }
        if row["pass"] != json!(true) {
            failures.push(format!("{name}: {}", row["failures"]));
        }
    }
    eprintln!(
        "{} scenes in {secs:.1} s (sarnet renders {:.2} s, Blender process {:.1} s)",
        rows.len(),
        summary["sarnet_render_s"].as_f64().unwrap(),
        summary["blender_process_s"].as_f64().unwrap()
    );
    if !failures.is_empty() {
        let kept = dir.keep();
        panic!(
            "cross-check failed (outputs kept in {}):\n{}\n{}",
            kept.display(),
            failures.join("\n"),
            text(&o)
        );
    }
    assert!(o.status.success(), "{}", text(&o));
}
