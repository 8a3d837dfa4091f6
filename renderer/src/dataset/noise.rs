//! Depth-sensor noise (`--noise none|kinect|realsense`): axial noise that
//! grows with depth, stereo shadows, dropout and mixed ("flying") pixels at
//! depth edges, randomly missing pixels, range limits and 1 mm quantization,
//! with the parameters of the config's `noise` section.
//!
//! The noise of a pixel is a pure function of (seed, image, pixel index)
//! and the clean depth map (a counter-based hash, no sequential stream), so
//! extracting only the object pixels and writing the whole noisy image agree
//! exactly.
//!
//! Stereo shadows come from the geometry: the depth is given in the left
//! imager's frame and the second imager (or the projector) sits at +b along
//! the camera's x axis. A pixel at column u with depth z appears in the
//! second view at x = u − fx·b/z; a closer surface to its right whose
//! second-view columns reach x hides it there. Scanning each row from the
//! right with the smallest second-view column seen so far finds exactly
//! those pixels: a band about fx·b·(1/z_front − 1/z_back) pixels wide left of
//! each foreground edge, and the image's left border band of about fx·b/z
//! pixels the second view does not cover.

use super::config::{NoiseConfigs, NoiseModel};
use super::rng::{hash_unit, splitmix64, Purpose, Stream};
use serde::{Deserialize, Serialize};
use std::cell::{Cell, RefCell};
use std::fmt;
use std::str::FromStr;

/// Which sensor model to apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NoiseKind {
    /// Clean rendered depth (float metres, not quantized).
    #[default]
    None,
    Kinect,
    Realsense,
}

impl NoiseKind {
    /// The model's parameters, None for clean depth.
    pub fn model(self, configs: &NoiseConfigs) -> Option<NoiseModel> {
        match self {
            NoiseKind::None => None,
            NoiseKind::Kinect => Some(configs.kinect),
            NoiseKind::Realsense => Some(configs.realsense),
        }
    }
}

impl FromStr for NoiseKind {
    type Err = String;
    fn from_str(s: &str) -> Result<NoiseKind, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "none" => Ok(NoiseKind::None),
            "kinect" => Ok(NoiseKind::Kinect),
            "realsense" => Ok(NoiseKind::Realsense),
            _ => Err(format!("unknown noise model '{s}' (expected none, kinect or realsense)")),
        }
    }
}

impl fmt::Display for NoiseKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            NoiseKind::None => "none",
            NoiseKind::Kinect => "kinect",
            NoiseKind::Realsense => "realsense",
        })
    }
}

/// The depth an image shows: clean, or through a sensor model.
pub struct DepthSource<'a> {
    depth: &'a [f32],
    width: usize,
    height: usize,
    noise: Option<(NoiseModel, u64)>,
    /// Focal length times the second imager's baseline (0: no stereo shadows).
    fb: f64,
    /// Pixels the second imager cannot see, row by row as first asked for (a row's shadow
    /// depends only on that row, and a build asks only for the rows of its instances' pixels
    /// and detector masks); `shadow_done` per row.
    shadow: RefCell<Vec<bool>>,
    shadow_done: Vec<Cell<bool>>,
    /// With a sensor model, each pixel's depth once computed, as its bit pattern plus one
    /// (0: not yet). The builder asks for an instance's pixels and again for its simulated
    /// detector mask, which covers them and its neighbours' edges.
    known: Vec<Cell<u32>>,
}

/// The pixels of one row of a depth map (metres, 0 = none) that a second imager at +b along
/// x cannot see, into `out`; `fb` is the focal length (pixels) times b.
fn stereo_shadow_row(row: &[f32], fb: f64, out: &mut [bool]) {
    // Smallest second-view column of the valid pixels right of u.
    let mut nearest_right = f64::INFINITY;
    for u in (0..row.len()).rev() {
        let z = f64::from(row[u]);
        if !(z > 0.0 && z.is_finite()) {
            continue;
        }
        let x = u as f64 - fb / z;
        out[u] = x >= nearest_right || x < -0.5;
        nearest_right = nearest_right.min(x);
    }
}

impl<'a> DepthSource<'a> {
    /// Whether a sensor model is applied (the depth is not the clean render).
    pub fn has_sensor_model(&self) -> bool {
        self.noise.is_some()
    }

