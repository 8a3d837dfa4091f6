//! End-to-end test of `sarnet metrics` on a hand-made results file.

use std::process::Command;

#[test]
fn perfect_and_shifted_predictions_score_as_expected() {
    let dir = tempfile::tempdir().unwrap();
    // Image 1: a laptop (class 5) predicted exactly. Image 2: a mug (class 6)
    // predicted 3 cm off along x, which fails 2 cm but passes 5 cm.
    let s = 0.5; // NOCS scale of the laptop
    let ext = [0.6, 0.4, 0.69];
    let laptop_gt = format!("[[{s},0,0,0.1],[0,{s},0,0],[0,0,{s},0.8],[0,0,0,1]]");
    let laptop_pred = "[[1,0,0,0.1],[0,1,0,0],[0,0,1,0.8],[0,0,0,1]]";
    let pred_ext: Vec<f64> = ext.iter().map(|e| e * s).collect();
    let m = 0.15;
    let mug_gt = format!("[[{m},0,0,0],[0,{m},0,0],[0,0,{m},0.6],[0,0,0,1]]");
    let mug_pred = "[[1,0,0,0.03],[0,1,0,0],[0,0,1,0.6],[0,0,0,1]]";
    let mug_ext = [0.7, 0.5, 0.5];
    let mug_pred_ext: Vec<f64> = mug_ext.iter().map(|e| e * m).collect();
    let json = format!(
        r#"[{{"gt_class_ids": [5], "gt_RTs": [{laptop_gt}], "gt_scales": [{ext:?}], "gt_handle_visibility": [1],
             "pred_class_ids": [5], "pred_RTs": [{laptop_pred}], "pred_scales": [{pred_ext:?}], "pred_scores": [0.9]}},
            {{"gt_class_ids": [6], "gt_RTs": [{mug_gt}], "gt_scales": [{mug_ext:?}], "gt_handle_visibility": [1],
             "pred_class_ids": [6], "pred_RTs": [{mug_pred}], "pred_scales": [{mug_pred_ext:?}], "pred_scores": [0.8]}}]"#
    );
    let input = dir.path().join("results.json");
    std::fs::write(&input, json).unwrap();
    let out = dir.path().join("eval");
    let o = Command::new(env!("CARGO_BIN_EXE_sarnet"))
        .args(["metrics", "--input"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("laptop"));
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    let ap = |k: &str, c: &str| m["mAP"][k][c].as_f64();
    assert_eq!(ap("iou50", "laptop"), Some(100.0));
    assert_eq!(ap("5deg2cm", "laptop"), Some(100.0));
    assert_eq!(ap("5deg2cm", "mug"), Some(0.0));
    assert_eq!(ap("5deg5cm", "mug"), Some(100.0));
    assert_eq!(ap("iou50", "bottle"), None, "no bottle GT: null");
    assert!(m["acc"]["10deg10cm"].is_null(), "acc has no 10deg10cm");
    let pngs = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "png"))
        .count();
    assert!(pngs >= 3, "{pngs} plots");
    // A malformed file names the file.
    std::fs::write(&input, "[{\"gt_class_ids\": 3}]").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_sarnet"))
        .args(["metrics", "--input"])
        .arg(&input)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("results.json") && !err.contains("panicked"),
        "{err}"
    );
}
