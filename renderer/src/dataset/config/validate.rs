//! Validation of the dataset config: every value JSON cannot check (ranges,
//! probabilities, the symmetry operators' orthogonality), each error naming
//! its key.

use super::{DatasetConfig, DetectorMaskConfig, NoiseModel, CONFIG_FORMAT_VERSION};
use nalgebra::Matrix3;

impl DatasetConfig {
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
