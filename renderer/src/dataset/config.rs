//! The dataset config: every range scenes, poses, instances and sensor
//! noise are drawn from (`renderer/config/dataset.json`, compiled in as the
//! default; documented in `renderer/config/README.md`).
//!
//! Keys starting with `_` are comments and are dropped before parsing;
//! any other unknown key is an error, so a typo never goes unnoticed.

use crate::mesh::simplify::{Simplify, SimplifyConfig};
use crate::scene::CameraSpec;
use crate::{Category, Intrinsics};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The default config file's text.
pub const DEFAULT_CONFIG_JSON: &str = include_str!("../../config/dataset.json");

/// The config format this build reads.
pub const CONFIG_FORMAT_VERSION: u32 = 1;

/// The whole dataset config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetConfig {
    pub format_version: u32,
    /// Intrinsics of every image.
    pub camera: CameraSpec,
    pub scene: SceneConfig,
    /// Categories that may appear, with their ranges; a missing category
    /// never appears.
    pub categories: BTreeMap<Category, CategoryConfig>,
    pub instance: InstanceConfig,
    pub procedural: ProceduralConfig,
    pub templates: TemplateConfig,
    pub noise: NoiseConfigs,
    /// Errors of the simulated detector masks of `--segmentation` builds; absent in older
    /// configs (then the built-in ranges).
    #[serde(default)]
    pub detector_mask: DetectorMaskConfig,
    /// Error-bounded simplification of file meshes over a triangle budget at load
    /// (`mesh::simplify`); the bound holds at each category's largest `nocs_scale_m`.
    /// Absent means the built-in settings, and then it is not written either, so the
    /// configs of other builds are unchanged.
    #[serde(default, skip_serializing_if = "SimplifyConfig::is_default")]
    pub simplify: SimplifyConfig,
}

/// The simulated 2D-detector masks of `--segmentation` (see `dataset::detector_mask`):
/// ranges `[lo, hi]` drawn uniformly per instance, probabilities per instance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorMaskConfig {
    /// Points stored per instance for the segmenter (`seg_points`).
    pub points: usize,
    /// Boundary offset in pixels: positive dilates, negative erodes.
    pub offset_px: [f64; 2],
    /// Amplitude of the smooth random field added to the offset.
    pub jitter_px: [f64; 2],
    /// Correlation length of that field, pixels.
    pub jitter_cell_px: [f64; 2],
    pub thin_part_probability: f64,
    /// Opening radius: parts thinner than about twice this are lost.
    pub thin_part_px: [f64; 2],
    pub bleed_probability: f64,
    /// Length of the smear along the bleed direction.
    pub bleed_px: [f64; 2],
    /// The bleed direction lies within this many degrees of straight down.
    pub bleed_spread_deg: f64,
    pub occluder_probability: f64,
    /// Pixels of other objects within this distance of the mask are taken in.
    pub occluder_px: [f64; 2],
    pub box_cut_probability: f64,
    /// Pixels cut from one random side of the mask's box.
    pub box_cut_px: [f64; 2],
}

impl Default for DetectorMaskConfig {
    /// The built-in config's ranges.
    fn default() -> Self {
        DatasetConfig::builtin().detector_mask
    }
}

impl DetectorMaskConfig {
    fn validate(&self) -> Result<(), String> {
        if !(64..=1 << 16).contains(&self.points) {
            return Err(format!("points must be in 64..=65536 (got {})", self.points));
        }
        range("offset_px", self.offset_px, -50.0, 50.0)?;
        for (n, r) in [
            ("jitter_px", self.jitter_px),
            ("thin_part_px", self.thin_part_px),
            ("bleed_px", self.bleed_px),
            ("occluder_px", self.occluder_px),
            ("box_cut_px", self.box_cut_px),
        ] {
            range(n, r, 0.0, 50.0)?;
        }
        range("jitter_cell_px", self.jitter_cell_px, 1.0, 1000.0)?;
        range("bleed_spread_deg", [0.0, self.bleed_spread_deg], 0.0, 180.0)?;
        for (n, p) in [
            ("thin_part_probability", self.thin_part_probability),
            ("bleed_probability", self.bleed_probability),
            ("occluder_probability", self.occluder_probability),
            ("box_cut_probability", self.box_cut_probability),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("{n} must be a probability in [0, 1] (got {p})"));
            }
        }
        Ok(())
    }
}

