//! End-to-end tests of inference: ground-truth network outputs recover the stored pose,
//! `sarnet predict` sees the cloud the dataset builder saw, and `sarnet eval` writes its
//! files; bad input to `predict` gets a clear message.

mod common;

use common::{procedural_build, run_err, run_ok, sarnet};
use nalgebra::{Matrix3, Matrix4, Vector3};
use rand::SeedableRng;
use sarnet_renderer::normalisation::Normalisation;
use sarnet_renderer::Category;
use sarnet_trainer::data;
use sarnet_trainer::pose::{estimate_pose, InstanceOutputs, RotationSource};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// A small validation set with its images kept (built once for all tests), and an untrained
/// model file beside it.
fn fixture() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static F: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    F.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        run_ok(sarnet(tmp.path()).args(procedural_build(
            "val",
            "6",
            "3",
            &["--objects-per-image", "2..4", "--images-per-file", "6", "--keep-images", "--quiet"],
        )));
        let model = tmp.path().join("untrained.safetensors");
        sarnet_trainer::model::save_model(
            &model,
            &sarnet_trainer::model::HostWeights::reference_init(0),
        )
        .unwrap();
        let ds = tmp.path().join("ds");
        (tmp, ds, model)
    })
}

/// `sarnet predict` in `cwd` with `model`, one image's `depth` and `mask` files and the
/// templates of the dataset `ds`.
fn predict(cwd: &Path, model: &Path, depth: &str, mask: &str, ds: &Path) -> Command {
    let mut c = sarnet(cwd);
    c.arg("predict")
        .arg("--model")
        .arg(model)
        .args(["--depth", depth, "--mask", mask])
        .arg("--templates")
        .arg(ds);
    c
}

/// The file of image `index` of the fixture set `ds` that ends in `suffix` (`_depth.png`,
/// `_mask.png`, `_meta.txt`).
fn image_file(ds: &Path, index: u32, suffix: &str) -> String {
    format!("{}{suffix}", ds.join(format!("images/00000/{index:04}")).display())
}

fn v3(p: &[f32]) -> Vector3<f64> {
    Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

#[test]
fn ground_truth_outputs_recover_the_stored_pose() {
    let (_, ds, _) = fixture();
    let set = data::open(ds).unwrap();
    assert!(set.len() >= 8, "only {} instances", set.len());
    let (mut worst_deg, mut worst_mm, mut worst_size_mm) = (0.0f64, 0.0f64, 0.0f64);
    for index in 0..set.len() {
        let (sample, category, template) = data::read(&set, index).unwrap();
        let truth = &sample;
        let r_gl = Matrix3::from_row_slice(&data::rotation_rows(&sample).map(f64::from));
        let template: Vec<Vector3<f64>> = template.iter().map(|p| v3(p)).collect();
        let _ = category;
        // The outputs a perfect network gives: SA = R·K, every vote on OC, size OS.
        let sa: Vec<Vector3<f64>> = template.iter().map(|k| r_gl * k).collect();
        let votes = vec![v3(&sample.center); 2 * 1024];
        let outputs =
            InstanceOutputs { template: &template, sa: &sa, votes: &votes, size: v3(&sample.size) };
        let obs = Normalisation { centre: v3(&truth.centroid), scale: truth.radius as f64 };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(index as u64);
        let est = estimate_pose(&outputs, &obs, &Normalisation::IDENTITY, &mut rng).unwrap();
        assert_eq!(est.rotation_source, RotationSource::Ransac);
        let gt = Matrix4::from_fn(|r, c| f64::from(truth.pose_cv[r][c]));
        let r_gt: Matrix3<f64> = gt.fixed_view::<3, 3>(0, 0).into_owned();
        let t_gt: Vector3<f64> = gt.fixed_view::<3, 1>(0, 3).into_owned();
        // Geodesic angle by atan2 of the skew and symmetric parts: well conditioned near 0,
        // unlike acos of the trace (which turns f32 rounding of R into 0.01°).
        let m = est.rotation_cv * r_gt.transpose();
        let sin = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)])
            .norm()
            / 2.0;
        let angle = sin.atan2((m.trace() - 1.0) / 2.0).to_degrees();
        worst_deg = worst_deg.max(angle);
        worst_mm = worst_mm.max((est.translation_cv - t_gt).norm() * 1000.0);
        let size = v3(&truth.extents) * truth.nocs_scale as f64;
        worst_size_mm = worst_size_mm.max((est.size_m - size).abs().max() * 1000.0);
    }
    eprintln!(
        "{} instances: worst {worst_deg:.2e}°, {worst_mm:.2e} mm, size {worst_size_mm:.2e} mm",
        set.len()
    );
    assert!(worst_deg < 0.01, "rotation off by {worst_deg}°");
    assert!(worst_mm < 0.01, "translation off by {worst_mm} mm");
    assert!(worst_size_mm < 0.01, "size off by {worst_size_mm} mm");
}

