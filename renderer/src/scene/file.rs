//! The scene file schema.
//!
//! ```json
//! {"camera": {"width": 640, "height": 480, "fx": 577.5, "fy": 577.5, "cx": 319.5, "cy": 239.5},
//!  "objects": [{"mesh": "path/model.obj", "category": "mug", "nocs_scale": 0.15,
//!               "rotation": [[1,0,0],[0,1,0],[0,0,1]], "translation": [0, 0, 0.6], "up_axis": "y"}],
//!  "plane": {"point": [0, 0.1, 0.6], "normal": [0, -1, 0]}}
//! ```
//! `camera` may also be `{"preset": "camera" | "real" | "d435"}`. A mesh is
//! a path (relative paths are relative to the scene file) or
//! `procedural:CATEGORY:SEED` for a built-in procedural mesh. The mesh is
//! normalized to the NOCS canonical frame (after the `up_axis` change),
//! scaled by `nocs_scale` metres, then rotated and translated
//! object-to-camera in the OpenCV frame.

use crate::camera::Intrinsics;
use crate::mesh::UpAxis;
use crate::Category;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A scene could not be read or is invalid; names the file.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{path}: cannot read scene: {message}")]
    Read { path: PathBuf, message: String },
    #[error("{path}: invalid scene JSON: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error("{path}: object {index}: {source}")]
    Mesh {
        path: PathBuf,
        index: usize,
        source: crate::MeshError,
    },
}

/// Camera of a scene: explicit intrinsics or a preset name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CameraSpec {
    Preset { preset: String },
    Explicit(Intrinsics),
}

impl CameraSpec {
    /// The intrinsics this spec stands for.
    pub fn intrinsics(&self) -> Result<Intrinsics, String> {
        let k = match self {
            CameraSpec::Preset { preset } => Intrinsics::preset(preset)
                .ok_or_else(|| format!("unknown camera preset '{preset}' (camera, real, d435)"))?,
            CameraSpec::Explicit(k) => *k,
        };
        k.validate()?;
        Ok(k)
    }
}

/// One object of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneObject {
    /// Mesh path or `procedural:CATEGORY:SEED`.
    pub mesh: String,
    pub category: Category,
    /// Metres: the diagonal of the object's bounding box.
    pub nocs_scale: f64,
    /// Object-to-camera rotation (OpenCV frame), row-major.
    pub rotation: [[f64; 3]; 3],
    /// Object-to-camera translation of the NOCS origin (bounding-box centre), metres.
    pub translation: [f64; 3],
    #[serde(default)]
    pub up_axis: UpAxis,
}

/// An infinite support plane (drawn as a square of side `size` metres
/// centred at `point`; no mask id, no NOCS coordinates).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plane {
    pub point: [f64; 3],
    pub normal: [f64; 3],
    #[serde(
        default = "default_plane_size",
        skip_serializing_if = "is_default_plane_size"
    )]
    pub size: f64,
}

fn default_plane_size() -> f64 {
    20.0
}

fn is_default_plane_size(s: &f64) -> bool {
    *s == default_plane_size()
}

/// A scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub camera: CameraSpec,
    pub objects: Vec<SceneObject>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plane: Option<Plane>,
}

impl Scene {
    /// Reads and validates a scene file.
    pub fn read(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Read {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let scene: Scene = serde_json::from_str(&text).map_err(|e| SceneError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        scene.validate().map_err(|message| SceneError::Invalid {
            path: path.to_path_buf(),
            message,
        })?;
        Ok(scene)
    }

    /// Checks values JSON cannot: rotations, scales, counts, the plane.
    pub fn validate(&self) -> Result<(), String> {
        self.camera
            .intrinsics()
            .map_err(|e| format!("camera: {e}"))?;
        if self.objects.len() > 254 {
            return Err(format!(
                "{} objects; at most 254 fit in an 8-bit mask",
                self.objects.len()
            ));
        }
        for (i, o) in self.objects.iter().enumerate() {
            if !(o.nocs_scale.is_finite() && o.nocs_scale > 0.0) {
                return Err(format!(
                    "object {i}: nocs_scale must be a positive number of metres (got {})",
                    o.nocs_scale
                ));
            }
            if !o.translation.iter().all(|v| v.is_finite()) {
                return Err(format!("object {i}: translation is not finite"));
            }
            check_rotation(&o.rotation).map_err(|e| format!("object {i}: rotation {e}"))?;
        }
        if let Some(p) = &self.plane {
            let n = (p.normal[0].powi(2) + p.normal[1].powi(2) + p.normal[2].powi(2)).sqrt();
            if !(n.is_finite() && n > 1e-9 && p.point.iter().all(|v| v.is_finite())) {
                return Err("plane: point must be finite and normal non-zero".into());
            }
            if !(p.size.is_finite() && p.size > 0.0) {
                return Err("plane: size must be positive".into());
            }
        }
        Ok(())
    }
}

/// A rotation must be orthonormal with determinant +1 (within 1e-4).
fn check_rotation(r: &[[f64; 3]; 3]) -> Result<(), String> {
    let m = nalgebra::Matrix3::from_fn(|i, j| r[i][j]);
    if !m.iter().all(|v| v.is_finite()) {
        return Err("is not finite".into());
    }
    let err = (m * m.transpose() - nalgebra::Matrix3::identity())
        .abs()
        .max();
    if err > 1e-4 {
        return Err(format!("is not orthonormal (|R·Rᵀ − I| = {err:.2e})"));
    }
    if m.determinant() < 0.0 {
        return Err("has determinant −1 (a reflection, not a rotation)".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_schema_and_rejects_bad_values() {
        let text = r#"{"camera": {"preset": "camera"},
            "objects": [{"mesh": "procedural:mug:3", "category": "mug", "nocs_scale": 0.15,
                         "rotation": [[1,0,0],[0,1,0],[0,0,1]], "translation": [0, 0, 0.6]}],
            "plane": {"point": [0, 0.1, 0.6], "normal": [0, -1, 0]}}"#;
        let s: Scene = serde_json::from_str(text).unwrap();
        s.validate().unwrap();
        assert_eq!(s.camera.intrinsics().unwrap().fx, 577.5);
        assert_eq!(s.objects[0].up_axis, UpAxis::Y);
        let explicit = r#"{"camera": {"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 31.5, "cy": 23.5}, "objects": []}"#;
        let s: Scene = serde_json::from_str(explicit).unwrap();
        assert_eq!(s.camera.intrinsics().unwrap().width, 64);
        let mut bad: Scene = serde_json::from_str(text).unwrap();
        bad.objects[0].rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]];
        assert!(bad.validate().unwrap_err().contains("determinant"));
        bad.objects[0].rotation[0][1] = 0.3;
        assert!(bad.validate().unwrap_err().contains("orthonormal"));
    }
}
