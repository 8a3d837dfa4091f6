//! Depth-sensor noise (`--noise none|kinect|realsense`): axial noise that
//! grows with depth, dropout at depth edges, randomly missing pixels, range
//! limits and 1 mm quantization, with the parameters of the config's
//! `noise` section.
//!
//! The noise of a pixel is a pure function of (seed, image, pixel index)
//! and the clean depth around it (a counter-based hash, no sequential
//! stream), so extracting only the object pixels and writing the whole
//! noisy image agree exactly.

use super::config::{NoiseConfigs, NoiseModel};
use super::rng::{hash_unit, splitmix64, Purpose, Stream};
use serde::{Deserialize, Serialize};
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
}

impl<'a> DepthSource<'a> {
    /// Depth of a `width`-pixel-wide image seen through `model` (None:
    /// clean); the noise key comes from (seed, image).
    pub fn new(
        depth: &'a [f32],
        width: u32,
        model: Option<NoiseModel>,
        seed: u64,
        image: u64,
    ) -> DepthSource<'a> {
        let width = width as usize;
        let noise = model.map(|m| (m, Stream::new(seed, image, Purpose::Noise, 0).next_u64()));
        DepthSource { depth, width, height: depth.len() / width.max(1), noise }
    }

    /// Depth of pixel `i` (row-major) in metres; 0 = no measurement.
    pub fn at(&self, i: usize) -> f32 {
        let z = self.depth[i];
        let Some((m, key)) = &self.noise else {
            return z;
        };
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
        if m.edge_dropout > 0.0
            && self.is_edge(i, z, m.edge_threshold_m)
            && hash_unit(h1) < m.edge_dropout
        {
            return 0.0;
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
        let m = NoiseKind::Kinect.model(&cfg.noise).unwrap();
        let (w, h) = (200u32, 200usize);
        let depth = vec![1.0f32; w as usize * h];
        let src = DepthSource::new(&depth, w, Some(m), 3, 9);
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
        let img2 = DepthSource::new(&far, w, Some(m), 3, 9).image();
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
        let src = DepthSource::new(&depth, w as u32, Some(m), 1, 2);
        let img = src.image();
        assert_eq!(img[16 * w + 30], 0.0, "edge pixel of the square kept");
        assert_eq!(img[15 * w + 30], 0.0, "edge pixel of the wall kept");
        assert!(img[30 * w + 30] > 0.49 && img[30 * w + 30] < 0.51);
        for i in (0..w * w).step_by(37) {
            assert_eq!(src.at(i), img[i]);
        }
        // Out of range is missing; clean depth passes through untouched.
        let near = vec![0.1f32; 4];
        assert!(DepthSource::new(&near, 2, Some(m), 1, 2).image().iter().all(|&z| z == 0.0));
        assert_eq!(DepthSource::new(&depth, w as u32, None, 1, 2).image(), depth);
        assert_eq!("RealSense".parse::<NoiseKind>().unwrap(), NoiseKind::Realsense);
        assert!("lidar".parse::<NoiseKind>().is_err());
    }
}
