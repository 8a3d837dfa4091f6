//! `sarnet demo` end to end at a tiny size: every file of the report is written, the
//! metrics are in the `sarnet metrics` format, and a rerun resumes every stage and gives
//! the same bytes.

mod common;

use common::{run_ok, sarnet};
use std::path::Path;
use std::process::{Command, Output};

/// `sarnet demo` at a tiny size into `d`, which must succeed.
fn demo(cwd: &Path) -> Output {
    run_ok(sarnet(cwd).args([
        "demo",
        "--out",
        "d",
        "--train-images",
        "24",
        "--val-images",
        "6",
        "--epochs",
        "2",
        "--points",
        "64",
        "--batch",
        "8",
        "--overlays",
        "2",
        "--segmenter-samples",
        "8",
        "--segmenter-epochs",
        "1",
        "--segmenter-points",
        "816",
        "--quiet",
    ]))
}

#[test]
fn tiny_demo_writes_report_and_metrics_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let first = demo(tmp.path());
    let d = tmp.path().join("d");
    for f in [
        "report.md",
        "metrics.json",
        "run/model.safetensors",
        "run/log.jsonl",
        "run/curves.png",
        "eval-trained/results.json",
        "eval-trained/errors.json",
        "eval-untrained/metrics.json",
        "overlays/val-0000.png",
        "overlays/val-0001.png",
        "segmenter/model.safetensors",
        "segmenter/log.jsonl",
        "eval-detector-masks/results.json",
        "eval-detector-masks-segmenter/results.json",
    ] {
        assert!(d.join(f).is_file(), "{f} missing");
    }
    let report = std::fs::read_to_string(d.join("report.md")).unwrap();
    for needle in [
        "| median rotation error (°) |",
        "| mAP 10deg5cm (%) |",
        "![loss curves](run/curves.png)",
        "overlays/val-0001.png",
        "| trained SAR-Net on the validation set | true masks | detector masks | detector masks + segmenter |",
        "| within 10° and 5 cm (%) |",
    ] {
        assert!(report.contains(needle), "report.md lacks {needle}:\n{report}");
    }
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("metrics.json")).unwrap()).unwrap();
    for key in "iou25 iou50 iou75 5deg2cm 5deg5cm 10deg2cm 10deg5cm 10deg10cm".split(' ') {
        assert!(metrics["mAP"][key].get("mean").is_some(), "metrics.json lacks mAP.{key}.mean");
    }
    assert!(metrics["acc"].get("10deg10cm").is_none());
    let stderr = String::from_utf8_lossy(&first.stderr);
    assert!(stderr.contains("4 files built, 0 present"), "{stderr}");

    // The trained model predicts from a validation image; its templates are found next to it.
    let meta = std::fs::read_to_string(d.join("val/images/00000/0000_meta.txt")).unwrap();
    let first: Vec<&str> = meta.lines().next().unwrap().split_whitespace().collect();
    let category = ["bottle", "bowl", "camera", "can", "laptop", "mug"]
        [first[1].parse::<usize>().unwrap() - 1];
    let out = Command::new(env!("CARGO_BIN_EXE_sarnet"))
        .current_dir(tmp.path())
        .args([
            "predict",
            "--model",
            "d/run/model.safetensors",
            "--depth",
            "d/val/images/00000/0000_depth.png",
        ])
        .args([
            "--mask",
            "d/val/images/00000/0000_mask.png",
            "--instance",
            first[0],
            "--category",
            category,
        ])
        .args(["--out", "pose.json", "--overlay", "overlay.png"])
        .output()
        .unwrap();
    assert!(out.status.success(), "predict failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let pose: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("pose.json")).unwrap()).unwrap();
    assert_eq!(pose["category"], category);
    assert!(tmp.path().join("overlay.png").is_file());
    let log = std::fs::read_to_string(d.join("run/log.jsonl")).unwrap();
    assert!(log.lines().all(|l| l.contains("\"val_pose\"")), "log.jsonl lacks val_pose:\n{log}");

    // A rerun finds both datasets complete and training finished, and reproduces the files.
    let metrics_before = std::fs::read(d.join("metrics.json")).unwrap();
    let model_before = std::fs::read(d.join("run/model.safetensors")).unwrap();
    let seg_before = std::fs::read(d.join("segmenter/model.safetensors")).unwrap();
    let report_before = std::fs::read_to_string(d.join("report.md")).unwrap();
    let second = demo(tmp.path());
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert!(
        stderr.contains("0 files built, 4 present") && stderr.contains("(resuming)"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(d.join("metrics.json")).unwrap(), metrics_before);
    assert_eq!(std::fs::read(d.join("run/model.safetensors")).unwrap(), model_before);
    assert_eq!(std::fs::read(d.join("segmenter/model.safetensors")).unwrap(), seg_before);
    // The tables (everything but the wall times) are the same.
    let tables =
        |r: &str| r.lines().filter(|l| l.starts_with('|')).map(String::from).collect::<Vec<_>>();
    let report = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert_eq!(tables(&report), tables(&report_before));
}
