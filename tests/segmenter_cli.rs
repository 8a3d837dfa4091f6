//! End-to-end tests of `sarnet train-segmenter` on `--segmentation` sets: the log, curves
//! and model it writes, bit-exact `--resume`, and clear errors.

mod common;

use common::{one_epoch_on_ds, procedural_build, run, run_ok, sarnet};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Train and validation sets with segmentation fields (built once), in a temporary folder.
fn sets() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static S: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    S.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        for (split, images, dir) in [("train", "6", "train"), ("val", "2", "val")] {
            let mut args = procedural_build(
                split,
                images,
                "3",
                &["--objects-per-image", "2..3", "--segmentation", "--quiet"],
            );
            args[7] = dir.to_string(); // the value of --out
            run_ok(sarnet(tmp.path()).args(args));
        }
        let (train, val) = (tmp.path().join("train"), tmp.path().join("val"));
        (tmp, train, val)
    })
}

fn train_args(out: &Path, epochs: &str) -> Vec<String> {
    let (_, train, val) = sets();
    [
        "train-segmenter",
        "--data",
        train.to_str().unwrap(),
        "--val",
        val.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--epochs",
        epochs,
        "--batch",
        "4",
        "--micro-batch",
        "2",
        "--points",
        "816",
        "--lr",
        "0.003",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn log(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("log.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn train_segmenter_logs_validation_iou_and_resumes_bit_for_bit() {
    let (tmp, _, _) = sets();
    let full = tmp.path().join("full");
    run_ok(sarnet(tmp.path()).args(train_args(&full, "2")));
    let records = log(&full);
    assert_eq!(records.len(), 2);
    for r in &records {
        for key in ["val_accuracy", "val_object_iou"] {
            let v = r[key].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&v), "{key} {v}");
        }
    }
    let loss = |i: usize| records[i]["train_loss"].as_f64().unwrap();
    eprintln!("train loss {:.4} -> {:.4}, {records:?}", loss(0), loss(1));
    // From near-uniform logits over 12 labels (ln 12 = 2.48) the loss falls.
    assert!(loss(0) < 3.0 && loss(1) < loss(0), "loss {} -> {}", loss(0), loss(1));
    let png = sarnet_renderer::image_io::read_png(&full.join("curves.png"), None).unwrap();
    assert_eq!((png.width, png.height), (1280, 480));
    let model = sarnet_trainer::segmenter::load_segmenter(&full.join("model.safetensors")).unwrap();
    assert!(!model.categories.is_empty());

    // One epoch, then --resume to two: the same model, byte for byte.
    let part = tmp.path().join("part");
    run_ok(sarnet(tmp.path()).args(train_args(&part, "1")));
    let again = run(sarnet(tmp.path()).args(train_args(&part, "2")));
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(!again.status.success() && err.contains("pass --resume"), "{err}");
    run_ok(sarnet(tmp.path()).args(train_args(&part, "2")).arg("--resume"));
    let bytes = |p: &Path| std::fs::read(p.join("model.safetensors")).unwrap();
    assert!(bytes(&part) == bytes(&full), "the resumed run's model differs");
    let values = |r: &serde_json::Value| {
        ["epoch", "train_loss", "val_loss", "val_accuracy", "val_object_iou"].map(|k| r[k].clone())
    };
    let resumed: Vec<_> = log(&part).iter().map(values).collect();
    assert_eq!(resumed, records.iter().map(values).collect::<Vec<_>>());
}

#[test]
fn train_segmenter_names_a_set_without_segmentation_fields() {
    let tmp = tempfile::tempdir().unwrap();
    run_ok(sarnet(tmp.path()).args(procedural_build("train", "1", "1", &["--quiet"])));
    let out =
        run(sarnet(tmp.path()).args(one_epoch_on_ds("train-segmenter", &["--points", "816"])));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("ds") && err.contains("--segmentation"), "{err}");
}

#[test]
fn eval_scores_simulated_detector_masks_with_and_without_the_segmenter() {
    let (tmp, _, val) = sets();
    let seg = tmp.path().join("seg_for_eval");
    run_ok(sarnet(tmp.path()).args(train_args(&seg, "1")));
    let eval = |name: &str, extra: &[&str]| -> (Vec<serde_json::Value>, String) {
        let out = tmp.path().join(name);
        let o = run_ok(
            sarnet(tmp.path())
                .args(["eval", "--untrained", "0", "--quiet", "--data"])
                .arg(val)
                .arg("--out")
                .arg(&out)
                .args(extra),
        );
        let lines = std::fs::read_to_string(out.join("instances.jsonl")).unwrap();
        let rows = lines.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        (rows, String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let model = seg.join("model.safetensors");
    let (plain, _) = eval("e_true", &[]);
    let (raw, log) = eval("e_sim", &["--masks", "simulated"]);
    assert!(log.contains("purification: {\"instances\""), "{log}");
    let mean_points = |log: &str| -> u64 {
        let line = log.lines().find_map(|l| l.strip_prefix("purification: ")).unwrap();
        serde_json::from_str::<serde_json::Value>(line).unwrap()["mean_points"].as_u64().unwrap()
    };
    // A perfect segmenter keeps the labelled object points only: fewer than the mask holds.
    let (oracle, oracle_log) = eval("e_obj", &["--masks", "simulated-object"]);
    assert_eq!(oracle.len(), raw.len());
    assert_eq!(mean_points(&log), 2048, "{log}");
    assert!(mean_points(&oracle_log) < 2048, "{oracle_log}");
    let (purified, log) =
        eval("e_seg", &["--masks", "simulated", "--segmenter", model.to_str().unwrap()]);
    assert!(log.contains("\"too_few_points\""), "{log}");
    assert_eq!(plain.len(), raw.len());
    assert_eq!(plain.len(), purified.len());
    // Other clouds, other predictions (the network is the same).
    assert_ne!(plain[0]["pred_pose_cv"], raw[0]["pred_pose_cv"]);
    // A pose model given as the segmenter is named.
    let bad = run(sarnet(tmp.path())
        .args(["eval", "--untrained", "0", "--quiet", "--masks", "simulated", "--data"])
        .arg(val)
        .args(["--out", "e_bad", "--segmenter"])
        .arg(seg.join("checkpoints/epoch-0001.safetensors")));
    assert!(!bad.status.success());
}

#[test]
fn bench_predict_prints_every_stage() {
    let tmp = tempfile::tempdir().unwrap();
    let out =
        run_ok(sarnet(tmp.path()).args(["bench", "predict", "--points", "816", "--runs", "1"]));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ms = &report["ms_per_instance"];
    let mut sum = 0.0;
    for stage in ["backproject", "segmenter", "outlier_filter", "sarnet", "pose"] {
        let v = ms[stage].as_f64().unwrap_or_else(|| panic!("{stage} missing: {report}"));
        assert!(v > 0.0, "{stage}: {v}");
        sum += v;
    }
    assert!((ms["total"].as_f64().unwrap() - sum).abs() < 1e-6 * sum.max(1.0), "{report}");
    let kept = report["points_kept"].as_array().unwrap();
    assert!(kept[1].as_u64().unwrap() <= kept[0].as_u64().unwrap());
}
