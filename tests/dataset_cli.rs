//! End-to-end tests of `sarnet dataset …`: kill-and-resume and
//! shard-and-merge give the bytes of an uninterrupted single build;
//! check, preview, --keep-images, the Python loading lines, clear errors.

mod common;

use common::{procedural_build, run, run_ok, tree};
use sarnet_renderer::dataset::format::manifest::read_manifest;
use sarnet_renderer::dataset::format::ShardFile;
use sarnet_renderer::image_io::read_png;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The README's lines that load a shard (with `ds` the dataset folder).
const PYTHON_LINES: &str = r#"import json, numpy as np
from safetensors.numpy import load_file
manifest = json.load(open("ds/manifest.json"))
shard = load_file("ds/" + manifest["shards"][0]["file"])
print({k: v.shape for k, v in shard.items()}, np.bincount(shard["category"], minlength=6))
"#;

/// The sarnet binary in `cwd`, without the test hook that aborts a build.
fn sarnet(cwd: &Path) -> Command {
    let mut c = common::sarnet(cwd);
    c.env_remove("SARNET_TEST_ABORT_AFTER_SHARDS");
    c
}

/// The build every comparison uses: 12 images, 1..3 objects, 2 images a
/// file (6 files), into `ds` relative to the working folder.
fn build_args(extra: &[&str]) -> Vec<String> {
    let mut a = procedural_build(
        "train",
        "12",
        "7",
        &["--objects-per-image", "1..3", "--images-per-file", "2", "--quiet"],
    );
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn assert_same_tree(got: &Path, want: &Path) {
    let (a, b) = (tree(got), tree(want));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "{} and {} hold different files",
        got.display(),
        want.display()
    );
    for (name, bytes) in &a {
        assert!(
            bytes == &b[name],
            "{name} differs between {} and {}",
            got.display(),
            want.display()
        );
    }
}

/// The uninterrupted single-machine reference build (made once).
fn reference() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("dataset_cli_reference");
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).unwrap();
        run_ok(sarnet(&root).args(build_args(&[])));
        let ds = root.join("ds");
        assert!(ds.join("manifest.json").is_file());
        ds
    })
}

fn fresh(name: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    root
}

/// A fresh working folder and its (created) `ds` folder.
fn fresh_with_ds(name: &str) -> (PathBuf, PathBuf) {
    let root = fresh(name);
    let ds = root.join("ds");
    std::fs::create_dir_all(&ds).unwrap();
    (root, ds)
}

#[test]
fn resume_after_a_hard_abort_gives_the_uninterrupted_bytes() {
    let reference = reference();
    let root = fresh("dataset_cli_abort");
    let out = run(sarnet(&root).args(build_args(&[])).env("SARNET_TEST_ABORT_AFTER_SHARDS", "2"));
    assert!(!out.status.success(), "the abort hook did not stop the build");
    let ds = root.join("ds");
    assert!(
        ds.join("shard-00001.safetensors").is_file()
            && !ds.join("shard-00002.safetensors").exists()
    );
    assert!(!ds.join("manifest.json").exists());
    // Resume with other thread counts: nothing may depend on them.
    run_ok(
        sarnet(&root)
            .args(build_args(&[]))
            .env("RAYON_NUM_THREADS", "1")
            .env("LP_NUM_THREADS", "1"),
    );
    assert_same_tree(&ds, reference);
}

#[test]
fn resume_after_sigkill_gives_the_uninterrupted_bytes() {
    let reference = reference();
    let root = fresh("dataset_cli_kill");
    let ds = root.join("ds");
    let mut child = sarnet(&root)
        .args(build_args(&[]))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !ds.join("shard-00000.safetensors").exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "no shard file appeared");
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = child.kill();
    child.wait().unwrap();
    let killed_midway = !ds.join("manifest.json").exists();
    run_ok(sarnet(&root).args(build_args(&[])));
    assert_same_tree(&ds, reference);
    eprintln!("killed before the end: {killed_midway}");
}

