//! `RUN/curves.png`: the per-epoch curves of `log.jsonl`, redrawn after every epoch.
//!
//! Left panel: the training losses (total, sa, sc, oc, os; solid) and, when the run has a
//! validation set, the validation losses (dashed, same colours), on a log scale. Right panel:
//! the learning rate (log scale, left axis) and the training throughput in samples/s
//! (linear, right axis). Drawn with the metrics plots' renderer (embedded font, no system
//! fonts) and written atomically.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use super::log::{EpochRecord, LossRecord};
use crate::metrics::plots::{draw_legend, legend_line, FONT};
use crate::model::error::{Error, Result};
use crate::model::storage::write_atomic;

/// Width and height of `curves.png` in pixels (two 640×480 panels side by side).
pub const CURVES_SIZE: (u32, u32) = (1280, 480);

/// The file name inside the run folder.
pub const CURVES_FILE: &str = "curves.png";

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Draws the grid and axes of a per-epoch panel: epochs along x, `$y_desc`
/// along y with its labels written by `$y_format`.
macro_rules! draw_epoch_mesh {
    ($chart:expr, $y_desc:expr, $y_format:expr) => {
        $chart
            .configure_mesh()
            .x_desc("epoch")
            .y_desc($y_desc)
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .x_labels(10)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter($y_format)
            .light_line_style(RGBColor(245, 245, 245))
            .draw()
    };
}
/// Draws `$line` labelled `$label` (with `$legend` as its legend sample), then `$markers`
/// on its points, through `$chart.$draw` (`draw_series`, or `draw_secondary_series` for the
/// right axis).
macro_rules! draw_marked_line {
    ($chart:expr, $draw:ident, $line:expr, $label:expr, $legend:expr, $markers:expr) => {{
        $chart.$draw($line).map_err(|e| e.to_string())?.label($label).legend($legend);
        $chart.$draw($markers).map_err(|e| e.to_string())
    }};
}
type DrawResult = std::result::Result<(), String>;

fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is a valid TTF; a failure would only lose text.
        let _ = register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    });
}

/// The five losses, their names and colours (matplotlib's first five).
const LOSSES: [(&str, RGBColor); 5] = [
    ("total", RGBColor(0, 0, 0)),
    ("sa", RGBColor(31, 119, 180)),
    ("sc", RGBColor(255, 127, 14)),
    ("oc", RGBColor(44, 160, 44)),
    ("os", RGBColor(214, 39, 40)),
];

fn loss_value(l: &LossRecord, k: usize) -> f64 {
    [l.total, l.sa, l.sc, l.oc, l.os][k]
}

/// Draws the curves of `log` and writes them to `path` as a PNG of [`CURVES_SIZE`].
pub fn write_curves(path: &Path, log: &[EpochRecord]) -> Result<()> {
    register_fonts();
    let (w, h) = CURVES_SIZE;
    let png = crate::metrics::plots::render(w, h, path, |root| {
        let (left, right) = root.split_horizontally(w / 2);
        draw_losses(&left, log)?;
        draw_rates(&right, log)
    })
    .map_err(|e| Error::format(path, e.to_string()))?;
    write_atomic(path, &png)
}

/// The x range: epochs are drawn 1-based (the value after epoch e is at e + 1).
fn x_range(log: &[EpochRecord]) -> std::ops::Range<f64> {
    let first = log.first().map_or(1, |r| r.epoch + 1) as f64;
    let last = log.last().map_or(1, |r| r.epoch + 1) as f64;
    if last > first {
        first..last
    } else {
        first - 0.5..first + 0.5
    }
}

/// A log-scale range covering the positive, finite `values`, with some margin.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return 1e-3..1.0;
    }
    let (lo, hi) = if hi / lo < 10.0 {
        let mid = (lo * hi).sqrt();
        (lo.min(mid / 3.2), hi.max(mid * 3.2))
    } else {
        (lo, hi)
    };
    lo / 1.2..hi * 1.2
}

fn points(log: &[EpochRecord], f: impl Fn(&EpochRecord) -> Option<f64>) -> Vec<(f64, f64)> {
    log.iter()
        .filter_map(|r| f(r).map(|v| ((r.epoch + 1) as f64, v)))
        .filter(|(_, v)| v.is_finite() && *v > 0.0)
        .collect()
}

fn sci(v: &f64) -> String {
    format!("{v:.0e}")
}

