//! The demo's `report.md` and its untrained-vs-trained table.

use super::segmenter::MaskScore;
use super::{DemoOptions, Timings};
use sarnet_trainer::eval::ErrorSummary;
use sarnet_trainer::metrics::{EvalResult, Statistic, SummaryMetric};
use sarnet_trainer::segmenter::train::SegEpochRecord;
use sarnet_trainer::train::TrainOptions;
use std::fmt::Write as _;

fn fmt(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.1}"))
}

/// The untrained-vs-trained table (markdown).
pub(super) fn side_by_side(m: [&EvalResult; 2], e: [&ErrorSummary; 2]) -> String {
    let mut s = String::from("| validation set | untrained | trained |\n|---|---:|---:|\n");
    type Row = (&'static str, fn(&ErrorSummary) -> f64);
    let rows: [Row; 4] = [
        ("median rotation error (°)", |e| e.all.rotation_deg_median),
        ("median translation error (cm)", |e| e.all.translation_cm_median),
        ("median size error (%)", |e| e.all.size_percent_median),
        ("within 10° and 5 cm (%)", |e| e.all.within_10deg_5cm_percent),
    ];
    for (name, f) in rows {
        let _ = writeln!(s, "| {name} | {:.2} | {:.2} |", f(e[0]), f(e[1]));
    }
    for metric in SummaryMetric::AP {
        let v = |r: &EvalResult| fmt(r.value(Statistic::Ap, metric, None).map(|x| x * 100.0));
        let _ = writeln!(s, "| mAP {} (%) | {} | {} |", metric.key(), v(m[0]), v(m[1]));
    }
    s
}

/// The trained SAR-Net fed three ways, and the segmenter's log.
pub(super) struct MaskTable<'a> {
    pub(super) true_masks: (&'a EvalResult, &'a ErrorSummary),
    pub(super) raw: &'a MaskScore,
    pub(super) purified: &'a MaskScore,
    pub(super) seg_log: &'a [SegEpochRecord],
}