#[test]
fn shards_in_separate_or_shared_folders_merge_into_the_single_build() {
    let reference = reference();
    // Two machines, two folders, then a merge into a third.
    let root = fresh("dataset_cli_shards");
    for i in 0..2 {
        let dir = root.join(format!("node{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        let shard = format!("{i}/2");
        let out = run_ok(sarnet(&dir).args(build_args(&["--shard", &shard])));
        let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(summary["files_built"], 3, "{summary}");
        assert!(!dir.join("ds/manifest.json").exists());
    }
    let unfinished = run(sarnet(&root).args(["dataset", "check", "node0/ds"]));
    assert!(!unfinished.status.success());
    assert!(String::from_utf8_lossy(&unfinished.stderr).contains("unfinished"));
    let merged = root.join("merged");
    std::fs::create_dir_all(&merged).unwrap();
    run_ok(sarnet(&root).args(["dataset", "merge", "--out", "merged/ds", "node0/ds", "node1/ds"]));
    assert_same_tree(&merged.join("ds"), reference);

    // Three shards into one shared folder, then merge in place.
    let shared = fresh("dataset_cli_shared");
    for i in 0..3 {
        let shard = format!("{i}/3");
        run_ok(sarnet(&shared).args(build_args(&["--shard", &shard])));
    }
    // An incomplete build cannot be merged; the error lists what is missing.
    let partial = fresh("dataset_cli_partial");
    for shard in ["0/3", "1/3"] {
        run_ok(sarnet(&partial).args(build_args(&["--shard", shard])));
    }
    let out = run(sarnet(&partial).args(["dataset", "merge", "--out", "ds"]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("2 of 6 shard files missing (files 2, 5)"),
        "{err}"
    );
    run_ok(sarnet(&shared).args(["dataset", "merge", "--out", "ds"]));
    assert_same_tree(&shared.join("ds"), reference);
}

#[test]
fn check_and_preview_a_finished_build() {
    let reference = reference();
    let root = reference.parent().unwrap();
    let out = run_ok(sarnet(root).args(["dataset", "check", "ds"]));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["problems"], 0);
    let manifest = read_manifest(reference).unwrap();
    assert_eq!(report["samples"], manifest.samples);
    assert_eq!(report["shards"], 6);
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("p.png");
    let ply = tmp.path().join("p.ply");
    run_ok(
        sarnet(root)
            .args(["dataset", "preview", "ds", "--index", "3", "--out"])
            .arg(&png)
            .arg("--ply")
            .arg(&ply),
    );
    let img = read_png(&png, None).unwrap();
    assert_eq!((img.width, img.height, img.channels), (960, 480, 3));
    assert!(img.samples.iter().any(|&v| v != 255), "the preview is blank");
    let text = std::fs::read_to_string(&ply).unwrap();
    assert!(text.starts_with("ply\nformat ascii 1.0\n") && text.contains("element edge 12"));
    let bad = run(sarnet(root)
        .args(["dataset", "preview", "ds", "--index", "999999", "--out"])
        .arg(&png));
    assert!(
        !bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("--index 999999")
    );
}

/// Byte offset of sample `i`'s first rotation value in a shard file.
fn rotation_offset(path: &Path, i: usize) -> usize {
    let bytes = std::fs::read(path).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    8 + n + header["rotation"]["data_offsets"][0].as_u64().unwrap() as usize + 36 * i
}

#[test]
fn check_names_the_bad_shard_and_sample() {
    let reference = reference();
    let (root, ds) = fresh_with_ds("dataset_cli_corrupt");
    for (name, bytes) in tree(reference) {
        let p = ds.join(&name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
    let shard = ds.join("shard-00001.safetensors");
    assert!(ShardFile::open(&shard).unwrap().columns().unwrap().len() >= 2);
    let mut bytes = std::fs::read(&shard).unwrap();
    let at = rotation_offset(&shard, 1);
    bytes[at..at + 4].copy_from_slice(&2.0f32.to_le_bytes());
    std::fs::write(&shard, bytes).unwrap();
    let out = run(sarnet(&root).args(["dataset", "check", "ds"]));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("shard-00001.safetensors: SHA-256"), "{err}");
    assert!(err.contains("shard-00001.safetensors: sample 1: rotation is not a rotation"), "{err}");
    assert!(!err.contains("shard-00000") && !err.contains("panicked"), "{err}");
}

#[test]
fn keep_images_writes_nocs_camera_files_and_leaves_the_samples_alone() {
    let reference = reference();
    let root = fresh("dataset_cli_images");
    run_ok(sarnet(&root).args(build_args(&["--keep-images"])));
    let ds = root.join("ds");
    // The samples and sidecars are the same; only the build id in the shard metadata
    // differs (it covers every parameter, --keep-images included).
    for k in 0..6 {
        let name = format!("shard-{k:05}.jsonl");
        assert!(
            std::fs::read(ds.join(&name)).unwrap() == std::fs::read(reference.join(&name)).unwrap(),
            "{name} changed with --keep-images"
        );
        let name = format!("shard-{k:05}.safetensors");
        let open = |dir: &std::path::Path| ShardFile::open(&dir.join(&name)).unwrap();
        assert!(
            open(&ds).columns().unwrap() == open(reference).columns().unwrap(),
            "{name}: samples changed with --keep-images"
        );
        assert_ne!(open(&ds).meta().unwrap().build_id, open(reference).meta().unwrap().build_id);
    }
    let list = std::fs::read_to_string(ds.join("images/list.txt")).unwrap();
    assert_eq!(list.lines().count(), 12);
    assert_eq!(list.lines().nth(3), Some("00001/0001"));
    // Sample 0 of shard 0 is in image 0: its points are pixels of the files.
    let c = ShardFile::open(&ds.join("shard-00000.safetensors")).unwrap().columns().unwrap();
    let s = c.sample(0);
    assert_eq!(s.image_index, 0);
    let depth = read_png(&ds.join("images/00000/0000_depth.png"), None).unwrap();
    let mask = read_png(&ds.join("images/00000/0000_mask.png"), None).unwrap();
    let coord = read_png(&ds.join("images/00000/0000_coord.png"), None).unwrap();
    assert_eq!((depth.channels, mask.channels, coord.channels), (3, 1, 3));
    let k = sarnet_renderer::Intrinsics::preset("camera").unwrap();
    let f = |x: f32| f64::from(x);
    let (radius, scale) = (f(s.radius), f(s.nocs_scale));
    for p in s.points.iter().step_by(97) {
        let q: [f64; 3] = std::array::from_fn(|a| f(s.centroid[a]) + f(p[a]) * radius);
        let (x, y, z) = (q[0], -q[1], -q[2]);
        let (u, w) =
            ((k.fx * x / z + k.cx).round() as usize, (k.fy * y / z + k.cy).round() as usize);
        let i = w * 640 + u;
        // CAMERA depth: 256·G + R (OpenCV BGR channels 1 and 2).
        let mm = 256 * u32::from(depth.samples[3 * i + 1]) + u32::from(depth.samples[3 * i]);
        assert_eq!(mm, (z * 1000.0).round() as u32);
        assert_eq!(mask.samples[i], u16::from(s.instance_id));
        // Coord: RGB/255 with z = 1 − z, minus 0.5 = the normalized object
        // frame, Rᵀ·(p − OC)·s/scale.
        let d: [f64; 3] = std::array::from_fn(|a| f(p[a]) - f(s.center[a]));
        let o: [f64; 3] = std::array::from_fn(|a| {
            (0..3).map(|b| f(s.rotation[b][a]) * d[b]).sum::<f64>() * radius / scale
        });
        let px = &coord.samples[3 * i..3 * i + 3];
        let nocs =
            [f64::from(px[0]) / 255.0, f64::from(px[1]) / 255.0, 1.0 - f64::from(px[2]) / 255.0];
        for a in 0..3 {
            assert!((nocs[a] - 0.5 - o[a]).abs() < 0.01, "coord {nocs:?} vs object point {o:?}");
        }
    }
    let meta = std::fs::read_to_string(ds.join("images/00000/0000_meta.txt")).unwrap();
    let first = meta.lines().next().unwrap().split(' ').collect::<Vec<_>>();
    assert_eq!(first.len(), 4);
    assert_eq!(first[0], "1");
}

/// A write that fails part-way (file 3's image folder is taken by a regular file) stops the
/// build with an error naming the path, while the render thread may already be on later
/// files: file 3 is never written, no manifest is, and once the path is free a rerun gives
/// the bytes of an uninterrupted build.
#[test]
fn a_failed_write_stops_the_build_and_a_rerun_finishes_it() {
    let (root, ds) = fresh_with_ds("dataset_cli_failed_write");
    std::fs::create_dir_all(ds.join("images")).unwrap();
    let blocker = ds.join("images/00003");
    std::fs::write(&blocker, b"not a folder").unwrap();
    let err = common::run_err(sarnet(&root).args(build_args(&["--keep-images"])));
    assert!(err.contains("images/00003"), "{err}");
    for k in 0..3 {
        assert!(ds.join(format!("shard-{k:05}.sha256")).is_file(), "file {k} missing:\n{err}");
    }
    assert!(!ds.join("shard-00003.safetensors").exists());
    assert!(!ds.join("manifest.json").exists());
    std::fs::remove_file(&blocker).unwrap();
    run_ok(sarnet(&root).args(build_args(&["--keep-images"])));
    let (whole_root, whole) = fresh_with_ds("dataset_cli_failed_write_reference");
    run_ok(sarnet(&whole_root).args(build_args(&["--keep-images"])));
    assert_same_tree(&ds, &whole);
}
#[test]
fn segmentation_adds_detector_mask_points_and_leaves_the_samples_alone() {
    let reference = reference();
    let root = fresh("dataset_cli_segmentation");
    run_ok(sarnet(&root).args(build_args(&["--segmentation", "--keep-images"])));
    let ds = root.join("ds");
    let build: serde_json::Value =
        serde_json::from_slice(&std::fs::read(ds.join("build.json")).unwrap()).unwrap();
    assert_eq!(build["segmentation"], true);
    let q = 2048;
    let (mut labels, mut ones, mut checked) = (0usize, 0usize, 0usize);
    let cam = sarnet_renderer::Intrinsics::preset("camera").unwrap();
    let mut own_share = Vec::new();
    for k in 0..6 {
        let name = format!("shard-{k:05}.safetensors");
        let seg = ShardFile::open(&ds.join(&name)).unwrap();
        let plain = ShardFile::open(&reference.join(&name)).unwrap();
        assert_eq!(seg.seg_points_per_sample(), q);
        assert_eq!(plain.seg_points_per_sample(), 0);
        let st = seg.tensors().unwrap();
        let n = seg.len();
        assert_eq!(st.tensor("seg_points").unwrap().shape(), &[n, q, 3]);
        assert_eq!(st.tensor("seg_labels").unwrap().shape(), &[n, q]);
        assert_eq!(st.tensor("seg_centroid").unwrap().shape(), &[n, 3]);
        assert_eq!(st.tensor("seg_radius").unwrap().shape(), &[n]);
        for i in 0..n {
            let mut a = seg.sample(i).unwrap();
            let g = a.segmentation.take().expect("segmentation fields");
            // The pose sample itself is the plain build's.
            assert_eq!(a, plain.sample(i).unwrap(), "{name} sample {i}");
            // Normalised by their own frame: max radius 1 over the cloud.
            let max = g.points.iter().map(|p| p.iter().map(|v| v * v).sum::<f32>().sqrt());
            let max = max.fold(0f32, f32::max);
            assert!((max - 1.0).abs() < 1e-4, "max radius {max}");
            labels += g.labels.len();
            let own = g.labels.iter().filter(|&&l| l == 1).count();
            ones += own;
            own_share.push(own as f64 / q as f64);
            // Every point goes back to its pixel of the kept images: label 1 exactly where
            // the rendered mask shows this instance.
            let img = format!("images/{:05}/{:04}", a.image_index / 2, a.image_index % 2);
            let mask = read_png(&ds.join(format!("{img}_mask.png")), None).unwrap();
            for (p, &l) in g.points.iter().zip(&g.labels).step_by(7) {
                let m: [f64; 3] = std::array::from_fn(|j| {
                    f64::from(g.centroid[j]) + f64::from(p[j]) * f64::from(g.radius)
                });
                let (x, y, z) = (m[0], -m[1], -m[2]);
                let u = (cam.fx * x / z + cam.cx).round() as usize;
                let v = (cam.fy * y / z + cam.cy).round() as usize;
                let own = mask.samples[v * 640 + u] == u16::from(a.instance_id);
                assert_eq!(own, l == 1, "{name} sample {i}: label {l} at pixel ({u}, {v})");
                checked += 1;
            }
        }
    }
    own_share.sort_by(f64::total_cmp);
    let share = ones as f64 / labels as f64;
    eprintln!(
        "{} instances: object share {share:.3} (min {:.3}, max {:.3}); {checked} labels \
         checked against the kept masks",
        own_share.len(),
        own_share[0],
        own_share[own_share.len() - 1]
    );
    // Like a detector: mostly the object, with background, table and neighbours in it.
    assert!((0.5..0.97).contains(&share), "object share {share}");
    assert!(own_share[0] < 0.9, "every instance's mask is nearly exact");
    // Same seed, same bytes.
    let again = fresh("dataset_cli_segmentation_again");
    run_ok(sarnet(&again).args(build_args(&["--segmentation", "--keep-images"])));
    assert_same_tree(&again.join("ds"), &ds);
}

/// The Python interpreter with numpy and safetensors: $SARNET_PYTHON,
/// else the repository's .venv, else python3.
fn python() -> PathBuf {
    if let Ok(p) = std::env::var("SARNET_PYTHON") {
        return p.into();
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    if venv.is_file() {
        venv
    } else {
        "python3".into()
    }
}

#[test]
fn the_readme_python_lines_load_a_shard() {
    let reference = reference();
    let py = python();
    let probe = Command::new(&py).args(["-c", "import safetensors, numpy"]).output();
    match probe {
        Ok(o) if o.status.success() => {}
        _ => panic!(
            "{} cannot import safetensors and numpy: run scripts/setup.sh (it creates .venv with them), \
             or `python3 -m venv .venv && .venv/bin/pip install numpy safetensors`, or set SARNET_PYTHON",
            py.display()
        ),
    }
    let ds = reference.display().to_string();
    let script = PYTHON_LINES.replace("\"ds/", &format!("\"{ds}/"))
        + "assert shard['points'].shape == (manifest['shards'][0]['samples'], 2048, 3)\n"
        + "R = shard['rotation']; assert np.allclose(R @ R.transpose(0, 2, 1), np.eye(3), atol=1e-5)\n"
        + "print(json.dumps({'center': shard['center'].tolist(), 'num_valid': shard['num_valid'].tolist(), 'category': shard['category'].tolist()}))\n";
    let out = Command::new(&py).args(["-c", &script]).output().unwrap();
    assert!(out.status.success(), "python failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let c = ShardFile::open(&reference.join("shard-00000.safetensors")).unwrap().columns().unwrap();
    let centers: Vec<f32> = last["center"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32))
        .collect();
    assert_eq!(centers, c.center);
    let nv: Vec<i32> =
        last["num_valid"].as_array().unwrap().iter().map(|x| x.as_i64().unwrap() as i32).collect();
    assert_eq!(nv, c.num_valid);
    assert_eq!(last["category"].as_array().unwrap().len(), c.len());
}

#[test]
fn bad_input_gets_a_clear_error() {
    let reference = reference();
    let root = fresh("dataset_cli_errors");
    let fails = |args: Vec<String>, cwd: &Path, want: &[&str]| {
        let out = run(sarnet(cwd).args(&args));
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        for w in want {
            assert!(err.contains(w), "{args:?}: '{w}' missing from:\n{err}");
        }
    };
    std::fs::write(root.join("bad.json"), "{\"format_version\": 1").unwrap();
    // The reference build's arguments with the one at `at` replaced.
    let changed = |at: usize, value: &str| {
        let mut a = build_args(&[]);
        a[at] = value.into();
        a
    };
    let reference_root = reference.parent().unwrap();
    let cases: [(Vec<String>, &Path, &[&str]); 9] = [
        (build_args(&["--config", "bad.json"]), &root, &["bad.json: invalid dataset config"]),
        // The reference folder holds another seed: refuse to mix builds.
        (changed(11, "8"), reference_root, &["build.json", "different build", "seed: 7 vs 8"]),
        (
            changed(3, "shapenet:/nonexistent/ShapeNetCore.v2"),
            &root,
            &["/nonexistent/ShapeNetCore.v2"],
        ),
        (
            build_args(&["--templates", "/nonexistent/templates"]),
            &root,
            &["/nonexistent/templates/", "_fps_36_normalized.obj"],
        ),
        (build_args(&["--shard", "2/2"]), &root, &["I/N"]),
        (build_args(&["--template-points", "20"]), &root, &["16, 36, 128"]),
        (changed(15, "5000"), &root, &["--images-per-file 5000"]),
        (changed(13, "0..3"), &root, &["1 <= MIN <= MAX"]),
        (
            vec!["dataset".into(), "check".into(), "nothing".into()],
            &root,
            &["nothing/manifest.json"],
        ),
    ];
    for (args, cwd, want) in cases {
        fails(args, cwd, want);
    }
    // The reference templates are read, checked and copied.
    let templates = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/template_FPS");
    if templates.is_dir() {
        let mut with_templates = build_args(&["--templates", templates.to_str().unwrap()]);
        with_templates[9] = "2".into();
        run_ok(sarnet(&root).args(with_templates));
        let copied = std::fs::read(root.join("ds/templates/mug_fps_36_normalized.obj")).unwrap();
        assert_eq!(copied, std::fs::read(templates.join("mug_fps_36_normalized.obj")).unwrap());
    }
}

#[test]
fn help_explains_every_build_option() {
    let out = run_ok(sarnet(Path::new(".")).args(["dataset", "build", "--help"]));
    let help = String::from_utf8_lossy(&out.stdout);
    for opt in [
        "--source",
        "--split",
        "--out",
        "--images",
        "--seed",
        "--objects-per-image",
        "--shard",
        "--templates",
        "--template-points",
        "--keep-images",
        "--noise",
        "--config",
        "--images-per-file",
        "--lists",
        "--up-axis",
        "--quiet",
    ] {
        let lines: Vec<&str> = help.lines().collect();
        let at = lines
            .iter()
            .position(|l| l.trim_start().starts_with(opt))
            .unwrap_or_else(|| panic!("{opt} missing from --help"));
        let text = lines.get(at + 1).map_or("", |l| l.trim());
        assert!(text.len() > 20 && !text.starts_with('-'), "{opt} is not explained:\n{help}");
    }
    let out = run_ok(sarnet(Path::new(".")).args(["dataset", "config"]));
    assert!(String::from_utf8_lossy(&out.stdout).contains("\"sym_operator\""));
}

/// `build_args` with another seed.
fn build_args_seed(seed: &str, extra: &[&str]) -> Vec<String> {
    let mut a = build_args(extra);
    let i = a.iter().position(|s| s == "--seed").expect("--seed");
    a[i + 1] = seed.to_string();
    a
}

/// #12 rows: a second writer of the same task stops at once naming the holder; a damaged
/// finished shard of an unfinished build is rebuilt, not accepted; a shard of another build
/// is refused by merge; `build.json` of another build is never overwritten.
#[test]
fn second_writers_damaged_and_foreign_shards_are_refused() {
    let reference = reference();
    let (root, ds) = fresh_with_ds("dataset_cli_writers");
    {
        // This test process holds the lock of the unsharded task.
        let _held = sarnet_renderer::output_lock::OutputLock::acquire(
            &ds,
            Some("shard-0-of-1"),
            "dataset build (test holder)",
        )
        .unwrap();
        let out = run(sarnet(&root).args(build_args(&[])));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "built beside a holder");
        assert!(
            err.contains("another sarnet run is writing here")
                && err.contains(&format!("PID {}", std::process::id()))
                && err.contains("dataset build (test holder)"),
            "{err}"
        );
        // Another shard task of the same build is not blocked by it.
        run_ok(sarnet(&root).args(build_args(&["--shard", "0/2"])));
    }
    // Another seed into the same folder is refused by build.json, which stays.
    let build_json = std::fs::read(ds.join("build.json")).unwrap();
    let out = run(sarnet(&root).args(build_args_seed("8", &["--shard", "1/2"])));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("seed: 7 vs 8"), "{err}");
    assert_eq!(std::fs::read(ds.join("build.json")).unwrap(), build_json);

    // A flipped byte in a finished shard: the rerun says so and builds it again.
    let shard = ds.join("shard-00002.safetensors");
    let mut bytes = std::fs::read(&shard).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x10;
    std::fs::write(&shard, &bytes).unwrap();
    let out = run_ok(sarnet(&root).args(build_args(&["--shard", "0/2"])));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("shard-00002.safetensors: SHA-256") && err.contains("building it again"),
        "{err}"
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["files_built"], 1, "{summary}");

    // Shards 1, 3, 5 from a build with another seed, copied in whole (records included).
    let other = fresh("dataset_cli_writers_other");
    run_ok(sarnet(&other).args(build_args_seed("8", &["--shard", "1/2"])));
    for k in [1, 3, 5] {
        for ext in ["safetensors", "jsonl", "sha256"] {
            let name = format!("shard-{k:05}.{ext}");
            std::fs::copy(other.join("ds").join(&name), ds.join(&name)).unwrap();
        }
    }
    let out = run(sarnet(&root).args(["dataset", "merge", "--out", "ds"]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("shard-00001.safetensors: written by another build"),
        "{err}"
    );
    assert!(!ds.join("manifest.json").exists());
    // The right shards, then the merge gives the single build's bytes.
    run_ok(sarnet(&root).args(build_args(&["--shard", "1/2"])));
    run_ok(sarnet(&root).args(["dataset", "merge", "--out", "ds"]));
    assert_same_tree(&ds, reference);
}