/// Camera and object placement ranges. World frame: table plane y = 0, +y up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    /// Camera distance to the look-at point, metres.
    pub distance_m: [f64; 2],
    /// Elevation of the viewing ray above the table, degrees.
    pub elevation_deg: [f64; 2],
    /// Camera azimuth about the vertical axis, degrees.
    pub azimuth_deg: [f64; 2],
    /// Rotation about the optical axis, degrees.
    pub roll_deg: [f64; 2],
    /// Largest offset of the look-at point from the table centre (x and z).
    pub look_at_jitter_m: f64,
    /// Object centres lie in a disc of radius this × camera distance.
    pub placement_radius_per_m: f64,
    /// Least gap between the footprint circles of two objects.
    pub min_gap_m: f64,
    /// Positions tried per object before it is left out.
    pub placement_tries: u32,
    /// Object rotation about its +y axis, degrees.
    pub object_azimuth_deg: [f64; 2],
    /// Side of the square table plane, metres.
    pub table_size_m: f64,
}

/// Per-category ranges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CategoryConfig {
    /// Relative chance of an object slot being this category.
    pub weight: f64,
    /// Metric NOCS scale (bounding-box diagonal), metres.
    pub nocs_scale_m: [f64; 2],
    /// The symmetry operator D of SARNET_SPEC.md §2.3, row-major.
    pub sym_operator: [[f64; 3]; 3],
}

impl CategoryConfig {
    /// D as a matrix.
    pub fn sym_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| self.sym_operator[i][j])
    }
}

/// Per-instance extraction settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstanceConfig {
    /// Fewer valid pixels than this: skipped.
    pub min_pixels: usize,
    /// Points stored per instance.
    pub points: usize,
    /// Largest mask bounding box (width, height) in pixels.
    pub max_bbox_px: [u32; 2],
    /// Margin of the mug-handle rule, normalized object units.
    pub handle_margin: f64,
}

/// Procedural source settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProceduralConfig {
    /// Meshes per category (seed 2i train, 2i+1 val).
    pub pool_size: u64,
}

/// Template sampling settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemplateConfig {
    /// Surface points sampled before farthest-point sampling.
    pub surface_samples: usize,
    /// Seed of the surface sampling.
    pub sampling_seed: u64,
}

/// The sensor models `--noise` picks from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfigs {
    pub kinect: NoiseModel,
    pub realsense: NoiseModel,
}

/// One depth-sensor model (applied per pixel; see `dataset::noise`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseModel {
    pub axial_base_m: f64,
    pub axial_quadratic_m: f64,
    pub axial_offset_m: f64,
    pub edge_threshold_m: f64,
    pub edge_dropout: f64,
    pub missing: f64,
    pub min_range_m: f64,
    pub max_range_m: f64,
    pub quantization_m: f64,
    /// Distance from the depth camera to the second imager (stereo) or the projector
    /// (structured light), which sits at +b along the camera's x axis: pixels it cannot see
    /// have no depth (stereo shadows, left of each foreground edge). 0 = off; absent in older
    /// configs.
    #[serde(default)]
    pub stereo_baseline_m: f64,
    /// Probability that a depth-edge pixel that did not drop out is a mixed ("flying") pixel,
    /// its depth drawn uniformly between its own and its most different neighbour's. 0 = off;
    /// absent in older configs.
    #[serde(default)]
    pub flying_pixels: f64,
}

/// A config that could not be read or is invalid; names the file.
#[derive(Debug, thiserror::Error)]
#[error("{origin}: invalid dataset config: {message}")]
pub struct ConfigError {
    /// The file, or "built-in config".
    pub origin: String,
    pub message: String,
}

/// Removes every object key starting with `_` (comments), recursively.
fn strip_comments(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(map) => {
            map.retain(|k, _| !k.starts_with('_'));
            map.values_mut().for_each(strip_comments);
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(strip_comments),
        _ => {}
    }
}

impl DatasetConfig {
    /// The compiled-in default config.
    pub fn builtin() -> DatasetConfig {
        Self::parse(DEFAULT_CONFIG_JSON, "built-in config")
            .expect("the built-in dataset config is valid")
    }

