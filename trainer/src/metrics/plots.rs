//! NOCS-style AP curves as PNG files.
//!
//! Three panels, one line per class with GT plus the mean (thick black):
//! AP against the 3D IoU threshold (0..1), against the rotation threshold (0..60°, at
//! the "any translation" 100 cm threshold) and against the translation threshold
//! (0..10 cm, at the "any rotation" 360° threshold), as NOCS's `plot_mAP` draws them.
//!
//! Rendering uses plotters' bitmap backend with the `ab_glyph` text renderer and the
//! Ubuntu Light font embedded by `epaint_default_fonts`, so no system font (fontconfig)
//! is needed; the RGB buffer is encoded with the `png` crate and written atomically.

use super::evaluate::{Curves, EvalResult};
use super::report::write_atomic;
use super::{Error, Result};
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use sarnet_renderer::Category;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// Font family name the embedded font is registered under (also as "sans-serif").
pub(crate) const FONT: &str = "sarnet-sans";

/// Draws a chart's series legend as every sarnet plot does (a translucent
/// white box with a light grey border) at `$position`, in `FONT` at `$size`.
macro_rules! draw_legend {
    ($chart:expr, $position:expr, $size:expr) => {
        $chart
            .configure_series_labels()
            .position($position)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font((FONT, $size))
            .draw()
    };
}
pub(crate) use draw_legend;

/// The legend mark of a line series: a `length`-pixel stroke of `color`.
pub(crate) fn legend_line(
    color: RGBColor,
    width: u32,
    length: i32,
) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + length, y)], color.stroke_width(width))
}
const PANEL: (u32, u32) = (640, 480);

/// Which curve a panel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Panel {
    Iou,
    Rotation,
    Translation,
}

impl Panel {
    const ALL: [Panel; 3] = [Panel::Iou, Panel::Rotation, Panel::Translation];

    fn file(self) -> &'static str {
        match self {
            Panel::Iou => "ap_iou.png",
            Panel::Rotation => "ap_rotation.png",
            Panel::Translation => "ap_translation.png",
        }
    }
}

fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for name in [FONT, "sans-serif", "serif", "monospace"] {
            // The embedded font is a valid TTF; a failure would only lose text.
            let _ = register_font(name, FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
        }
    });
}

/// Writes `mAP.png` (the three panels side by side) and one PNG per panel
/// (`ap_iou.png`, `ap_rotation.png`, `ap_translation.png`) into `dir`, creating it if
/// needed. Returns the written paths. Classes without GT are left out.
pub fn write_plots(dir: &Path, result: &EvalResult) -> Result<Vec<PathBuf>> {
    register_fonts();
    std::fs::create_dir_all(dir).map_err(crate::model::error::Error::io(dir))?;
    let mut written = Vec::new();

    let path = dir.join("mAP.png");
    let (w, h) = (PANEL.0 * 3, PANEL.1);
    let png = render(w, h, &path, |root| {
        let areas = root.split_evenly((1, 3));
        for (area, panel) in areas.iter().zip(Panel::ALL) {
            draw_panel(area, result, panel)?;
        }
        Ok(())
    })?;
    write_atomic(&path, &png)?;
    written.push(path);

    for panel in Panel::ALL {
        let path = dir.join(panel.file());
        let png = render(PANEL.0, PANEL.1, &path, |root| draw_panel(root, result, panel))?;
        write_atomic(&path, &png)?;
        written.push(path);
    }
    Ok(written)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

pub(crate) fn render(
    w: u32,
    h: u32,
    path: &Path,
    draw: impl FnOnce(&Area) -> std::result::Result<(), String>,
) -> Result<Vec<u8>> {
    let plot_err = |message: String| Error::Plot { path: path.to_path_buf(), message };
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(e.to_string()))?;
        draw(&root).map_err(plot_err)?;
        root.present().map_err(|e| plot_err(e.to_string()))?;
    }
    let mut png = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(|e| plot_err(e.to_string()))?;
        writer.write_image_data(&buf).map_err(|e| plot_err(e.to_string()))?;
        writer.finish().map_err(|e| plot_err(e.to_string()))?;
    }
    Ok(png)
}

/// (x values, y values in percent) of one panel for one set of curves.
fn series(result: &EvalResult, curves: &Curves, panel: Panel) -> Vec<(f64, f64)> {
    let t = &result.thresholds;
    match panel {
        Panel::Iou => t.iou.iter().zip(&curves.iou_ap).map(|(&x, &y)| (x, y * 100.0)).collect(),
        Panel::Rotation => {
            let any_cm = t.cm.len() - 1;
            (0..t.degrees.len() - 1)
                .map(|d| (t.degrees[d], curves.pose_ap[d][any_cm] * 100.0))
                .collect()
        }
        Panel::Translation => {
            let any_deg = t.degrees.len() - 1;
            (0..t.cm.len() - 1).map(|c| (t.cm[c], curves.pose_ap[any_deg][c] * 100.0)).collect()
        }
    }
}

fn class_color(c: Category) -> RGBColor {
    match c {
        Category::Bottle => RGBColor(31, 119, 180),
        Category::Bowl => RGBColor(255, 127, 14),
        Category::Camera => RGBColor(44, 160, 44),
        Category::Can => RGBColor(214, 39, 40),
        Category::Laptop => RGBColor(148, 103, 189),
        Category::Mug => RGBColor(140, 86, 75),
    }
}

fn draw_panel(area: &Area, result: &EvalResult, panel: Panel) -> std::result::Result<(), String> {
    let s = |e: &dyn std::fmt::Display| e.to_string();
    let (title, x_desc, x_max) = match panel {
        Panel::Iou => ("3D IoU", "IoU threshold", 1.0),
        Panel::Rotation => ("Rotation", "rotation error threshold (degrees)", 60.0),
        Panel::Translation => ("Translation", "translation error threshold (cm)", 10.0),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..x_max, 0.0..102.0)
        .map_err(|e| s(&e))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("AP (%)")
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .x_labels(11)
        .y_labels(11)
        .x_label_formatter(&|v| {
            if x_max > 1.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        })
        .y_label_formatter(&|v| format!("{v:.0}"))
        .light_line_style(RGBColor(245, 245, 245))
        .draw()
        .map_err(|e| s(&e))?;

    for cr in &result.classes {
        let Some(curves) = &cr.curves else { continue };
        let color = class_color(cr.class);
        chart
            .draw_series(LineSeries::new(series(result, curves, panel), color.stroke_width(2)))
            .map_err(|e| s(&e))?
            .label(cr.class.name())
            .legend(legend_line(color, 2, 18));
    }
    if let Some(mean) = &result.mean {
        chart
            .draw_series(LineSeries::new(series(result, mean, panel), BLACK.stroke_width(3)))
            .map_err(|e| s(&e))?
            .label("mean")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(3)));
    }
    let position = if panel == Panel::Iou {
        SeriesLabelPosition::LowerLeft
    } else {
        SeriesLabelPosition::LowerRight
    };
    draw_legend!(chart, position, 13).map_err(|e| s(&e))?;
    Ok(())
}
