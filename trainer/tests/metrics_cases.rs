//! Hand-computed cases of the NOCS evaluation (spec §5).

use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};
use sarnet_renderer::Category;
use sarnet_trainer::metrics::boxes::{evaluation_iou, iou_3d, IouMode};
use sarnet_trainer::metrics::errors::{pose_error, PoseError};
use sarnet_trainer::metrics::matching::{iou_matches, pose_matches};
use sarnet_trainer::metrics::{
    ap, evaluate, evaluate_file, parse_records, write_plots, Error, EvalOptions, ImageRecord,
    Statistic, SummaryMetric,
};

fn pose(r: Matrix3<f64>, scale: f64, t: Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(r * scale));
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&t);
    m
}

fn ry(deg: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Vector3::y_axis(), deg.to_radians()).into_inner()
}

fn rows(m: &Matrix4<f64>) -> [[f64; 4]; 4] {
    let mut out = [[0.0; 4]; 4];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    out
}

const T: Vector3<f64> = Vector3::new(0.0, 0.0, 1.0);

#[test]
fn identical_boxes_have_iou_one() {
    let p = pose(Rotation3::from_euler_angles(0.3, 0.2, 0.1).into_inner(), 1.0, T);
    for mode in [IouMode::Fixed, IouMode::NocsBug] {
        let iou = iou_3d(&p, &[1.0, 2.0, 3.0], &p, &[1.0, 2.0, 3.0], mode);
        assert!((iou - 1.0).abs() < 1e-12, "{mode:?}: {iou}");
    }
}

#[test]
fn half_width_shift_gives_one_third() {
    // Overlap 0.5 of width 1: intersection 0.5·2·3 = 3, union 6 + 6 − 3 = 9.
    let a = pose(Matrix3::identity(), 1.0, T);
    let b = pose(Matrix3::identity(), 1.0, T + Vector3::new(0.5, 0.0, 0.0));
    let iou = iou_3d(&a, &[1.0, 2.0, 3.0], &b, &[1.0, 2.0, 3.0], IouMode::Fixed);
    assert!((iou - 1.0 / 3.0).abs() < 1e-12, "{iou}");
    // Disjoint boxes: 0.
    let c = pose(Matrix3::identity(), 1.0, T + Vector3::new(1.5, 0.0, 0.0));
    assert_eq!(iou_3d(&a, &[1.0, 2.0, 3.0], &c, &[1.0, 2.0, 3.0], IouMode::Fixed), 0.0);
}

#[test]
fn nocs_bug_iou_differs_from_fixed() {
    // Cube of side 2 shifted by 0.5 along x. Fixed: 1.5·2·2 / (8 + 8 − 6) = 0.6.
    let a = pose(Matrix3::identity(), 1.0, Vector3::zeros());
    let b = pose(Matrix3::identity(), 1.0, Vector3::new(0.5, 0.0, 0.0));
    let cube = [2.0, 2.0, 2.0];
    assert!((iou_3d(&a, &cube, &b, &cube, IouMode::Fixed) - 0.6).abs() < 1e-12);
    // NOCS bug: per-corner max/min over (x, y, z). Corner (+1, +1, +1) of the first cube
    // has max = min = 1, so its "volume" is 0, and the overlap of that corner is
    // min(1, 1.5) − max(1, 1) = 0, so the intersection is 0: the "IoU" is 0.
    assert_eq!(iou_3d(&a, &cube, &b, &cube, IouMode::NocsBug), 0.0);
    // A box turned 45° about y against the same box unturned: fixed = 8 / 16 = 0.5
    // (the turned cube's camera-axis box is 2√2 × 2 × 2√2 and contains the other).
    let turned = pose(ry(45.0), 1.0, Vector3::zeros());
    let fixed = iou_3d(&turned, &cube, &a, &cube, IouMode::Fixed);
    let bug = iou_3d(&turned, &cube, &a, &cube, IouMode::NocsBug);
    assert!((fixed - 0.5).abs() < 1e-12, "{fixed}");
    assert!((bug - fixed).abs() > 0.1, "bug {bug} vs fixed {fixed}");
}