    /// Reads and validates a config file.
    pub fn read(path: &Path) -> Result<DatasetConfig, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            origin: origin.clone(),
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(&text, &origin)
    }

    /// Parses and validates config text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<DatasetConfig, ConfigError> {
        let err = |message: String| ConfigError { origin: origin.to_string(), message };
        let mut value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| err(format!("not JSON: {e}")))?;
        strip_comments(&mut value);
        let config: DatasetConfig =
            serde_json::from_value(value).map_err(|e| err(e.to_string()))?;
        config.validate().map_err(err)?;
        Ok(config)
    }

    /// The intrinsics of the configured camera.
    pub fn intrinsics(&self) -> Intrinsics {
        self.camera.intrinsics().expect("validated config")
    }

    /// Checks every value JSON cannot.
    pub fn validate(&self) -> Result<(), String> {
        if self.format_version != CONFIG_FORMAT_VERSION {
            return Err(format!(
                "format_version {} (this build reads {CONFIG_FORMAT_VERSION})",
                self.format_version
            ));
        }
        self.camera.intrinsics().map_err(|e| format!("camera: {e}"))?;
        let s = &self.scene;
        range("scene.distance_m", s.distance_m, 0.05, 100.0)?;
        range("scene.elevation_deg", s.elevation_deg, 0.0, 90.0)?;
        range("scene.azimuth_deg", s.azimuth_deg, -720.0, 720.0)?;
        range("scene.roll_deg", s.roll_deg, -180.0, 180.0)?;
        range("scene.object_azimuth_deg", s.object_azimuth_deg, -720.0, 720.0)?;
        nonneg("scene.look_at_jitter_m", s.look_at_jitter_m)?;
        positive("scene.placement_radius_per_m", s.placement_radius_per_m)?;
        nonneg("scene.min_gap_m", s.min_gap_m)?;
        positive("scene.table_size_m", s.table_size_m)?;
        if s.placement_tries == 0 {
            return Err("scene.placement_tries must be at least 1".into());
        }
        if self.categories.is_empty() {
            return Err("categories is empty".into());
        }
        let mut total = 0.0;
        for (c, cc) in &self.categories {
            if !(cc.weight.is_finite() && cc.weight >= 0.0) {
                return Err(format!(
                    "categories.{c}.weight must be a number >= 0 (got {})",
                    cc.weight
                ));
            }
            total += cc.weight;
            range(&format!("categories.{c}.nocs_scale_m"), cc.nocs_scale_m, 1e-3, 10.0)?;
            let d = cc.sym_matrix();
            let err = (d * d.transpose() - Matrix3::identity()).abs().max();
            if !d.iter().all(|v| v.is_finite()) || err > 1e-6 {
                return Err(format!(
                    "categories.{c}.sym_operator is not orthogonal (|D·Dᵀ − I| = {err:.2e})"
                ));
            }
        }
        if total <= 0.0 {
            return Err("every category has weight 0".into());
        }
        let i = &self.instance;
        if i.min_pixels == 0 {
            return Err("instance.min_pixels must be at least 1".into());
        }
        if !(1..=1 << 20).contains(&i.points) {
            return Err(format!(
                "instance.points must be between 1 and 1048576 (got {})",
                i.points
            ));
        }
        if i.max_bbox_px.contains(&0) {
            return Err("instance.max_bbox_px must be positive".into());
        }
        nonneg("instance.handle_margin", i.handle_margin)?;
        if self.procedural.pool_size == 0 || self.procedural.pool_size > 1 << 31 {
            return Err("procedural.pool_size must be between 1 and 2^31".into());
        }
        if self.templates.surface_samples < 128 {
            return Err("templates.surface_samples must be at least 128".into());
        }
        for (name, m) in [("kinect", &self.noise.kinect), ("realsense", &self.noise.realsense)] {
            m.validate().map_err(|e| format!("noise.{name}.{e}"))?;
        }
        self.detector_mask.validate().map_err(|e| format!("detector_mask.{e}"))?;
        self.simplify.validate()?;
        Ok(())
    }

    /// How a normalized mesh of category `c` is simplified when loaded for rendering:
    /// the bound at the largest NOCS scale the config gives `c` (of any category when
    /// `c` has none). None when simplification is off.
    pub fn simplify_for(&self, c: Category) -> Option<Simplify> {
        let largest = |cc: &CategoryConfig| cc.nocs_scale_m[1];
        let scale = self
            .categories
            .get(&c)
            .map(largest)
            .unwrap_or_else(|| self.categories.values().map(largest).fold(0.0, f64::max));
        self.simplify.for_scale(scale)
    }
}

