//! A double-precision indexed mesh used while building parts; converted to
//! the f32 [`TriMesh`] once at the end.

use crate::TriMesh;

/// Indexed triangles in f64. Every part built here is a closed, outward
/// oriented surface (counter-clockwise seen from outside).
#[derive(Debug, Clone, Default)]
pub(crate) struct Mesh64 {
    pub positions: Vec<[f64; 3]>,
    pub indices: Vec<[u32; 3]>,
}

impl Mesh64 {
    /// Appends another part (its indices are shifted).
    pub(crate) fn append(&mut self, other: Mesh64) {
        let base = self.positions.len() as u32;
        self.positions.extend(other.positions);
        self.indices.extend(other.indices.iter().map(|t| t.map(|i| i + base)));
    }

    /// Applies `f` to every vertex. `f` must be a proper rigid motion (or
    /// at least orientation preserving) so the faces stay outward.
    pub(crate) fn map(mut self, f: impl Fn([f64; 3]) -> [f64; 3]) -> Self {
        for p in &mut self.positions {
            *p = f(*p);
        }
        self
    }

    /// Moves every vertex by `t`.
    pub(crate) fn translated(self, t: [f64; 3]) -> Self {
        self.map(|p| [p[0] + t[0], p[1] + t[1], p[2] + t[2]])
    }

    /// Rounds to f32.
    pub(crate) fn to_trimesh(&self) -> TriMesh {
        TriMesh::new(
            self.positions.iter().map(|p| p.map(|x| x as f32)).collect(),
            self.indices.clone(),
        )
    }
}