/// GT: NOCS scale 0.2 inside the pose, normalised size (0.5, 1, 0.3), so the metric size
/// is (0.1, 0.2, 0.06). Prediction: the same object turned 90° about its y axis.
/// For a non-symmetric object the camera boxes are 0.06×0.2×0.1 and 0.1×0.2×0.06:
/// IoU = (0.06·0.2·0.06) / (2·0.1·0.2·0.06 − 0.06·0.2·0.06) = 0.06/0.14 = 3/7.
fn turned_pair() -> (Matrix4<f64>, [f64; 3], Matrix4<f64>, [f64; 3]) {
    let gt = pose(Matrix3::identity(), 0.2, T);
    let pred = pose(ry(90.0), 1.0, T);
    (pred, [0.1, 0.2, 0.06], gt, [0.5, 1.0, 0.3])
}

#[test]
fn symmetric_bottle_keeps_iou_and_zero_error_laptop_does_not() {
    let (pred, ps, gt, gs) = turned_pair();
    let bottle_sym = Category::Bottle.is_y_symmetric_instance(true);
    let iou = evaluation_iou(&pred, &ps, &gt, &gs, bottle_sym, IouMode::Fixed);
    assert!((iou - 1.0).abs() < 1e-9, "{iou}");
    let e = pose_error(&pred, &gt, bottle_sym).unwrap();
    assert!(e.degrees.abs() < 1e-6 && e.cm.abs() < 1e-12, "{e:?}");

    let laptop_sym = Category::Laptop.is_y_symmetric_instance(true);
    let iou = evaluation_iou(&pred, &ps, &gt, &gs, laptop_sym, IouMode::Fixed);
    assert!((iou - 3.0 / 7.0).abs() < 1e-9, "{iou}");
    let e = pose_error(&pred, &gt, laptop_sym).unwrap();
    assert!((e.degrees - 90.0).abs() < 1e-9, "{e:?}");
}

#[test]
fn mug_handle_visibility_switches_symmetry() {
    let (pred, ps, gt, gs) = turned_pair();
    let visible = Category::Mug.is_y_symmetric_instance(true);
    let hidden = Category::Mug.is_y_symmetric_instance(false);
    assert!(
        (evaluation_iou(&pred, &ps, &gt, &gs, visible, IouMode::Fixed) - 3.0 / 7.0).abs() < 1e-9
    );
    assert!((pose_error(&pred, &gt, visible).unwrap().degrees - 90.0).abs() < 1e-9);
    assert!((evaluation_iou(&pred, &ps, &gt, &gs, hidden, IouMode::Fixed) - 1.0).abs() < 1e-9);
    assert!(pose_error(&pred, &gt, hidden).unwrap().degrees.abs() < 1e-6);
}

#[test]
fn y_axis_error_for_symmetric_tilt_and_translation_in_cm() {
    // Tilt the y axis by 30° about x and move 3 cm: symmetric error 30°, shift 3 cm.
    let gt = pose(Matrix3::identity(), 0.3, T);
    let r = Rotation3::from_axis_angle(&Vector3::x_axis(), 30f64.to_radians()).into_inner();
    let pred = pose(r * ry(70.0), 1.0, T + Vector3::new(0.0, 0.03, 0.0));
    let e = pose_error(&pred, &gt, true).unwrap();
    assert!((e.degrees - 30.0).abs() < 1e-9 && (e.cm - 3.0).abs() < 1e-9, "{e:?}");
}

#[test]
fn bad_bottom_row_is_an_error_not_a_panic() {
    let good = pose(Matrix3::identity(), 1.0, T);
    let mut bad = good;
    bad[(3, 3)] = 2.0;
    let err = pose_error(&good, &bad, false).unwrap_err();
    assert_eq!(err.row, [0.0, 0.0, 0.0, 2.0]);
    assert!(pose_error(&bad, &good, false).is_err());
}

