//! Overlay pictures: a posed 3D box and the object axes drawn over a colour image or a
//! colour-mapped depth image (`sarnet predict --overlay`, the demo's report).

use std::path::Path;

use nalgebra::{Matrix4, Point3, Vector3};
use plotters::prelude::*;

use sarnet_renderer::bbox::{box_corners, BOX_EDGES};
use sarnet_renderer::camera::Intrinsics;

/// An RGB8 picture, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Picture {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// `width · height · 3` bytes.
    pub rgb: Vec<u8>,
}

/// Box colours of [`Picture::draw_pose`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoxStyle {
    /// A prediction: magenta box, red/green/blue axes.
    Prediction,
    /// Ground truth: thin white box, no axes.
    GroundTruth,
}

impl Picture {
    /// Depth (metres, 0 = invalid) mapped to colours: near yellow, far dark blue, invalid
    /// black; the range is the 2nd–98th percentile of the valid depths.
    pub fn from_depth(width: u32, height: u32, depth_m: &[f32]) -> Picture {
        Self::from_depth_masked(width, height, depth_m, |_| true)
    }

    /// As [`Picture::from_depth`], but only pixels `i` with `highlight(i)` are in colour;
    /// the others are gray shades of their depth (objects stand out from the table).
    pub fn from_depth_masked(
        width: u32,
        height: u32,
        depth_m: &[f32],
        highlight: impl Fn(usize) -> bool,
    ) -> Picture {
        let mut valid: Vec<f32> =
            depth_m.iter().copied().filter(|d| *d > 0.0 && d.is_finite()).collect();
        valid.sort_by(f32::total_cmp);
        let (lo, hi) = if valid.is_empty() {
            (0.0, 1.0)
        } else {
            let at = |q: f64| valid[((valid.len() - 1) as f64 * q) as usize];
            (at(0.02), at(0.98).max(at(0.02) + 1e-3))
        };
        let rgb = depth_m
            .iter()
            .enumerate()
            .flat_map(|(i, &d)| {
                if d <= 0.0 || !d.is_finite() {
                    return [0, 0, 0];
                }
                let t = ((d - lo) / (hi - lo)).clamp(0.0, 1.0) as f64;
                if !highlight(i) {
                    let g = (150.0 - 90.0 * t) as u8;
                    return [g, g, g];
                }
                // Yellow (near) → teal → dark blue (far).
                let lerp = |a: f64, b: f64, c: f64| {
                    if t < 0.5 {
                        a + (b - a) * t * 2.0
                    } else {
                        b + (c - b) * (t - 0.5) * 2.0
                    }
                };
                [
                    lerp(250.0, 40.0, 30.0) as u8,
                    lerp(230.0, 160.0, 40.0) as u8,
                    lerp(60.0, 150.0, 110.0) as u8,
                ]
            })
            .collect();
        Picture { width, height, rgb }
    }

    /// Draws the box of extents `size_m` posed by `pose_cv` (object → CV camera) and, for a
    /// prediction, the object axes (x red, y green, z blue; half the box size long).
    pub fn draw_pose(
        &mut self,
        camera: &Intrinsics,
        pose_cv: &Matrix4<f64>,
        size_m: &Vector3<f64>,
        style: BoxStyle,
    ) {
        let project = |p: Vector3<f64>| -> Option<(i32, i32)> {
            let q = pose_cv.transform_point(&Point3::from(p));
            camera.project([q.x, q.y, q.z]).map(|[u, v]| (u.round() as i32, v.round() as i32))
        };
        let corners = box_corners(size_m);
        let (box_colour, width) = match style {
            BoxStyle::Prediction => (RGBColor(255, 0, 200), 2),
            BoxStyle::GroundTruth => (RGBColor(255, 255, 255), 1),
        };
        let mut lines: Vec<(Vector3<f64>, Vector3<f64>, RGBColor, u32)> =
            BOX_EDGES.iter().map(|&(a, b)| (corners[a], corners[b], box_colour, width)).collect();
        if style == BoxStyle::Prediction {
            let l = size_m.max() / 2.0;
            lines.push((Vector3::zeros(), Vector3::x() * l, RGBColor(255, 40, 40), 3));
            lines.push((Vector3::zeros(), Vector3::y() * l, RGBColor(40, 220, 40), 3));
            lines.push((Vector3::zeros(), Vector3::z() * l, RGBColor(60, 90, 255), 3));
        }
        let (w, h) = (self.width, self.height);
        let root = BitMapBackend::with_buffer(&mut self.rgb, (w, h)).into_drawing_area();
        for (a, b, colour, width) in lines {
            if let (Some(pa), Some(pb)) = (project(a), project(b)) {
                // Drawing outside the picture is clipped by the backend.
                let _ = root.draw(&PathElement::new(vec![pa, pb], colour.stroke_width(width)));
            }
        }
        let _ = root.present();
    }

    /// Encodes as PNG and writes atomically.
    pub fn write_png(&self, path: &Path) -> std::io::Result<()> {
        let mut png_bytes = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut png_bytes, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(std::io::Error::other)?;
            writer.write_image_data(&self.rgb).map_err(std::io::Error::other)?;
            writer.finish().map_err(std::io::Error::other)?;
        }
        sarnet_renderer::atomic_file::write_bytes_atomic(path, &png_bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_is_drawn_where_it_projects() {
        let cam = Intrinsics { width: 100, height: 80, fx: 100.0, fy: 100.0, cx: 49.5, cy: 39.5 };
        let mut pic = Picture::from_depth(100, 80, &vec![1.0; 8000]);
        let before = pic.rgb.clone();
        let mut pose = Matrix4::identity();
        pose[(2, 3)] = 1.0;
        pic.draw_pose(&cam, &pose, &Vector3::new(0.2, 0.2, 0.2), BoxStyle::Prediction);
        // The front face's left edge at x = −0.1, z = 0.9: column 49.5 − 11.1 ≈ 38.
        let px = |r: usize, c: usize| &pic.rgb[(r * 100 + c) * 3..(r * 100 + c) * 3 + 3];
        assert_eq!(px(40, 38), &[255, 0, 200]);
        // Far from every line nothing changed.
        assert_eq!(px(2, 2), &before[(2 * 100 + 2) * 3..(2 * 100 + 2) * 3 + 3]);
        assert_ne!(pic.rgb, before);
    }
}
