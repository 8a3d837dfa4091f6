//! `RUN/curves.png` of a segmenter run: the training and validation cross-entropy (left) and
//! the validation point accuracy and object IoU (right), per epoch, redrawn after each.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use super::log::SegEpochRecord;
use crate::metrics::plots::{draw_legend, legend_line, render, FONT};
use crate::model::error::{Error, Result};
use crate::model::storage::write_atomic;

/// Width and height of the picture (two 640×480 panels).
pub const SEG_CURVES_SIZE: (u32, u32) = (1280, 480);

type Series = Vec<(f64, f64)>;

fn series(log: &[SegEpochRecord], f: impl Fn(&SegEpochRecord) -> Option<f64>) -> Series {
    log.iter()
        .filter_map(|r| f(r).map(|v| ((r.epoch + 1) as f64, v)))
        .filter(|p| p.1.is_finite())
        .collect()
}

fn panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    y_desc: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    lines: &[(&str, RGBColor, Series)],
) -> std::result::Result<(), String> {
    let s = |e: &dyn std::fmt::Display| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y)
        .map_err(|e| s(&e))?;
    // About one label per epoch, printed as whole numbers.
    let epochs = (chart.x_range().end - 0.5).round().max(1.0) as usize;
    chart
        .configure_mesh()
        .x_labels(epochs.clamp(2, 10))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .x_desc("epoch")
        .y_desc(y_desc)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .light_line_style(RGBColor(245, 245, 245))
        .draw()
        .map_err(|e| s(&e))?;
    for (name, color, points) in lines {
        chart
            .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))
            .map_err(|e| s(&e))?
            .label(*name)
            .legend(legend_line(*color, 2, 18));
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 2, color.filled())))
            .map_err(|e| s(&e))?;
    }
    draw_legend!(chart, SeriesLabelPosition::UpperRight, 12).map_err(|e| s(&e))?;
    Ok(())
}

/// Draws `log` into `path` (PNG, written atomically).
pub fn write_seg_curves(path: &Path, log: &[SegEpochRecord]) -> Result<()> {
    let _ = register_font(FONT, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    let last = log.last().map_or(1, |r| r.epoch + 1) as f64;
    let x = 0.5..last + 0.5;
    let train = series(log, |r| Some(r.train_loss));
    let val = series(log, |r| r.val_loss);
    let top = train.iter().chain(&val).map(|p| p.1).fold(0.0f64, f64::max).max(1e-3) * 1.1;
    let accuracy = series(log, |r| r.val_accuracy);
    let iou = series(log, |r| r.val_object_iou);
    let (w, h) = SEG_CURVES_SIZE;
    let png = render(w, h, path, |root| {
        let (left, right) = root.split_horizontally(w / 2);
        panel(
            &left,
            "Cross-entropy",
            "loss",
            x.clone(),
            0.0..top,
            &[
                ("train", RGBColor(31, 119, 180), train),
                ("validation", RGBColor(255, 127, 14), val),
            ],
        )?;
        panel(
            &right,
            "Validation",
            "share",
            x,
            0.0..1.0,
            &[
                ("point accuracy", RGBColor(44, 160, 44), accuracy),
                ("object IoU", RGBColor(214, 39, 40), iou),
            ],
        )
    })
    .map_err(|e| Error::format(path, e.to_string()))?;
    write_atomic(path, &png)
}