#[test]
fn iou_matching_is_strict_and_stops_at_first_below() {
    // IoU exactly τ does not match; just above does.
    assert_eq!(iou_matches(&[vec![0.5]], 1, &[0.5])[0].pred, vec![None]);
    assert_eq!(iou_matches(&[vec![0.5]], 1, &[0.49])[0].pred, vec![Some(0)]);
    // Equal to τ moves on to the next GT, which is below τ: stop, no match.
    assert_eq!(iou_matches(&[vec![0.5, 0.4]], 2, &[0.5])[0].pred, vec![None]);
    // p0 takes g0; p1's best g0 is taken, its next g1 is below τ: unmatched.
    let m = &iou_matches(&[vec![0.9, 0.8], vec![0.85, 0.1]], 2, &[0.5])[0];
    assert_eq!(m.pred, vec![Some(0), None]);
    assert_eq!(m.gt, vec![Some(0), None]);
    // Same at τ = 0.05: p1 falls through to g1 (0.1 > 0.05).
    let m = &iou_matches(&[vec![0.9, 0.8], vec![0.85, 0.1]], 2, &[0.05])[0];
    assert_eq!(m.pred, vec![Some(0), Some(1)]);
    // Negative (no pose) and NaN IoUs never match.
    let m = &iou_matches(&[vec![-1.0, f32::NAN]], 2, &[0.0])[0];
    assert_eq!(m.pred, vec![None]);
}

#[test]
fn pose_matching_visits_by_error_sum_and_continues() {
    let e = |degrees, cm| PoseError { degrees, cm };
    // Order by deg + cm: g0 (12) then g1 (13). At (5°, 10 cm) g0 fails on degrees,
    // `continue` tries g1, which qualifies (bounds inclusive).
    let errors = vec![vec![e(12.0, 0.0), e(3.0, 10.0)]];
    let m = pose_matches(&errors, 2, &[5.0, 20.0], &[10.0]);
    assert_eq!(m[0][0].pred, vec![Some(1)]);
    // At (20°, 10 cm) both qualify; g0 comes first in the order.
    assert_eq!(m[1][0].pred, vec![Some(0)]);
    // Two predictions, one GT: the first (best score) takes it.
    let errors = vec![vec![e(1.0, 1.0)], vec![e(0.5, 0.5)]];
    let m = pose_matches(&errors, 1, &[5.0], &[5.0]);
    assert_eq!(m[0][0].pred, vec![Some(0), None]);
}

#[test]
fn hand_ranking_gives_known_ap() {
    // 3 GTs; by score: TP, FP, TP, FP (scores given out of order on purpose).
    // precision 1, 1/2, 2/3, 1/2 and recall 1/3, 1/3, 2/3, 2/3; after padding and the
    // right running max, precision at the recall steps 1/3, 2/3, 1 is 1, 2/3, 0:
    // AP = 1/3·1 + 1/3·2/3 + 1/3·0 = 5/9; accuracy = 2/4.
    let scores = [0.7, 0.9, 0.6, 0.8];
    let matched = [true, true, false, false];
    let order = ap::score_order(&scores);
    let sorted: Vec<bool> = order.iter().map(|&k| matched[k]).collect();
    assert_eq!(sorted, vec![true, false, true, false]);
    assert!((ap::average_precision(&sorted, 3).unwrap() - 5.0 / 9.0).abs() < 1e-12);
    assert_eq!(ap::accuracy(&sorted), Some(0.5));
}

fn record(
    gt: &[(Category, Matrix4<f64>, [f64; 3], bool)],
    pred: &[(Category, Matrix4<f64>, [f64; 3], f64)],
) -> ImageRecord {
    ImageRecord {
        gt_class_ids: gt.iter().map(|g| g.0.nocs_class_id()).collect(),
        gt_rts: gt.iter().map(|g| rows(&g.1)).collect(),
        gt_scales: gt.iter().map(|g| g.2).collect(),
        gt_handle_visibility: gt.iter().map(|g| g.3).collect(),
        pred_class_ids: pred.iter().map(|p| p.0.nocs_class_id()).collect(),
        pred_rts: pred.iter().map(|p| rows(&p.1)).collect(),
        pred_scales: pred.iter().map(|p| p.2).collect(),
        pred_scores: pred.iter().map(|p| p.3).collect(),
    }
}

