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
    /// Pixels the second imager cannot see, computed as asked for: a row is scanned from the
    /// right down to the leftmost pixel asked of it so far (a pixel's shadow depends only on
    /// its row right of it, and a build asks only for its instances' pixels and detector
    /// masks); `shadow_scan` per row.
    shadow: RefCell<Vec<bool>>,
    shadow_scan: Vec<Cell<RowScan>>,
    /// With a sensor model, each pixel's depth once computed, as its bit pattern plus one
    /// (0: not yet; [`MEASURED`]: known to have a measurement, its value not computed yet).
    /// The builder asks for an instance's pixels and again for its simulated detector mask,
    /// which covers them and its neighbours' edges.
    known: Vec<Cell<u32>>,
}

/// `known` of a pixel shown to have a measurement whose value is not computed yet (above the
/// bit pattern plus one of every finite depth).
const MEASURED: u32 = u32::MAX;

/// A bound on |g| of the Box–Muller draw in [`DepthSource::at`]: u1 ≥ 2⁻³², so |g| ≤
/// √(−2 ln 2⁻³²) = 6.6604; the margin covers rounding.
const GAUSSIAN_BOUND: f64 = 6.7;

/// A pixel the sensor sees, before its noise draw: clean depth (metres), column and row, its
/// first hash, and whether it lies at a depth edge.
struct Seen {
    z: f64,
    uv: (usize, usize),
    h0: u64,
    edge: bool,
}

/// The axial noise's standard deviation at depth `z` (metres).
fn axial_sigma(m: &NoiseModel, z: f64) -> f64 {
    m.axial_base_m + m.axial_quadratic_m * (z - m.axial_offset_m).powi(2)
}

/// How far the scan of a row from the right has come: columns `from..` are done, and
/// `nearest_right` is the smallest second-view column of their valid pixels.
#[derive(Debug, Clone, Copy)]
struct RowScan {
    from: usize,
    nearest_right: f64,
}

impl RowScan {
    /// Nothing scanned of a `width`-pixel row.
    fn new(width: usize) -> RowScan {
        RowScan { from: width, nearest_right: f64::INFINITY }
    }
}