/// The true-mask / detector-mask / purified table (markdown).
pub(super) fn mask_table(t: &MaskTable<'_>) -> String {
    let mut s = String::from(
        "| trained SAR-Net on the validation set | true masks | detector masks | detector masks \
         + segmenter |\n|---|---:|---:|---:|\n",
    );
    let cols: [(&EvalResult, &ErrorSummary); 3] =
        [t.true_masks, (&t.raw.metrics, &t.raw.errors), (&t.purified.metrics, &t.purified.errors)];
    type Row = (&'static str, fn(&ErrorSummary) -> f64);
    let rows: [Row; 3] = [
        ("within 10° and 5 cm (%)", |e| e.all.within_10deg_5cm_percent),
        ("median rotation error (°)", |e| e.all.rotation_deg_median),
        ("median translation error (cm)", |e| e.all.translation_cm_median),
    ];
    for (name, f) in rows {
        let _ = writeln!(
            s,
            "| {name} | {:.2} | {:.2} | {:.2} |",
            f(cols[0].1),
            f(cols[1].1),
            f(cols[2].1)
        );
    }
    let ap = |r: &EvalResult| {
        fmt(r.value(Statistic::Ap, SummaryMetric::Deg10Cm5, None).map(|x| x * 100.0))
    };
    let _ = writeln!(
        s,
        "| mAP {} (%) | {} | {} | {} |",
        SummaryMetric::Deg10Cm5.key(),
        ap(cols[0].0),
        ap(cols[1].0),
        ap(cols[2].0)
    );
    let _ = writeln!(
        s,
        "| points reaching SAR-Net (mean) | stored subset | {} | {} |",
        t.raw.counts.mean_points, t.purified.counts.mean_points
    );
    s
}

#[allow(clippy::too_many_arguments)]
pub(super) fn report_md(
    a: &DemoOptions,
    opts: &TrainOptions,
    train_samples: usize,
    val_samples: usize,
    t: &Timings,
    total: f64,
    m: [&EvalResult; 2],
    e: [&ErrorSummary; 2],
    overlays: &[String],
    masks: &MaskTable<'_>,
) -> String {
    let mut s = String::from("# sarnet demo\n\n");
    let _ = writeln!(
        s,
        "SAR-Net trained and evaluated on the built-in procedural meshes of the six NOCS \
         categories, on the `{}` backend, in {:.1} minutes.\n",
        a.backend,
        total / 60.0
    );
    s.push_str("## What ran\n\n");
    let _ = writeln!(
        s,
        "- Training set: {} rendered images, {train_samples} instances of the procedural train \
         split (`train/`).",
        a.train_images
    );
    let _ = writeln!(
        s,
        "- Validation set: {} images, {val_samples} instances of procedural meshes never seen in \
         training (the val split, `val/`).",
        a.val_images
    );
    let noise = match a.noise {
        sarnet_renderer::dataset::NoiseKind::None => "clean rendered depth".to_string(),
        other => format!(
            "the `{}` sensor model (`--noise`)",
            serde_json::to_string(&other).unwrap_or_default().trim_matches('"')
        ),
    };
    let _ = writeln!(s, "- Depth of both sets: {noise}.");
    let lr = opts.lr.unwrap_or(1e-4 * opts.batch as f64 / 8.0);
    let _ = writeln!(
        s,
        "- Network: the full SAR-Net architecture (4,620,872 parameters), `{}` initialisation. \
         Reduced against the reference recipe (1024 points, batch 32, 623,143 samples, many \
         epochs): {} points per sample, batch {}, {} epochs over {train_samples} samples, \
         learning rate {lr:.1e} (×0.75 every 4 epochs). `sarnet demo --backend wgpu --points \
         1024 --batch 32 --epochs 100 --train-images 20800 --init reference --lr 4e-4` is \
         the full recipe.",
        opts.init.name(),
        opts.points,
        opts.batch,
        opts.epochs
    );
    let _ = writeln!(
        s,
        "- Wall time: training set {:.0} s, validation set {:.0} s, training {:.0} s, \
         evaluation {:.0} s + {:.0} s, segmenter {:.0} s, detector-mask evaluations {:.0} s.\n",
        t.train_set,
        t.val_set,
        t.training,
        t.eval_untrained,
        t.eval_trained,
        t.segmenter,
        t.eval_masks
    );
    s.push_str("## Untrained vs trained\n\n");
    s.push_str(
        "The untrained network is the initialisation training started from. Errors are over \
         all validation instances (rotation about y only for bottle, bowl, can and mugs with a \
         hidden handle); mAP values are means over the six classes, in percent.\n\n",
    );
    s.push_str(&side_by_side(m, e));
    s.push_str("\n## Detector masks and the segmenter\n\n");
    let last = masks.seg_log.last();
    let _ = writeln!(
        s,
        "A reduced 3D-GCN segmenter ({} epochs on the first {} training samples, {} points; \
         `segmenter/model.safetensors`, curves in `segmenter/curves.png`) purifies the points \
         of the validation set's simulated detector masks (loose, wobbly, bleeding onto the \
         table and neighbours, see the dataset config's `detector_mask`). Its last validation \
         point accuracy is {} and object IoU {}. The trained SAR-Net is scored on the true \
         masks, on the detector masks as they are, and on the detector masks after the \
         segmenter and the gap cut (see the README's `predict`; SAR-Net then gets every point \
         that is left, as in the reference){}:\n",
        a.segmenter_epochs,
        a.segmenter_samples,
        a.segmenter_points,
        fmt(last.and_then(|r| r.val_accuracy).map(|v| v * 100.0)) + " %",
        fmt(last.and_then(|r| r.val_object_iou).map(|v| v * 100.0)) + " %",
        if a.noise == sarnet_renderer::dataset::NoiseKind::None {
            ""
        } else {
            "; with the sensor model, both detector-mask columns also pass the statistical \
             outlier filter that the training clouds passed and `predict` applies"
        }
    );
    s.push_str(&mask_table(masks));
    s.push_str("\n## Trained model, per class\n\nNOCS metrics (`eval-trained/metrics.json`, also `metrics.json`):\n\n```\n");
    s.push_str(&m[1].table());
    s.push_str("```\n\nPose errors (`eval-trained/errors.json`):\n\n```\n");
    s.push_str(&e[1].table());
    s.push_str("```\n\nThe same for the untrained network:\n\n```\n");
    s.push_str(&e[0].table());
    s.push_str("```\n\n## Loss curves\n\n![loss curves](run/curves.png)\n\n");
    s.push_str("AP curves of the trained model: `eval-trained/*.png`.\n\n## Overlays\n\n");
    s.push_str("Validation images (depth: objects in colour, near yellow to far blue; the table in gray): predicted box in magenta with the object axes (x red, y green, z blue), true box in white.\n\n");
    for f in overlays {
        let _ = writeln!(s, "![{f}]({f})");
    }
    s
}
