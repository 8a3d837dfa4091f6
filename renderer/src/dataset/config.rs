//! The dataset config: every range scenes, poses, instances and sensor
//! noise are drawn from (`renderer/config/dataset.json`, compiled in as the
//! default; documented in `renderer/config/README.md`).
//!
//! Keys starting with `_` are comments and are dropped before parsing;
//! any other unknown key is an error, so a typo never goes unnoticed.
//! This file is the schema and its reading; the checks of the values are
//! in `config/validate.rs`.

use crate::mesh::simplify::{Simplify, SimplifyConfig};
use crate::scene::CameraSpec;
use crate::{Category, Intrinsics};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

mod validate;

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