#[test]
fn predict_back_projects_the_cloud_the_dataset_stored() {
    let (tmp, ds, model) = fixture();
    let set = data::open(ds).unwrap();
    // An instance with fewer pixels than stored points (wrap-padded): the dataset holds all
    // of them, so every point predict sees must be one of them (depth PNG rounds to 1 mm).
    let distinct = |i: usize| {
        let mut bits: Vec<[u32; 3]> = set
            .sample(i)
            .unwrap()
            .points
            .iter()
            .map(|p| [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()])
            .collect();
        bits.sort_unstable();
        bits.dedup();
        bits.len()
    };
    let index =
        (0..set.len()).find(|&i| distinct(i) < set.stored_points()).expect("a small instance");
    let sample = set.sample(index).unwrap();
    let truth = &sample;
    let stored: Vec<Vector3<f64>> =
        sample.points.iter().map(|p| v3(&truth.centroid) + v3(p) * truth.radius as f64).collect();
    let category = Category::from_index(usize::from(sample.category)).unwrap().name();
    let out = tmp.path().join("pose.json");
    let overlay = tmp.path().join("overlay.png");
    let depth = image_file(ds, truth.image_index, "_depth.png");
    let mask = image_file(ds, truth.image_index, "_mask.png");
    let stdout = run_ok(
        predict(tmp.path(), model, &depth, &mask, ds)
            .args(["--instance", &truth.instance_id.to_string()])
            .args(["--category", category, "--intrinsics", "camera"])
            .arg("--out")
            .arg(&out)
            .arg("--overlay")
            .arg(&overlay),
    )
    .stdout;
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(json, serde_json::from_slice::<serde_json::Value>(&stdout).unwrap());
    assert_eq!(json["category"], category);
    let pose = json["pose_cv"].as_array().unwrap();
    assert_eq!(pose[3], serde_json::json!([0.0, 0.0, 0.0, 1.0]));
    let png = sarnet_renderer::image_io::read_png(&overlay, None).unwrap();
    assert_eq!((png.width, png.height, png.channels), (640, 480, 3));

    // The cloud predict builds, through the library, against the stored one.
    let (w, h, depth_m) = {
        let d = sarnet_renderer::image_io::read_png(Path::new(&depth), None).unwrap();
        let m: Vec<f32> = d
            .samples
            .chunks_exact(3)
            .map(|p| (256 * p[1] as u32 + p[0] as u32) as f32 / 1000.0)
            .collect();
        (d.width as usize, d.height as usize, m)
    };
    let ids: Vec<u16> =
        sarnet_renderer::image_io::read_png(Path::new(&mask), None).unwrap().samples;
    let image =
        sarnet_trainer::eval::DepthAndMask { width: w, height: h, depth_m: &depth_m, mask: &ids };
    let camera = set.intrinsics();
    assert_eq!(camera, sarnet_renderer::Intrinsics::preset("camera").unwrap());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    // As `sarnet predict` without purification: back-projection, then both normalisations.
    let back_projected = sarnet_trainer::eval::observation::back_project_instance(
        &image,
        truth.instance_id as u16,
        &camera,
        2048,
        &mut rng,
    )
    .unwrap();
    let (cloud, _) = sarnet_trainer::eval::purify::purify(
        back_projected,
        usize::from(truth.category),
        &sarnet_trainer::eval::Purifier::NONE,
    )
    .unwrap();
    let mut worst = 0.0f64;
    for p in &cloud.points {
        let q = cloud.seg.denormalise(&cloud.obs.denormalise(p));
        let nearest = stored.iter().map(|s| (s - q).norm()).fold(f64::INFINITY, f64::min);
        worst = worst.max(nearest);
    }
    eprintln!(
        "instance {index}: {} pixels, worst distance to a stored point {:.3} mm",
        cloud.valid_pixels,
        worst * 1000.0
    );
    assert!(worst < 0.0015, "predict's cloud is {:.3} mm away from the stored one", worst * 1000.0);
}

