//! End-to-end tests of `sarnet render`, `sarnet meshes` and their files.

mod common;

use common::{command as sarnet, run_err, run_ok};
use sarnet_renderer::image_io::{read_depth_exr, read_png};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tabletop() -> PathBuf {
    repo().join("renderer/examples/scenes/tabletop.json")
}

/// `sarnet render --scene SCENE --out OUT`.
fn render_cmd(scene: &Path, out: &Path) -> Command {
    let mut c = sarnet();
    c.args(["render", "--scene"]).arg(scene).arg("--out").arg(out);
    c
}

fn render(scene: &Path, out: &Path, envs: &[(&str, &str)]) -> Output {
    let mut c = render_cmd(scene, out);
    c.envs(envs.iter().copied());
    run_ok(&mut c)
}

const FILES: [&str; 5] = ["depth.exr", "depth.png", "mask.png", "coord.png", "meta.json"];

#[test]
fn render_is_byte_identical_across_runs_and_thread_counts() {
    let dir = tempfile::tempdir().unwrap();
    let runs: [&[(&str, &str)]; 3] = [
        &[],
        &[("LP_NUM_THREADS", "1"), ("RAYON_NUM_THREADS", "1")],
        &[("LP_NUM_THREADS", "2"), ("RAYON_NUM_THREADS", "2")],
    ];
    let mut outputs = Vec::new();
    for (i, envs) in runs.iter().enumerate() {
        let out = dir.path().join(format!("run{i}"));
        render(&tabletop(), &out, envs);
        outputs.push(out);
    }
    for f in FILES {
        let first = std::fs::read(outputs[0].join(f)).unwrap();
        assert!(!first.is_empty());
        for o in &outputs[1..] {
            assert!(first == std::fs::read(o.join(f)).unwrap(), "{f} differs between runs");
        }
    }
}

#[derive(serde::Deserialize)]
struct Meta {
    camera: sarnet_renderer::Intrinsics,
    objects: Vec<ObjMeta>,
}

#[derive(serde::Deserialize)]
struct ObjMeta {
    id: u8,
    rotation: [[f64; 3]; 3],
    translation: [f64; 3],
    nocs_scale: f64,
    extents: [f32; 3],
    visible_pixels: usize,
}

#[test]
fn output_files_agree_with_each_other_and_the_poses() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tt");
    render(&tabletop(), &out, &[]);
    let meta: Meta =
        serde_json::from_slice(&std::fs::read(out.join("meta.json")).unwrap()).unwrap();
    let depth = read_depth_exr(&out.join("depth.exr"), None).unwrap();
    let mm = read_png(&out.join("depth.png"), None).unwrap();
    let mask = read_png(&out.join("mask.png"), None).unwrap();
    let coord = read_png(&out.join("coord.png"), None).unwrap();
    let k = meta.camera;
    assert_eq!((depth.width, depth.height), (640, 480));
    assert_eq!((mask.channels, coord.channels, mm.channels), (1, 3, 1));
    // depth.png is depth.exr in millimetres.
    for (d, m) in depth.depth.iter().zip(&mm.samples) {
        assert_eq!(*m, (f64::from(*d) * 1000.0).round() as u16);
    }
    // Visible pixel counts match the mask.
    assert_eq!(meta.objects.len(), 6);
    for o in &meta.objects {
        let n = mask.samples.iter().filter(|&&m| m == u16::from(o.id)).count();
        assert_eq!(n, o.visible_pixels, "object {}", o.id);
        assert!(n > 1000, "object {} barely visible", o.id);
        assert!((o.extents.iter().map(|e| e * e).sum::<f32>().sqrt() - 1.0).abs() < 1e-5);
    }
    // The table has depth but no id; background pixels have no NOCS colour.
    let table =
        depth.depth.iter().zip(&mask.samples).filter(|(d, m)| **d > 0.0 && **m == 255).count();
    assert!(table > 50_000, "support plane missing ({table} px)");
    // NOCS map: each object pixel, back-projected and taken to the object
    // frame with the pose, is the coordinate the map shows (8-bit).
    let mut worst = 0f64;
    for v in 0..k.height {
        for u in 0..k.width {
            let i = (v * k.width + u) as usize;
            let id = mask.samples[i] as u8;
            let rgb = &coord.samples[i * 3..i * 3 + 3];
            if id == 255 {
                assert_eq!(rgb, [0, 0, 0], "NOCS colour on background at ({u}, {v})");
                continue;
            }
            let o = meta.objects.iter().find(|o| o.id == id).unwrap();
            let q = k.back_project(f64::from(u), f64::from(v), f64::from(depth.depth[i]));
            let d = [q[0] - o.translation[0], q[1] - o.translation[1], q[2] - o.translation[2]];
            for a in 0..3 {
                let p = (0..3).map(|r| o.rotation[r][a] * d[r]).sum::<f64>() / o.nocs_scale;
                let shown = f64::from(rgb[a]) / 255.0 - 0.5;
                worst = worst.max((p - shown).abs());
            }
        }
    }
    // Half an 8-bit step plus a little for interpolation at edges.
    assert!(worst < 1.0 / 255.0, "NOCS map off by {worst}");
}