impl NoiseModel {
    fn validate(&self) -> Result<(), String> {
        nonneg("axial_base_m", self.axial_base_m)?;
        nonneg("axial_quadratic_m", self.axial_quadratic_m)?;
        if !self.axial_offset_m.is_finite() {
            return Err("axial_offset_m is not finite".into());
        }
        nonneg("edge_threshold_m", self.edge_threshold_m)?;
        nonneg("stereo_baseline_m", self.stereo_baseline_m)?;
        if self.stereo_baseline_m > 1.0 {
            return Err(format!(
                "stereo_baseline_m must be at most 1 m (got {})",
                self.stereo_baseline_m
            ));
        }
        for (n, p) in [
            ("edge_dropout", self.edge_dropout),
            ("missing", self.missing),
            ("flying_pixels", self.flying_pixels),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("{n} must be a probability in [0, 1] (got {p})"));
            }
        }
        range("min_range_m..max_range_m", [self.min_range_m, self.max_range_m], 0.0, 1000.0)?;
        nonneg("quantization_m", self.quantization_m)
    }
}

fn range(name: &str, r: [f64; 2], lo: f64, hi: f64) -> Result<(), String> {
    if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1] && r[0] >= lo && r[1] <= hi) {
        return Err(format!("{name} must be [lo, hi] with {lo} <= lo <= hi <= {hi} (got {r:?})"));
    }
    Ok(())
}

fn positive(name: &str, v: f64) -> Result<(), String> {
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("{name} must be positive (got {v})"));
    }
    Ok(())
}

fn nonneg(name: &str, v: f64) -> Result<(), String> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(format!("{name} must be >= 0 (got {v})"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_config_has_the_documented_values() {
        let c = DatasetConfig::builtin();
        assert_eq!(c.intrinsics().fx, 577.5);
        assert_eq!(c.categories.len(), 6);
        assert_eq!(c.categories[&Category::Mug].nocs_scale_m, [0.10, 0.20]);
        assert_eq!(c.categories[&Category::Laptop].nocs_scale_m, [0.40, 0.60]);
        assert_eq!(c.instance.min_pixels, 64);
        assert_eq!(c.instance.points, 2048);
        // D: a half turn about y for revolution objects, z-reflection otherwise.
        let half_turn = Matrix3::from_diagonal(&nalgebra::Vector3::new(-1.0, 1.0, -1.0));
        let reflect_z = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, -1.0));
        for cat in Category::ALL {
            let d = c.categories[&cat].sym_matrix();
            match cat {
                Category::Bottle | Category::Bowl | Category::Can => {
                    assert_eq!(d, half_turn, "{cat}")
                }
                _ => assert_eq!(d, reflect_z, "{cat}"),
            }
        }
        // Serialising drops the comments but keeps every value.
        let json = serde_json::to_string(&c).unwrap();
        assert!(!json.contains("_doc"));
        assert_eq!(DatasetConfig::parse(&json, "x").unwrap(), c);
    }

    #[test]
    fn bad_configs_name_the_origin_and_the_problem() {
        let mut v: serde_json::Value = serde_json::from_str(DEFAULT_CONFIG_JSON).unwrap();
        v["scene"]["distnce_m"] = serde_json::json!([1, 2]);
        let e = DatasetConfig::parse(&v.to_string(), "my.json").unwrap_err().to_string();
        assert!(e.starts_with("my.json: invalid dataset config") && e.contains("distnce_m"), "{e}");

        let mut v: serde_json::Value = serde_json::from_str(DEFAULT_CONFIG_JSON).unwrap();
        v["categories"]["mug"]["nocs_scale_m"] = serde_json::json!([0.3, 0.1]);
        let e = DatasetConfig::parse(&v.to_string(), "my.json").unwrap_err().to_string();
        assert!(e.contains("categories.mug.nocs_scale_m"), "{e}");

        let mut v: serde_json::Value = serde_json::from_str(DEFAULT_CONFIG_JSON).unwrap();
        v["categories"]["can"]["sym_operator"] =
            serde_json::json!([[1, 0, 0], [0, 2, 0], [0, 0, 1]]);
        let e = DatasetConfig::parse(&v.to_string(), "my.json").unwrap_err().to_string();
        assert!(e.contains("categories.can.sym_operator is not orthogonal"), "{e}");

        let e = DatasetConfig::parse("{", "broken.json").unwrap_err().to_string();
        assert!(e.contains("broken.json") && e.contains("not JSON"), "{e}");
        let e = DatasetConfig::read(Path::new("/nonexistent/cfg.json")).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/cfg.json") && e.contains("cannot read"), "{e}");
    }
}