#[test]
fn predict_names_the_problem_with_bad_input() {
    let (tmp, ds, model) = fixture();
    let depth = image_file(ds, 0, "_depth.png");
    let mask = image_file(ds, 0, "_mask.png");
    // `sarnet predict` with `mask` and `extra`, which must fail; its stderr.
    let fails = |mask: &str, extra: &[&str]| {
        run_err(predict(tmp.path(), model, &depth, mask, ds).args(["--out", "p.json"]).args(extra))
    };
    let err = fails(&mask, &["--instance", "77", "--category", "mug"]);
    assert!(err.contains("no pixel with instance id 77"), "{err}");
    let err = fails(
        &mask,
        &["--instance", "1", "--category", "mug", "--intrinsics", "320,240,300,300,160,120"],
    );
    assert!(err.contains("640x480") && err.contains("320x240"), "{err}");
    let err = fails(&mask, &["--instance", "1", "--category", "teapot"]);
    assert!(err.contains("unknown category 'teapot'"), "{err}");
    // Point counts are bounded before any work (10 million points once took 10 GB).
    for points in ["10000000", "8"] {
        let err = fails(&mask, &["--instance", "1", "--category", "mug", "--points", points]);
        assert!(err.contains("--points must be between 32 and 65536"), "{points}: {err}");
    }
    let meta = image_file(ds, 0, "_meta.txt");
    let err = fails(&meta, &["--category", "mug", "--instance", "1"]);
    assert!(err.contains("_meta.txt") && err.contains("not a PNG"), "{err}");
}

#[test]
fn predict_reports_what_each_purification_stage_kept() {
    let (tmp, ds, model) = fixture();
    let depth = image_file(ds, 0, "_depth.png");
    let mask = image_file(ds, 0, "_mask.png");
    let segmenter = tmp.path().join("segmenter.safetensors");
    let checkpoint = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("trainer/tests/fixtures/segmenter/checkpoint.pth");
    let report = run_ok(
        sarnet(tmp.path())
            .arg("import-torch")
            .arg("--checkpoint")
            .arg(&checkpoint)
            .arg("--out")
            .arg(&segmenter),
    )
    .stdout;
    let report: serde_json::Value = serde_json::from_slice(&report).unwrap();
    assert_eq!(
        (report["network"].as_str(), report["parameters"].as_u64()),
        (Some("segmenter"), Some(1_687_564))
    );
    let set = data::open(ds).unwrap();
    let (sample, _, _) = data::read(&set, 0).unwrap();
    let category = Category::from_index(usize::from(sample.category)).unwrap().name();
    let id = sample.instance_id.to_string();
    // `sarnet predict` of this instance with `model` and `extra`.
    let predict_instance = |model: &Path, extra: &[&str]| {
        let mut c = predict(tmp.path(), model, &depth, &mask, ds);
        c.args(["--instance", &id, "--category", category, "--out", "p.json"]).args(extra);
        c
    };
    let pose = |extra: &[&str]| -> serde_json::Value {
        serde_json::from_slice(&run_ok(&mut predict_instance(model, extra)).stdout).unwrap()
    };
    // Default: the outlier filter runs (predict is for real data) and drops some points.
    let filtered = pose(&[]);
    let kept = &filtered["points_kept"];
    assert_eq!(kept["mask"], 2048);
    assert!(kept["segmenter"].is_null());
    let after = kept["outlier_filter"].as_u64().unwrap();
    assert!((1000..2048).contains(&after), "{kept}");
    assert_eq!(filtered["points"], after);
    // Off: the mask's points go to the network as they are.
    let plain = pose(&["--no-outlier-filter"]);
    assert_eq!(
        plain["points_kept"],
        serde_json::json!({"mask": 2048, "segmenter": null, "gap_cut": null, "outlier_filter": null})
    );
    assert_eq!(plain["points"], 2048);
    // With the (untrained, reference-initialised) segmenter: its count is reported, the gap
    // cut runs on what it kept and the filter on what the cut kept.
    let seg_file = segmenter.to_str().unwrap();
    let seg = pose(&["--segmenter", seg_file]);
    let kept = &seg["points_kept"];
    let n_seg = kept["segmenter"].as_u64().unwrap();
    let n_gap = kept["gap_cut"].as_u64().unwrap();
    assert!(n_seg <= 2048 && n_gap <= n_seg, "{kept}");
    assert!(kept["outlier_filter"].as_u64().unwrap() <= n_gap, "{kept}");
    let uncut = pose(&["--segmenter", seg_file, "--no-gap-cut"]);
    assert!(uncut["points_kept"]["gap_cut"].is_null(), "{uncut}");
    assert_eq!(uncut["points_kept"]["segmenter"], n_seg);

    // The two model files swapped, and a segmenter below its smallest point count, are named.
    let fails = |model: &Path, extra: &[&str]| run_err(&mut predict_instance(model, extra));
    let e = fails(&segmenter, &[]);
    assert!(e.contains("segmenter.safetensors") && e.contains("not a SAR-Net pose model"), "{e}");
    let e = fails(model, &["--segmenter", model.to_str().unwrap()]);
    assert!(e.contains("untrained.safetensors") && e.contains("not a 3D-GCN segmenter"), "{e}");
    let e = fails(model, &["--segmenter", segmenter.to_str().unwrap(), "--points", "512"]);
    assert!(e.contains("512 points are too few for the segmenter"), "{e}");
}