    /// Depth of a `width`-pixel-wide image with focal length `fx_px` (pixels)
    /// seen through `model` (None: clean); the noise key comes from (seed,
    /// image).
    pub fn new(
        depth: &'a [f32],
        width: u32,
        fx_px: f64,
        model: Option<NoiseModel>,
        seed: u64,
        image: u64,
    ) -> DepthSource<'a> {
        let width = width as usize;
        let noise = model.map(|m| (m, Stream::new(seed, image, Purpose::Noise, 0).next_u64()));
        let fb = match &noise {
            Some((m, _)) if m.stereo_baseline_m > 0.0 && width > 0 => fx_px * m.stereo_baseline_m,
            _ => 0.0,
        };
        let rows = if fb > 0.0 { depth.len() / width } else { 0 };
        let shadow = RefCell::new(vec![false; rows * width]);
        let shadow_done = vec![Cell::new(false); rows];
        let known = if noise.is_some() { vec![Cell::new(0); depth.len()] } else { Vec::new() };
        let height = depth.len() / width.max(1);
        DepthSource { depth, width, height, noise, fb, shadow, shadow_done, known }
    }

    /// Depth of pixel `i` (row-major) in metres; 0 = no measurement.
    pub fn at(&self, i: usize) -> f32 {
        let Some((m, key)) = &self.noise else {
            return self.depth[i];
        };
        let known = self.known[i].get();
        if known != 0 {
            return f32::from_bits(known - 1);
        }
        let z = self.sensor_depth(m, *key, i);
        // Finite and non-negative, so its bit pattern is below u32::MAX.
        self.known[i].set(z.to_bits() + 1);
        z
    }

    /// Depth of pixel `i` through the sensor model `m` with noise key `key`.
    fn sensor_depth(&self, m: &NoiseModel, key: u64, i: usize) -> f32 {
        let z = self.depth[i];
        if !(z > 0.0) {
            return 0.0;
        }
        let z = f64::from(z);
        if z < m.min_range_m || z > m.max_range_m {
            return 0.0;
        }
        let h0 = splitmix64(key ^ (i as u64).wrapping_mul(0xd1b5_4a32_d192_ed03));
        let h1 = splitmix64(h0);
        let h2 = splitmix64(h1);
        if hash_unit(h0) < m.missing {
            return 0.0;
        }
        if self.in_shadow(i) {
            return 0.0;
        }
        let mut z = z;
        if (m.edge_dropout > 0.0 || m.flying_pixels > 0.0) && self.is_edge(i, z, m.edge_threshold_m)
        {
            if hash_unit(h1) < m.edge_dropout {
                return 0.0;
            }
            let h3 = splitmix64(h2 ^ 0x9e37_79b9_7f4a_7c15);
            if hash_unit(h3) < m.flying_pixels {
                if let Some(zn) = self.most_different_neighbour(i, z) {
                    z += hash_unit(splitmix64(h3)) * (zn - z);
                }
            }
        }
        let sigma = m.axial_base_m + m.axial_quadratic_m * (z - m.axial_offset_m).powi(2);
        // Box–Muller with 32-bit halves of one hash: u1 in (0, 1].
        let u1 = ((h2 >> 32) as f64 + 1.0) / 4_294_967_296.0;
        let u2 = (h2 & 0xffff_ffff) as f64 / 4_294_967_296.0;
        let g = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        let mut noisy = z + sigma * g;
        if m.quantization_m > 0.0 {
            noisy = (noisy / m.quantization_m).round() * m.quantization_m;
        }
        if noisy > 0.0 {
            noisy as f32
        } else {
            0.0
        }
    }

    /// Whether the second imager cannot see pixel `i` (its row's shadow computed on first
    /// asking).
    fn in_shadow(&self, i: usize) -> bool {
        let Some(done) = self.shadow_done.get(i / self.width.max(1)) else {
            return false;
        };
        let at = i - i % self.width;
        if !done.get() {
            let row = &self.depth[at..at + self.width];
            stereo_shadow_row(row, self.fb, &mut self.shadow.borrow_mut()[at..at + self.width]);
            done.set(true);
        }
        self.shadow.borrow()[i]
    }

    /// Whether a 4-neighbour of pixel `i` jumps by more than `threshold`
    /// metres (or has no depth).
    fn is_edge(&self, i: usize, z: f64, threshold: f64) -> bool {
        let (u, v) = (i % self.width, i / self.width);
        let check = |j: usize| {
            let n = f64::from(self.depth[j]);
            !(n > 0.0) || (n - z).abs() > threshold
        };
        (u > 0 && check(i - 1))
            || (u + 1 < self.width && check(i + 1))
            || (v > 0 && check(i - self.width))
            || (v + 1 < self.height && check(i + self.width))
    }

    /// The valid 4-neighbour of pixel `i` whose clean depth differs most from
    /// `z` (the first of equals in the order left, right, up, down).
    fn most_different_neighbour(&self, i: usize, z: f64) -> Option<f64> {
        let (u, v) = (i % self.width, i / self.width);
        let candidates = [
            (u > 0).then(|| i - 1),
            (u + 1 < self.width).then(|| i + 1),
            (v > 0).then(|| i - self.width),
            (v + 1 < self.height).then(|| i + self.width),
        ];
        let mut best: Option<f64> = None;
        for j in candidates.into_iter().flatten() {
            let n = f64::from(self.depth[j]);
            if n > 0.0 && best.is_none_or(|b| (n - z).abs() > (b - z).abs()) {
                best = Some(n);
            }
        }
        best
    }

    /// The whole image as this source shows it.
    pub fn image(&self) -> Vec<f32> {
        if self.noise.is_none() {
            return self.depth.to_vec();
        }
        (0..self.depth.len()).map(|i| self.at(i)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::config::DatasetConfig;

    #[test]
    fn axial_noise_matches_the_model_and_is_quantized() {
        let cfg = DatasetConfig::builtin();
        let mut m = NoiseKind::Kinect.model(&cfg.noise).unwrap();
        // Axial noise alone: no border band from the projector's view.
        m.stereo_baseline_m = 0.0;
        let (w, h) = (200u32, 200usize);
        let depth = vec![1.0f32; w as usize * h];
        let src = DepthSource::new(&depth, w, 577.5, Some(m), 3, 9);
        let img = src.image();
        // Quantized to whole millimetres.
        assert!(img.iter().all(|&z| z == 0.0
            || ((f64::from(z) * 1000.0) - (f64::from(z) * 1000.0).round()).abs() < 1e-3));
        let valid: Vec<f64> = img.iter().filter(|&&z| z > 0.0).map(|&z| f64::from(z)).collect();
        let missing = 1.0 - valid.len() as f64 / img.len() as f64;
        // Only random dropout inside (the border has no depth edge).
        assert!((missing - m.missing).abs() < 0.003, "missing {missing}");
        let mean = valid.iter().sum::<f64>() / valid.len() as f64;
        let sd =
            (valid.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / valid.len() as f64).sqrt();
        let expected = m.axial_base_m + m.axial_quadratic_m * (1.0 - m.axial_offset_m).powi(2);
        assert!((mean - 1.0).abs() < 1e-4, "mean {mean}");
        // Quantization adds about q²/12 of variance.
        let with_q = (expected.powi(2) + 1e-6 / 12.0).sqrt();
        assert!((sd / with_q - 1.0).abs() < 0.05, "sd {sd} vs {with_q}");
        // Noise at 2 m is larger than at 1 m.
        let far = vec![2.0f32; w as usize * h];
        let img2 = DepthSource::new(&far, w, 577.5, Some(m), 3, 9).image();
        let v2: Vec<f64> = img2.iter().filter(|&&z| z > 0.0).map(|&z| f64::from(z)).collect();
        let sd2 = (v2.iter().map(|z| (z - 2.0).powi(2)).sum::<f64>() / v2.len() as f64).sqrt();
        assert!(sd2 > 2.0 * sd, "{sd2} vs {sd}");
    }

    #[test]
    fn edges_drop_out_and_pixels_agree_with_the_whole_image() {
        let cfg = DatasetConfig::builtin();
        let mut m = NoiseKind::Realsense.model(&cfg.noise).unwrap();
        m.edge_dropout = 1.0;
        m.missing = 0.0;
        m.stereo_baseline_m = 0.0;
        // A near square (0.5 m) in front of a far wall (1.5 m).
        let w = 64usize;
        let depth: Vec<f32> =
            (0..w * w)
                .map(|i| {
                    if (16..48).contains(&(i % w)) && (16..48).contains(&(i / w)) {
                        0.5
                    } else {
                        1.5
                    }
                })
                .collect();
        let src = DepthSource::new(&depth, w as u32, 577.5, Some(m), 1, 2);
        let img = src.image();
        assert_eq!(img[16 * w + 30], 0.0, "edge pixel of the square kept");
        assert_eq!(img[15 * w + 30], 0.0, "edge pixel of the wall kept");
        assert!(img[30 * w + 30] > 0.49 && img[30 * w + 30] < 0.51);
        for i in (0..w * w).step_by(37) {
            assert_eq!(src.at(i), img[i]);
        }
        // Out of range is missing; clean depth passes through untouched.
        let near = vec![0.1f32; 4];
        assert!(DepthSource::new(&near, 2, 577.5, Some(m), 1, 2).image().iter().all(|&z| z == 0.0));
        assert_eq!(DepthSource::new(&depth, w as u32, 577.5, None, 1, 2).image(), depth);
        assert_eq!("RealSense".parse::<NoiseKind>().unwrap(), NoiseKind::Realsense);
        assert!("lidar".parse::<NoiseKind>().is_err());
    }

    /// A wall at `z_back` with a box at `z_front` over columns 80..120, rows 20..40, of a
    /// 160 × 60 image.
    fn box_scene(z_front: f32, z_back: f32) -> Vec<f32> {
        (0..160 * 60)
            .map(|i| {
                let (u, v) = (i % 160, i / 160);
                if (80..120).contains(&u) && (20..40).contains(&v) {
                    z_front
                } else {
                    z_back
                }
            })
            .collect()
    }

    /// The sensor model with every effect off but the stereo shadow and flying pixels.
    fn geometry_only(stereo_baseline_m: f64, flying_pixels: f64) -> NoiseModel {
        let mut m = NoiseKind::Realsense.model(&DatasetConfig::builtin().noise).unwrap();
        m.axial_base_m = 0.0;
        m.axial_quadratic_m = 0.0;
        m.quantization_m = 0.0;
        m.missing = 0.0;
        m.edge_dropout = 0.0;
        m.stereo_baseline_m = stereo_baseline_m;
        m.flying_pixels = flying_pixels;
        m
    }

    #[test]
    fn stereo_shadows_fall_left_of_foreground_edges_with_the_analytic_width() {
        let fx = 577.5;
        for (zf, zb, b) in [(0.6f32, 1.2f32, 0.05), (0.5, 0.9, 0.05), (0.7, 1.0, 0.075)] {
            let depth = box_scene(zf, zb);
            let img = DepthSource::new(&depth, 160, fx, Some(geometry_only(b, 0.0)), 0, 0).image();
            let width = fx * b * (1.0 / f64::from(zf) - 1.0 / f64::from(zb));
            let in_view_at = |u: usize, z: f32| u as f64 - fx * b / f64::from(z) >= -0.5;
            let border = fx * b / f64::from(zb);
            for v in 0..60 {
                let row = &img[v * 160..(v + 1) * 160];
                let holes: Vec<usize> = (0..160).filter(|&u| row[u] == 0.0).collect();
                // The left border band the second view does not cover: u − fx·b/z < −0.5
                // (at the nearest depth pair it reaches into the box).
                let in_view = |u: usize| u as f64 - fx * b / f64::from(depth[v * 160 + u]) >= -0.5;
                let band: Vec<usize> = (0..160).filter(|&u| !in_view(u)).collect();
                assert!(band.len() == (border - 0.5).ceil() as usize || (20..40).contains(&v));
                let mut expected = band;
                if (20..40).contains(&v) {
                    // Background columns u < 80 whose second-view column reaches the box's:
                    // 80 − u ≤ fx·b·(1/z_front − 1/z_back).
                    expected.extend((0..80).filter(|&u| (80 - u) as f64 <= width));
                    expected.sort_unstable();
                    expected.dedup();
                }
                assert_eq!(holes, expected, "z {zf}/{zb}, b {b}, row {v}");
            }
            // The band's width is the formula's, to the pixel, on the left side only.
            let row = &img[30 * 160..31 * 160];
            let shadow = (0..80).rev().take_while(|&u| row[u] == 0.0).count();
            assert_eq!(shadow, width.floor() as usize, "z {zf}/{zb}: width {width:.2}");
            assert!(row[120..].iter().all(|&z| z == zb), "no hole right of the box");
            assert!((80..120).all(|u| row[u] == zf || !in_view_at(u, zf)), "the box is seen");
        }
    }

    #[test]
    fn flying_pixels_lie_between_foreground_and_background_at_edges_only() {
        let depth = box_scene(0.6, 1.2);
        let img = DepthSource::new(&depth, 160, 577.5, Some(geometry_only(0.0, 1.0)), 4, 5).image();
        let mut mixed = 0;
        for (i, (&z, &clean)) in img.iter().zip(&depth).enumerate() {
            let (u, v) = (i % 160, i / 160);
            let edge_col = (79..=80).contains(&u) || (119..=120).contains(&u);
            let edge_row = (19..=20).contains(&v) || (39..=40).contains(&v);
            let at_edge =
                (edge_col && (19..=40).contains(&v)) || (edge_row && (79..=120).contains(&u));
            if z != clean {
                assert!(at_edge, "pixel ({u}, {v}) changed away from any edge");
                assert!((0.6..=1.2).contains(&z), "pixel ({u}, {v}) at {z} m");
                mixed += 1;
            }
        }
        // Every edge pixel of the box (both sides of its outline) is mixed.
        assert!(mixed >= 2 * (2 * 40 + 2 * 20) - 8, "{mixed} mixed pixels");
        let none =
            DepthSource::new(&depth, 160, 577.5, Some(geometry_only(0.0, 0.0)), 4, 5).image();
        assert_eq!(none, depth);
    }
}