/// Image 0: a bottle predicted perfectly but turned 90° about y, a laptop turned 90°
/// (IoU 3/7), and a zero-pose laptop prediction (the reference's failure quirk).
/// Image 1: a second bottle that is missed and a false-positive bottle far away.
fn small_dataset() -> Vec<ImageRecord> {
    let (pred, ps, gt, gs) = turned_pair();
    let off = Vector3::new(1.0, 0.0, 0.0);
    let shift = |m: Matrix4<f64>| {
        let mut m = m;
        m[(0, 3)] += off.x;
        m
    };
    vec![
        record(
            &[(Category::Bottle, gt, gs, true), (Category::Laptop, shift(gt), gs, true)],
            &[
                (Category::Bottle, pred, ps, 0.9),
                (Category::Laptop, shift(pred), ps, 0.8),
                (Category::Laptop, Matrix4::zeros(), [0.0; 3], 0.1),
            ],
        ),
        record(
            &[(Category::Bottle, gt, gs, true)],
            &[(Category::Bottle, shift(shift(pred)), ps, 0.95)],
        ),
    ]
}

#[test]
fn evaluation_end_to_end() {
    let res = evaluate(&small_dataset(), &EvalOptions::default()).unwrap();
    let v = |s, m, c| res.value(s, m, Some(c)).unwrap();
    // Bottle: 2 GTs; by score: FP (0.95), TP (0.9). AP = 1/2 · 1/2 = 0.25, acc 1/2.
    assert!((v(Statistic::Ap, SummaryMetric::Iou50, Category::Bottle) - 0.25).abs() < 1e-12);
    assert!((v(Statistic::Acc, SummaryMetric::Iou75, Category::Bottle) - 0.5).abs() < 1e-12);
    let exact = |s: Statistic, m: SummaryMetric, c: Category, want: f64| {
        assert_eq!(v(s, m, c), want, "{s:?} {m:?} {c:?}");
    };
    // Pose: only the IoU-matched bottle pair enters (1 GT, 1 prediction), error 0°, 0 cm.
    assert_eq!(res.class(Category::Bottle).num_pose_gt, 1);
    exact(Statistic::Ap, SummaryMetric::Deg5Cm2, Category::Bottle, 1.0);
    exact(Statistic::Acc, SummaryMetric::Deg5Cm2, Category::Bottle, 1.0);
    // Laptop: IoU 3/7 ≈ 0.43 matches at 0.25, not at 0.50; the zero pose never matches.
    exact(Statistic::Ap, SummaryMetric::Iou25, Category::Laptop, 1.0);
    exact(Statistic::Acc, SummaryMetric::Iou25, Category::Laptop, 0.5);
    exact(Statistic::Ap, SummaryMetric::Iou50, Category::Laptop, 0.0);
    // Laptop pose: 90° off, so nothing up to 10°; accuracy over the 1 IoU-matched prediction.
    exact(Statistic::Ap, SummaryMetric::Deg10Cm10, Category::Laptop, 0.0);
    exact(Statistic::Acc, SummaryMetric::Deg10Cm5, Category::Laptop, 0.0);
    let c = res.class(Category::Laptop).curves.as_ref().unwrap();
    let (d360, cm100) = (res.thresholds.degrees.len() - 1, res.thresholds.cm.len() - 1);
    assert_eq!(c.pose_ap[d360][0], 1.0, "any rotation, 0 cm");
    assert_eq!(c.pose_ap[60][cm100], 0.0, "60° is not enough for a 90° error");
    // Classes without GT: no curves, out of the mean.
    assert!(res.class(Category::Mug).curves.is_none());
    let mean = res.value(Statistic::Ap, SummaryMetric::Iou25, None).unwrap();
    let bottle = v(Statistic::Ap, SummaryMetric::Iou25, Category::Bottle);
    assert!((mean - (bottle + 1.0) / 2.0).abs() < 1e-12);

    // metrics.json shape, in percent, null for classes without GT.
    let json = serde_json::to_value(res.to_metrics_json()).unwrap();
    let map = json["mAP"].as_object().unwrap();
    let acc = json["acc"].as_object().unwrap();
    assert_eq!(json.as_object().unwrap().len(), 2);
    assert_eq!(map.len(), 8);
    assert_eq!(acc.len(), 7);
    assert!(acc.get("10deg10cm").is_none());
    for key in
        ["iou25", "iou50", "iou75", "5deg2cm", "5deg5cm", "10deg2cm", "10deg5cm", "10deg10cm"]
    {
        let row = map[key].as_object().unwrap();
        let names: Vec<&str> = row.keys().map(|k| k.as_str()).collect();
        for n in ["bottle", "bowl", "camera", "can", "laptop", "mug", "mean"] {
            assert!(names.contains(&n), "{key} lacks {n}");
        }
        assert!(row["mug"].is_null());
    }
    assert!((map["iou50"]["bottle"].as_f64().unwrap() - 25.0).abs() < 1e-9);
    assert_eq!(acc["iou25"]["laptop"].as_f64().unwrap(), 50.0);

    let table = res.table();
    assert!(
        table.contains("mAP iou25")
            && table.contains("Acc 10deg5cm")
            && !table.contains("Acc 10deg10cm")
    );
    assert!(table.lines().next().unwrap().contains("laptop"));
    assert!(table.contains('-'));
}