fn write_scene(dir: &Path, objects: &str) -> PathBuf {
    let p = dir.join("scene.json");
    let text = format!(r#"{{"camera": {{"preset": "camera"}}, "objects": [{objects}]}}"#);
    std::fs::write(&p, text).unwrap();
    p
}

const I: &str = "[[1,0,0],[0,1,0],[0,0,1]]";

#[test]
fn objects_outside_the_view_render_as_far_as_visible() {
    let dir = tempfile::tempdir().unwrap();
    let obj = |t: &str| {
        format!(
            r#"{{"mesh": "procedural:can:0", "category": "can", "nocs_scale": 0.2, "rotation": {I}, "translation": {t}}}"#
        )
    };
    let objects =
        [obj("[0, 0, 0.7]"), obj("[0.38, 0, 0.7]"), obj("[3, 0, 0.7]"), obj("[0, 0, -0.7]")]
            .join(",");
    let scene = write_scene(dir.path(), &objects);
    let out = dir.path().join("out");
    render(&scene, &out, &[]);
    let meta: Meta =
        serde_json::from_slice(&std::fs::read(out.join("meta.json")).unwrap()).unwrap();
    let px: Vec<usize> = meta.objects.iter().map(|o| o.visible_pixels).collect();
    assert!(px[0] > 5_000, "{px:?}");
    assert!(px[1] > 0 && px[1] < px[0], "partly visible object: {px:?}");
    assert_eq!(px[2], 0, "object beside the view");
    assert_eq!(px[3], 0, "object behind the camera");
}

#[test]
fn nearer_objects_occlude_farther_ones() {
    let dir = tempfile::tempdir().unwrap();
    let near = format!(
        r#"{{"mesh": "procedural:bottle:1", "category": "bottle", "nocs_scale": 0.2, "rotation": {I}, "translation": [0, 0, 0.5]}}"#
    );
    let far = format!(
        r#"{{"mesh": "procedural:bowl:1", "category": "bowl", "nocs_scale": 0.5, "rotation": {I}, "translation": [0, 0, 0.9]}}"#
    );
    // Listed far first so draw order cannot explain the result.
    let scene = write_scene(dir.path(), &format!("{far},{near}"));
    let out = dir.path().join("out");
    render(&scene, &out, &[]);
    let depth = read_depth_exr(&out.join("depth.exr"), None).unwrap();
    let mask = read_png(&out.join("mask.png"), None).unwrap();
    let centre = (240 * 640 + 320) as usize;
    assert_eq!(mask.samples[centre], 2, "the near bottle covers the image centre");
    let (mut near_px, mut far_px) = (0, 0);
    for (d, m) in depth.depth.iter().zip(&mask.samples) {
        match *m {
            2 => {
                near_px += 1;
                assert!(*d < 0.65, "bottle pixel at {d} m");
            }
            1 => {
                far_px += 1;
                assert!(*d > 0.7, "bowl pixel at {d} m");
            }
            _ => {}
        }
    }
    assert!(near_px > 1000 && far_px > 1000, "{near_px} {far_px}");
}

#[test]
fn bad_scenes_get_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let missing = format!(
        r#"{{"mesh": "nowhere/model.obj", "category": "mug", "nocs_scale": 0.2, "rotation": {I}, "translation": [0, 0, 1]}}"#
    );
    let scene = write_scene(dir.path(), &missing);
    let err = run_err(&mut render_cmd(&scene, &out));
    assert!(
        err.contains("scene.json")
            && err.contains("nowhere/model.obj")
            && err.contains("not found"),
        "{err}"
    );
    std::fs::write(&scene, "{\"camera\": ").unwrap();
    let err = run_err(&mut render_cmd(&scene, &out));
    assert!(err.contains("scene.json") && err.contains("invalid scene JSON"), "{err}");
    let bad_rot = r#"{"mesh": "procedural:mug:1", "category": "mug", "nocs_scale": 0.2, "rotation": [[1,0,0],[0,1,0],[0,0,2]], "translation": [0, 0, 1]}"#;
    let scene = write_scene(dir.path(), bad_rot);
    let err = run_err(&mut render_cmd(&scene, &out));
    assert!(err.contains("object 0") && err.contains("orthonormal"), "{err}");
    let err = run_err(&mut render_cmd(&dir.path().join("absent.json"), &out));
    assert!(err.contains("absent.json"), "{err}");
}

