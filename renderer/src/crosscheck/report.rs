//! Writing a comparison: `report.json` and `diff.png`.

use super::compare::{Comparison, DepthReport};
use super::diffmap;
use crate::atomic_file::write_bytes_atomic;
use crate::image_io;
use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};

/// `report.json`: the inputs, the comparison and the difference image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportFile {
    /// What was compared, e.g. "sarnet (wgpu)" and "blender cycles".
    pub a: String,
    pub b: String,
    /// Input files (depth and masks) of A and B.
    pub inputs: Vec<PathBuf>,
    #[serde(flatten)]
    pub report: DepthReport,
    /// The difference image beside the report.
    pub diff_png: String,
    /// |Δ| at which the difference image saturates (mm).
    pub diff_png_scale_mm: f32,
    /// Legend of the difference image.
    pub diff_png_legend: String,
}

/// The legend written into every report.
pub const LEGEND: &str = "white = equal, red = B deeper, blue = B nearer (saturating at diff_png_scale_mm), \
grey = region boundary (not compared), green = depth only in A, magenta = depth only in B, black = neither";

/// Writes `report.json` and `diff.png` into `dir` (created), atomically.
pub fn write(
    dir: &Path,
    a: &str,
    b: &str,
    inputs: Vec<PathBuf>,
    c: &Comparison,
    scale_mm: f32,
) -> io::Result<ReportFile> {
    std::fs::create_dir_all(dir)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
    let rgb = diffmap::render(&c.pixels, scale_mm);
    image_io::write_png_rgb8(&dir.join("diff.png"), c.report.width, c.report.height, &rgb)?;
    let file = ReportFile {
        a: a.into(),
        b: b.into(),
        inputs,
        report: c.report.clone(),
        diff_png: "diff.png".into(),
        diff_png_scale_mm: scale_mm,
        diff_png_legend: LEGEND.into(),
    };
    let mut json = serde_json::to_string_pretty(&file).map_err(io::Error::other)?;
    json.push('\n');
    write_bytes_atomic(&dir.join("report.json"), json.as_bytes())?;
    Ok(file)
}