fn draw_losses(area: &Area, log: &[EpochRecord]) -> DrawResult {
    let s = |e: &dyn std::fmt::Display| e.to_string();
    let all = log.iter().flat_map(|r| {
        let val = r.val.iter().flat_map(|v| (0..5).map(move |k| loss_value(v, k)));
        (0..5).map(|k| loss_value(&r.train, k)).chain(val).collect::<Vec<_>>()
    });
    let mut chart = ChartBuilder::on(area)
        .caption("Losses", (FONT, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(x_range(log), log_range(all).log_scale())
        .map_err(|e| s(&e))?;
    draw_epoch_mesh!(chart, "loss (log scale)", &|v| format!("{v:.3}")).map_err(|e| s(&e))?;
    let has_val = log.iter().any(|r| r.val.is_some());
    for (k, (name, color)) in LOSSES.iter().enumerate() {
        let width = if k == 0 { 3 } else { 2 };
        let train = points(log, |r| Some(loss_value(&r.train, k)));
        draw_marked_line!(
            chart,
            draw_series,
            LineSeries::new(train.clone(), color.stroke_width(width)),
            format!("train {name}"),
            legend_line(*color, width, 18),
            train.iter().map(|&p| Circle::new(p, 2, color.filled()))
        )?;
        if has_val {
            let val = points(log, |r| r.val.map(|v| loss_value(&v, k)));
            draw_marked_line!(
                chart,
                draw_series,
                DashedLineSeries::new(val.clone(), 6, 4, color.stroke_width(width)),
                format!("val {name}"),
                legend_line(*color, width, 7),
                val.iter().map(|&p| Cross::new(p, 3, color.stroke_width(1)))
            )?;
        }
    }
    draw_legend!(chart, SeriesLabelPosition::UpperRight, 12).map_err(|e| s(&e))?;
    Ok(())
}

fn draw_rates(area: &Area, log: &[EpochRecord]) -> DrawResult {
    let s = |e: &dyn std::fmt::Display| e.to_string();
    let lr_color = RGBColor(148, 103, 189);
    let sps_color = RGBColor(140, 86, 75);
    let sps_max = log
        .iter()
        .map(|r| r.throughput.samples_per_second)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption("Learning rate and throughput", (FONT, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .right_y_label_area_size(56)
        .build_cartesian_2d(x_range(log), log_range(log.iter().map(|r| r.lr)).log_scale())
        .map_err(|e| s(&e))?
        .set_secondary_coord(x_range(log), 0.0..(sps_max * 1.15).max(1e-6));
    draw_epoch_mesh!(chart, "learning rate (log scale)", &sci).map_err(|e| s(&e))?;
    chart
        .configure_secondary_axes()
        .y_desc("samples/s")
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .y_label_formatter(&|v| format!("{v:.1}"))
        .draw()
        .map_err(|e| s(&e))?;
    let lr = points(log, |r| Some(r.lr));
    draw_marked_line!(
        chart,
        draw_series,
        LineSeries::new(lr.clone(), lr_color.stroke_width(2)),
        "learning rate",
        legend_line(lr_color, 2, 18),
        lr.iter().map(|&p| Circle::new(p, 2, lr_color.filled()))
    )?;
    let sps = points(log, |r| Some(r.throughput.samples_per_second));
    draw_marked_line!(
        chart,
        draw_secondary_series,
        DashedLineSeries::new(sps.clone(), 6, 4, sps_color.stroke_width(2)),
        "samples/s (right axis)",
        legend_line(sps_color, 2, 7),
        sps.iter().map(|&p| Circle::new(p, 2, sps_color.filled()))
    )?;
    draw_legend!(chart, SeriesLabelPosition::UpperRight, 12).map_err(|e| s(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A log line, built from JSON so fields added to the record later keep their defaults.
    fn record(epoch: u64, val: bool) -> EpochRecord {
        let l = |f: f64| serde_json::json!({"total": 4.0 * f, "sa": f, "sc": f, "oc": f, "os": f});
        serde_json::from_value(serde_json::json!({
            "epoch": epoch,
            "lr": 4e-4 * 0.75f64.powi((epoch / 4) as i32),
            "train": l(1.0 / (epoch + 1) as f64),
            "val": if val { l(1.2 / (epoch + 1) as f64) } else { serde_json::Value::Null },
            "samples": 64,
            "seconds": 2.0,
            "samples_per_second": 32.0 + epoch as f64,
        }))
        .unwrap()
    }

    #[test]
    fn writes_a_png_of_the_documented_size_with_and_without_validation() {
        let dir = tempfile::tempdir().unwrap();
        for (n, val) in [(1, false), (1, true), (12, true), (12, false)] {
            let path = dir.path().join(format!("c{n}{val}.png"));
            let log: Vec<_> = (0..n).map(|e| record(e, val)).collect();
            write_curves(&path, &log).unwrap();
            let decoder =
                png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
            let reader = decoder.read_info().unwrap();
            assert_eq!((reader.info().width, reader.info().height), CURVES_SIZE);
        }
        // An empty log or non-positive values still draw.
        write_curves(&dir.path().join("empty.png"), &[]).unwrap();
        let mut odd = record(0, true);
        odd.train.oc = 0.0;
        odd.train.sa = f64::NAN;
        write_curves(&dir.path().join("odd.png"), &[odd]).unwrap();
    }
}