#[test]
fn nocs_iou_option_changes_results() {
    let opts = EvalOptions { iou_mode: IouMode::NocsBug, ..EvalOptions::default() };
    let fixed = evaluate(&small_dataset(), &EvalOptions::default()).unwrap();
    let bug = evaluate(&small_dataset(), &opts).unwrap();
    assert_ne!(fixed.class(Category::Laptop).curves, bug.class(Category::Laptop).curves);
}

#[test]
fn pose_with_bad_bottom_row_fails_evaluation_with_context() {
    let mut data = small_dataset();
    data[1].pred_rts[0] = data[0].pred_rts[0];
    data[1].pred_rts[0][3] = [0.0, 0.0, 0.0, 2.0];
    // Homogeneous division keeps the box where it was, so it IoU-matches and the pose
    // error check then fires.
    data[1].pred_rts[0][0][3] *= 2.0;
    data[1].pred_rts[0][1][3] *= 2.0;
    data[1].pred_rts[0][2][3] *= 2.0;
    for r in 0..3 {
        for c in 0..3 {
            data[1].pred_rts[0][r][c] *= 2.0;
        }
    }
    let err = evaluate(&data, &EvalOptions::default()).unwrap_err();
    assert!(matches!(err, Error::Pose { record: 1, pred: 0, gt: 0, .. }), "{err}");
}

#[test]
fn evaluate_file_reads_json_and_reports_parse_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("results.json");
    std::fs::write(&path, serde_json::to_string(&small_dataset()).unwrap()).unwrap();
    let from_file = evaluate_file(&path, &EvalOptions::default()).unwrap();
    assert_eq!(from_file, evaluate(&small_dataset(), &EvalOptions::default()).unwrap());
    assert_eq!(parse_records(&std::fs::read_to_string(&path).unwrap()).unwrap(), small_dataset());

    let mut bad: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    bad[1]["pred_scales"][0] = serde_json::json!("big");
    std::fs::write(&path, bad.to_string()).unwrap();
    let msg = evaluate_file(&path, &EvalOptions::default()).unwrap_err().to_string();
    assert!(msg.contains("record 1") && msg.contains("pred_scales[0]"), "{msg}");
    assert!(evaluate_file(&dir.path().join("missing.json"), &EvalOptions::default()).is_err());
}

#[test]
fn empty_input_has_no_mean() {
    let res = evaluate(&[], &EvalOptions::default()).unwrap();
    assert!(res.mean.is_none());
    let json = serde_json::to_value(res.to_metrics_json()).unwrap();
    assert!(json["mAP"]["iou25"]["mean"].is_null());
}

#[test]
fn plots_and_metrics_json_are_written() {
    let res = evaluate(&small_dataset(), &EvalOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let files = write_plots(&out, &res).unwrap();
    let names: Vec<String> =
        files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["mAP.png", "ap_iou.png", "ap_rotation.png", "ap_translation.png"]);
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert!(bytes.len() > 5000, "{} is only {} bytes", f.display(), bytes.len());
    }
    let json_path = out.join("metrics.json");
    res.write_metrics_json(&json_path).unwrap();
    let back: sarnet_trainer::metrics::MetricsJson =
        serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    assert_eq!(back, res.to_metrics_json());
    // No temporary files left behind.
    let left: Vec<_> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left.len(), 5, "{left:?}");
    if let Ok(keep) = std::env::var("SARNET_KEEP_PLOTS") {
        for f in &files {
            std::fs::copy(f, std::path::Path::new(&keep).join(f.file_name().unwrap())).unwrap();
        }
    }
}