#[test]
fn procedural_meshes_are_written_as_loadable_obj() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("meshes");
    run_ok(
        sarnet()
            .args(["meshes", "procedural", "--per-category", "2", "--seed", "10", "--out"])
            .arg(&out),
    );
    let index: Vec<serde_json::Value> =
        serde_json::from_slice(&std::fs::read(out.join("procedural.json")).unwrap()).unwrap();
    assert_eq!(index.len(), 12);
    for entry in &index {
        let path = out.join(entry["path"].as_str().unwrap());
        let info = run_ok(sarnet().args(["meshes", "info"]).arg(&path));
        let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
        assert_eq!(info["triangles"], entry["triangles"], "{}", path.display());
        assert_eq!(info["dropped_degenerate_faces"], 0);
        // Procedural meshes are closed and outward facing, written to OBJ too.
        assert_eq!(info["closed_outward"], true, "{}", path.display());
        // Written in the NOCS frame already: diagonal 1, so normalization scale 1.
        assert!((info["normalize_scale"].as_f64().unwrap() - 1.0).abs() < 1e-5, "{info}");
        assert!(entry["params"].as_object().unwrap().len() >= 5);
    }
}

#[test]
fn model_lists_are_written_from_a_shapenet_root() {
    let root = repo().join("../shared/fixtures/meshes/ShapeNetCore.v2");
    assert!(root.is_dir(), "fixture root missing: {}", root.display());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lists");
    run_ok(
        sarnet()
            .args(["meshes", "lists", "--val-fraction", "0.5", "--root"])
            .arg(&root)
            .arg("--out")
            .arg(&out),
    );
    let bottle = std::fs::read_to_string(out.join("bottle_train.txt")).unwrap();
    assert_eq!(bottle, "ryeoryeon_bottle\n");
    assert_eq!(std::fs::read_to_string(out.join("bowl_train.txt")).unwrap(), "ryeoryeon_bowl\n");
    assert_eq!(std::fs::read_to_string(out.join("bowl_val.txt")).unwrap(), "");
}

/// A render replaces its folder whole (#12: a second render with `--no-coord`, or one cut
/// short, left a mix of two renders), and never a folder holding other files.
#[test]
fn a_render_folder_never_mixes_two_renders() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    render(&tabletop(), &out, &[]);
    assert!(out.join("coord.png").is_file());
    let first_meta = std::fs::read(out.join("meta.json")).unwrap();
    run_ok(render_cmd(&tabletop(), &out).arg("--no-coord"));
    assert!(!out.join("coord.png").exists(), "coord.png of the first render is left");
    assert_eq!(std::fs::read(out.join("meta.json")).unwrap(), first_meta);
    // Nothing staged is left beside it.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["out".to_string()]);
    // A folder with a file render does not write is not replaced.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = render_cmd(&tabletop(), &out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("notes.txt"), "{err}");
    // Said once (#12: render errors repeated their message, joined by ':').
    assert_eq!(err.matches(&*out.display().to_string()).count(), 1, "{err}");
    assert!(out.join("notes.txt").is_file() && out.join("depth.exr").is_file());
    // An --out that is a file is named as such.
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let o = render_cmd(&tabletop(), &file).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("exists and is not a folder"), "{err}");
}