/// Continues the scan of one row of a depth map (metres, 0 = none) down to column `to`:
/// marks in `out` the pixels that a second imager at +b along x cannot see (a pixel without
/// depth is left as it is); `fb` is the focal length (pixels) times b.
fn stereo_shadow_scan(row: &[f32], fb: f64, out: &mut [bool], scan: &mut RowScan, to: usize) {
    let mut nearest_right = scan.nearest_right;
    for u in (to..scan.from).rev() {
        let z = f64::from(row[u]);
        if !(z > 0.0 && z.is_finite()) {
            continue;
        }
        let x = u as f64 - fb / z;
        out[u] = x >= nearest_right || x < -0.5;
        nearest_right = nearest_right.min(x);
    }
    *scan = RowScan { from: scan.from.min(to), nearest_right };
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
        let shadow_scan = vec![Cell::new(RowScan::new(width)); rows];
        let known = if noise.is_some() { vec![Cell::new(0); depth.len()] } else { Vec::new() };
        let height = depth.len() / width.max(1);
        DepthSource { depth, width, height, noise, fb, shadow, shadow_scan, known }
    }

    /// Depth of pixel `i` (row-major) in metres; 0 = no measurement.
    pub fn at(&self, i: usize) -> f32 {
        let Some((m, key)) = &self.noise else {
            return self.depth[i];
        };
        let known = self.known[i].get();
        if known != 0 && known != MEASURED {
            return f32::from_bits(known - 1);
        }
        let z = self.sensor_depth(m, *key, i);
        // Finite and non-negative, so its bit pattern is below u32::MAX.
        self.known[i].set(z.to_bits() + 1);
        z
    }

    /// Whether pixel `i` has a measurement: `at(i) > 0`, without the noise draw where the
    /// pixel's checks decide it. A build asks this of every pixel of an instance and of its
    /// detector mask, and the depth of the 2,048 points of each it keeps.
    pub fn has_depth(&self, i: usize) -> bool {
        let Some((m, key)) = &self.noise else {
            return self.depth[i] > 0.0;
        };
        match self.known[i].get() {
            0 => {}
            MEASURED => return true,
            bits => return f32::from_bits(bits - 1) > 0.0,
        }
        match self.sensor_checks(m, *key, i) {
            Some(false) => {
                self.known[i].set(1);
                false
            }
            Some(true) => {
                self.known[i].set(MEASURED);
                true
            }
            None => self.at(i) > 0.0,
        }
    }

    /// What [`Self::sensor_depth`]'s checks tell of pixel `i` before its noise draw: Some(false)
    /// when it has no measurement, Some(true) when it has one whatever the draw (its depth
    /// minus the largest noise and a quantization step stays positive), None when the draw
    /// decides or the pixel is at a depth edge (its depth may be mixed or dropped).
    fn sensor_checks(&self, m: &NoiseModel, key: u64, i: usize) -> Option<bool> {
        let Some(seen) = self.seen(m, key, i) else {
            return Some(false);
        };
        if seen.edge {
            return None;
        }
        let lowest =
            seen.z - GAUSSIAN_BOUND * axial_sigma(m, seen.z).abs() - m.quantization_m.max(0.0);
        (lowest > 1e-30).then_some(true)
    }

    /// The checks before the noise draw, shared by [`Self::sensor_checks`] and
    /// [`Self::sensor_depth`]: None when pixel `i` has no measurement (no depth, out of range,
    /// missing, or in the second imager's shadow).
    fn seen(&self, m: &NoiseModel, key: u64, i: usize) -> Option<Seen> {
        let z = self.depth[i];
        if !(z > 0.0) {
            return None;
        }
        let z = f64::from(z);
        if z < m.min_range_m || z > m.max_range_m {
            return None;
        }
        let h0 = splitmix64(key ^ (i as u64).wrapping_mul(0xd1b5_4a32_d192_ed03));
        let uv = self.column_row(i);
        if hash_unit(h0) < m.missing || self.in_shadow(i, uv) {
            return None;
        }
        let edge = (m.edge_dropout > 0.0 || m.flying_pixels > 0.0)
            && self.is_edge(i, uv, z, m.edge_threshold_m);
        Some(Seen { z, uv, h0, edge })
    }

    /// Depth of pixel `i` through the sensor model `m` with noise key `key`.
    fn sensor_depth(&self, m: &NoiseModel, key: u64, i: usize) -> f32 {
        let Some(Seen { mut z, uv, h0, edge }) = self.seen(m, key, i) else {
            return 0.0;
        };
        let h1 = splitmix64(h0);
        let h2 = splitmix64(h1);
        if edge {
            if hash_unit(h1) < m.edge_dropout {
                return 0.0;
            }
            let h3 = splitmix64(h2 ^ 0x9e37_79b9_7f4a_7c15);
            if hash_unit(h3) < m.flying_pixels {
                if let Some(zn) = self.most_different_neighbour(i, uv, z) {
                    z += hash_unit(splitmix64(h3)) * (zn - z);
                }
            }
        }
        let sigma = axial_sigma(m, z);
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

    /// The column and row of pixel `i` (one division, shared by the checks that need them).
    fn column_row(&self, i: usize) -> (usize, usize) {
        let w = self.width.max(1);
        (i % w, i / w)
    }

    /// Whether the second imager cannot see pixel `i` at column `u` of row `v` (its row
    /// scanned down to it on first asking).
    fn in_shadow(&self, i: usize, (u, v): (usize, usize)) -> bool {
        let Some(cell) = self.shadow_scan.get(v) else {
            return false;
        };
        let mut scan = cell.get();
        if u < scan.from {
            let at = v * self.width;
            let row = &self.depth[at..at + self.width];
            let out = &mut self.shadow.borrow_mut()[at..at + self.width];
            stereo_shadow_scan(row, self.fb, out, &mut scan, u);
            cell.set(scan);
        }
        self.shadow.borrow()[i]
    }

    /// Whether a 4-neighbour of pixel `i` jumps by more than `threshold`
    /// metres (or has no depth).
    fn is_edge(&self, i: usize, (u, v): (usize, usize), z: f64, threshold: f64) -> bool {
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
    fn most_different_neighbour(&self, i: usize, (u, v): (usize, usize), z: f64) -> Option<f64> {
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
mod tests;
