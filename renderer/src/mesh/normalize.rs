//! Normalization into the NOCS canonical frame: +Y up, tight bounding box
//! centred at the origin, bounding-box diagonal 1.

use super::{Aabb, TriMesh};
use serde::{Deserialize, Serialize};

/// Which axis of the source file points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// +Y up: the file's axes are kept (ShapeNet, glTF, NOCS).
    #[default]
    Y,
    /// +Z up (many scans, e.g. YCB): (x, y, z) → (x, z, −y) turns +Z into +Y.
    Z,
}

impl UpAxis {
    /// Maps a source-file point into +Y-up axes.
    pub fn apply(self, p: [f32; 3]) -> [f32; 3] {
        match self {
            UpAxis::Y => p,
            UpAxis::Z => [p[0], p[2], -p[1]],
        }
    }
}

impl std::str::FromStr for UpAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "y" | "+y" => Ok(UpAxis::Y),
            "z" | "+z" => Ok(UpAxis::Z),
            _ => Err(format!("unknown up axis '{s}' (expected y or z)")),
        }
    }
}

/// What normalization did: the box of the up-axis-corrected source and the
/// scale factor applied (normalized = (p − center) · scale).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalizeInfo {
    pub source_aabb: Aabb,
    pub scale: f32,
    /// Extents of the normalized mesh (its diagonal is 1).
    pub extents: [f32; 3],
}

/// Brings `mesh` into the NOCS canonical frame in place: first the up-axis
/// change, then centring of the tight bounding box, then scaling to
/// diagonal 1. Returns None for an empty or zero-size mesh.
pub fn normalize_nocs(mesh: &mut TriMesh, up: UpAxis) -> Option<NormalizeInfo> {
    mesh.map_positions(|p| up.apply(p));
    let bbox = mesh.aabb()?;
    let diag = bbox.diagonal();
    if !(diag > 0.0 && diag.is_finite()) {
        return None;
    }
    let c = bbox.center();
    // Compute in f64 so the result is as exact as f32 allows.
    let scale = 1.0 / f64::from(diag);
    mesh.map_positions(|p| {
        [
            ((f64::from(p[0]) - f64::from(c[0])) * scale) as f32,
            ((f64::from(p[1]) - f64::from(c[1])) * scale) as f32,
            ((f64::from(p[2]) - f64::from(c[2])) * scale) as f32,
        ]
    });
    let extents = mesh.aabb()?.extents();
    Some(NormalizeInfo { source_aabb: bbox, scale: scale as f32, extents })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalizes_to_unit_diagonal_and_z_up_turns_to_y_up() {
        // A box 1 x 2 x 3 (z tallest), offset, given as +Z up.
        let mut m =
            TriMesh::new(vec![[1.0, 1.0, 1.0], [2.0, 3.0, 1.0], [1.0, 3.0, 4.0]], vec![[0, 1, 2]]);
        let info = normalize_nocs(&mut m, UpAxis::Z).unwrap();
        let b = m.aabb().unwrap();
        assert!((b.diagonal() - 1.0).abs() < 1e-6);
        for a in 0..3 {
            assert!(b.center()[a].abs() < 1e-6);
        }
        // The source +Z extent (3) is now along +Y.
        let e = info.extents;
        assert!(e[1] > e[0] && e[1] > e[2]);
        assert!((e[1] / e[0] - 3.0).abs() < 1e-5 && (e[2] / e[0] - 2.0).abs() < 1e-5);
    }
}