#[test]
fn eval_writes_results_metrics_and_errors() {
    let (tmp, ds, _) = fixture();
    // `sarnet eval` of the untrained model into `out`; its stdout.
    let eval = |out: &Path| {
        run_ok(sarnet(tmp.path()).args([
            "eval",
            "--untrained",
            "0",
            "--data",
            ds.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--points",
            "128",
            "--quiet",
        ]))
        .stdout
    };
    // Too few points is refused before any work (train and predict need 32).
    let out = sarnet(tmp.path())
        .args(["eval", "--untrained", "0", "--data", ds.to_str().unwrap(), "--out", "few"])
        .args(["--points", "1", "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--points 1 is too few"), "{err}");
    assert!(!tmp.path().join("few").exists());
    let out = tmp.path().join("eval");
    let stdout = eval(&out);
    let text = String::from_utf8_lossy(&stdout);
    assert!(text.contains("rot° med"), "{text}");
    let set = data::open(ds).unwrap();
    let lines = std::fs::read_to_string(out.join("instances.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), set.len());
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results.as_array().unwrap().len(), 6, "one record per image");
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    assert!(
        metrics["mAP"]["iou25"]["mean"].is_number() || metrics["mAP"]["iou25"]["mean"].is_null()
    );
    let errors: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("errors.json")).unwrap()).unwrap();
    assert_eq!(errors["all"]["instances"].as_u64().unwrap() as usize, set.len());
    // The results file scores the same through `sarnet metrics`.
    let again = tmp.path().join("again");
    run_ok(sarnet(tmp.path()).args([
        "metrics",
        "--input",
        out.join("results.json").to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]));
    assert_eq!(
        std::fs::read(again.join("metrics.json")).unwrap(),
        std::fs::read(out.join("metrics.json")).unwrap()
    );
    // Same seed, same bytes.
    let out2 = tmp.path().join("eval2");
    eval(&out2);
    assert_eq!(
        std::fs::read(out.join("instances.jsonl")).unwrap(),
        std::fs::read(out2.join("instances.jsonl")).unwrap()
    );
}

#[test]
fn eval_needs_templates_only_for_the_categories_a_set_holds() {
    let tmp = tempfile::tempdir().unwrap();
    // A config whose only category is the bottle: the set lists one template.
    let mut config: serde_json::Value =
        serde_json::from_str(sarnet_renderer::dataset::config::DEFAULT_CONFIG_JSON).unwrap();
    for c in ["bowl", "camera", "can", "laptop", "mug"] {
        config["categories"][c]["weight"] = serde_json::json!(0.0);
    }
    std::fs::write(tmp.path().join("bottles.json"), config.to_string()).unwrap();
    run_ok(sarnet(tmp.path()).args(procedural_build(
        "val",
        "3",
        "5",
        &["--config", "bottles.json", "--quiet"],
    )));
    let set = data::open(&tmp.path().join("ds")).unwrap();
    assert_eq!(set.templates().keys().copied().collect::<Vec<_>>(), [Category::Bottle]);
    run_ok(sarnet(tmp.path()).args([
        "eval",
        "--untrained",
        "0",
        "--data",
        "ds",
        "--out",
        "eval",
        "--points",
        "64",
        "--quiet",
    ]));
    let lines = std::fs::read_to_string(tmp.path().join("eval/instances.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), set.len());
    assert!(lines.lines().all(|l| l.contains("\"category\":\"bottle\"")), "{lines}");
}
