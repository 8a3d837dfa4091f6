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
    /// The mesh error is part of the message, not a `source`: error chains (`{:#}`)
    /// would print it twice.
    #[error("{path}: object {index}: {mesh}")]
    Mesh { path: PathBuf, index: usize, mesh: crate::MeshError },
}

/// Camera of a scene: explicit intrinsics or a preset name.
///
/// Read strictly: `{"preset": NAME}` takes no other field, explicit
/// intrinsics need exactly `width`, `height` (whole numbers), `fx`, `fy`,
/// `cx`, `cy`, and every error names the field.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum CameraSpec {
    Preset { preset: String },
    Explicit(Intrinsics),
}

impl<'de> Deserialize<'de> for CameraSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let map = serde_json::Map::<String, serde_json::Value>::deserialize(d)
            .map_err(|e| D::Error::custom(format!("camera must be an object ({e})")))?;
        parse_camera(&map).map_err(|m| D::Error::custom(format!("camera: {m}")))
    }
}

const INTRINSICS_FIELDS: [&str; 6] = ["width", "height", "fx", "fy", "cx", "cy"];

fn parse_camera(map: &serde_json::Map<String, serde_json::Value>) -> Result<CameraSpec, String> {
    if let Some(name) = map.get("preset") {
        if let Some(other) = map.keys().find(|k| *k != "preset") {
            return Err(format!(
                "a preset takes no other field (got `{other}`); give either {{\"preset\": …}} \
                 or all of width, height, fx, fy, cx, cy"
            ));
        }
        let name = name.as_str().ok_or("`preset` must be a string (camera, real, d435)")?;
        return Ok(CameraSpec::Preset { preset: name.to_string() });
    }
    if let Some(other) = map.keys().find(|k| !INTRINSICS_FIELDS.contains(&k.as_str())) {
        return Err(format!(
            "unknown field `{other}` (expected width, height, fx, fy, cx, cy, or preset)"
        ));
    }
    let number = |name: &str| -> Result<f64, String> {
        let v = map.get(name).ok_or_else(|| format!("`{name}` is missing"))?;
        v.as_f64().ok_or_else(|| format!("`{name}` must be a number, got {v}"))
    };
    let side = |name: &str| -> Result<u32, String> {
        let v = map.get(name).ok_or_else(|| format!("`{name}` is missing"))?;
        v.as_u64()
            .and_then(|n| u32::try_from(n).ok())
            .ok_or_else(|| format!("`{name}` must be a whole number of pixels, got {v}"))
    };
    Ok(CameraSpec::Explicit(Intrinsics {
        width: side("width")?,
        height: side("height")?,
        fx: number("fx")?,
        fy: number("fy")?,
        cx: number("cx")?,
        cy: number("cy")?,
    }))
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
    #[serde(default = "default_plane_size", skip_serializing_if = "is_default_plane_size")]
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
        let text = crate::input_file::read_text(path).map_err(|e| SceneError::Read {
            path: path.to_path_buf(),
            message: crate::atomic_file::without_path(path, e).to_string(),
        })?;
        let scene: Scene = serde_json::from_str(&text)
            .map_err(|e| SceneError::Parse { path: path.to_path_buf(), message: e.to_string() })?;
        scene
            .validate()
            .map_err(|message| SceneError::Invalid { path: path.to_path_buf(), message })?;
        Ok(scene)
    }

    /// Checks values JSON cannot: rotations, scales, counts, the plane.
    pub fn validate(&self) -> Result<(), String> {
        self.camera.intrinsics().map_err(|e| format!("camera: {e}"))?;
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
    let err = (m * m.transpose() - nalgebra::Matrix3::identity()).abs().max();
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
        // Cameras are read strictly, naming the field.
        for (camera, needle) in [
            (r#"{"preset": "camera", "width": 64}"#, "a preset takes no other field (got `width`)"),
            (r#"{"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 31.5}"#, "`cy` is missing"),
            (r#"{"widht": 64}"#, "unknown field `widht`"),
            (r#"{"width": "64", "height": 48}"#, "`width` must be a whole number"),
            (r#"{"width": -1, "height": 48}"#, "`width` must be a whole number"),
            (r#"{"width": 1099511627776, "height": 48}"#, "`width` must be a whole number"),
            (r#"{"preset": 3}"#, "`preset` must be a string"),
            (r#"[1, 2]"#, "camera must be an object"),
        ] {
            let text = format!(r#"{{"camera": {camera}, "objects": []}}"#);
            let e = serde_json::from_str::<Scene>(&text).unwrap_err().to_string();
            assert!(e.contains(needle), "{camera}: {e}");
        }
        let explicit = r#"{"camera": {"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 31.5, "cy": 23.5}, "objects": []}"#;
        let s: Scene = serde_json::from_str(explicit).unwrap();
        assert_eq!(s.camera.intrinsics().unwrap().width, 64);
        let mut bad: Scene = serde_json::from_str(text).unwrap();
        bad.objects[0].rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]];
        assert!(bad.validate().unwrap_err().contains("determinant"));
        bad.objects[0].rotation[0][1] = 0.3;
        assert!(bad.validate().unwrap_err().contains("orthonormal"));
    }

    /// A scene saved with a UTF-8 byte-order mark reads (#12: "expected value at line 1
    /// column 1"); invalid UTF-8 is named as such.
    #[test]
    fn a_byte_order_mark_is_accepted_and_bad_text_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("scene.json");
        std::fs::write(&p, "\u{feff}{\"camera\": {\"preset\": \"camera\"}, \"objects\": []}")
            .unwrap();
        assert!(Scene::read(&p).unwrap().objects.is_empty());
        std::fs::write(&p, b"{\"camera\": \xff}").unwrap();
        let e = Scene::read(&p).unwrap_err().to_string();
        assert!(e.contains("scene.json") && e.contains("not UTF-8"), "{e}");
    }
}
