//! The triangle-soup mesh type shared by the loaders, the procedural
//! generator and the renderer.

use super::{MeshError, Surface};
use std::path::Path;

/// Axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

impl Aabb {
    /// Per-axis extents (max − min).
    pub fn extents(&self) -> [f32; 3] {
        [self.max[0] - self.min[0], self.max[1] - self.min[1], self.max[2] - self.min[2]]
    }
    /// Centre of the box.
    pub fn center(&self) -> [f32; 3] {
        [
            0.5 * (self.max[0] + self.min[0]),
            0.5 * (self.max[1] + self.min[1]),
            0.5 * (self.max[2] + self.min[2]),
        ]
    }
    /// Length of the diagonal.
    pub fn diagonal(&self) -> f32 {
        let e = self.extents();
        (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
    }
}

/// An indexed triangle mesh. Several parts of a file are merged into one
/// mesh; faces are always triangles.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<[f32; 3]>,
    pub indices: Vec<[u32; 3]>,
    /// The file's texture coordinates and materials, one entry per vertex
    /// (only the colour image uses it); `None` for procedural meshes and
    /// meshes loaded without their appearance.
    pub surface: Option<Surface>,
}

impl TriMesh {
    pub fn new(positions: Vec<[f32; 3]>, indices: Vec<[u32; 3]>) -> Self {
        TriMesh { positions, indices, surface: None }
    }

    pub fn num_triangles(&self) -> usize {
        self.indices.len()
    }

    /// Appends another mesh (its indices are shifted).
    pub fn append(&mut self, other: &TriMesh) {
        let base = self.positions.len() as u32;
        if self.surface.is_some() || other.surface.is_some() {
            let own = self.positions.len();
            let surface = self.surface.get_or_insert_with(|| Surface::plain(own));
            surface.append(other.surface.as_ref(), other.positions.len());
        }
        self.positions.extend_from_slice(&other.positions);
        self.indices.extend(other.indices.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
    }

    /// Bounding box of the vertices referenced by faces (all vertices if
    /// there are no faces). None for an empty mesh.
    pub fn aabb(&self) -> Option<Aabb> {
        // Each vertex once (a face list names most of them about six times).
        let mut used = vec![self.indices.is_empty(); self.positions.len()];
        for &i in self.indices.iter().flatten() {
            used[i as usize] = true;
        }
        let mut min = [f32::INFINITY; 3];
        let mut max = [f32::NEG_INFINITY; 3];
        let mut any = false;
        for (p, _) in self.positions.iter().zip(&used).filter(|(_, &u)| u) {
            any = true;
            for a in 0..3 {
                min[a] = min[a].min(p[a]);
                max[a] = max[a].max(p[a]);
            }
        }
        any.then_some(Aabb { min, max })
    }

    /// Applies `f` to every vertex.
    pub fn map_positions(&mut self, f: impl Fn([f32; 3]) -> [f32; 3]) {
        for p in &mut self.positions {
            *p = f(*p);
        }
    }

    /// Checks the mesh for problems a renderer cannot accept and drops
    /// zero-area faces. Returns the number of dropped faces.
    ///
    /// Errors (naming `path`): non-finite vertices, out-of-range indices,
    /// more than `max_triangles` faces, no triangles left.
    pub fn validate(&mut self, path: &Path, max_triangles: usize) -> Result<usize, MeshError> {
        let count = self.positions.len();
        for (face, t) in self.indices.iter().enumerate() {
            for &index in t {
                if index as usize >= count {
                    return Err(MeshError::IndexOutOfRange {
                        path: path.to_path_buf(),
                        face,
                        index,
                        count,
                    });
                }
            }
        }
        if self.indices.len() > max_triangles {
            return Err(MeshError::TooManyTriangles {
                path: path.to_path_buf(),
                triangles: self.indices.len(),
                limit: max_triangles,
            });
        }
        // Only vertices used by faces must be finite; unused ones are ignored.
        for t in &self.indices {
            for &i in t {
                let v = self.positions[i as usize];
                if !v.iter().all(|x| x.is_finite()) {
                    return Err(MeshError::NonFiniteVertex {
                        path: path.to_path_buf(),
                        index: i as usize,
                        value: v,
                    });
                }
            }
        }
        let dropped = self.drop_degenerate();
        if self.indices.is_empty() {
            let detail = if dropped > 0 {
                format!(" ({dropped} faces, all of zero area)")
            } else {
                String::new()
            };
            return Err(MeshError::NoTriangles { path: path.to_path_buf(), detail });
        }
        Ok(dropped)
    }

    /// Drops the faces of zero area; returns how many.
    pub fn drop_degenerate(&mut self) -> usize {
        let before = self.indices.len();
        let positions = &self.positions;
        self.indices.retain(|t| triangle_area2(positions, t) > 0.0);
        before - self.indices.len()
    }
}

/// Twice the area of a triangle, in f64 so tiny faces are not lost.
fn triangle_area2(p: &[[f32; 3]], t: &[u32; 3]) -> f64 {
    let a = p[t[0] as usize].map(f64::from);
    let b = p[t[1] as usize].map(f64::from);
    let c = p[t[2] as usize].map(f64::from);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_drops_degenerate_and_rejects_bad_indices() {
        let mut m = TriMesh::new(
            vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            vec![[0, 1, 2], [0, 0, 1]],
        );
        assert_eq!(m.validate(Path::new("a.obj"), 10).unwrap(), 1);
        assert_eq!(m.num_triangles(), 1);
        let mut bad = TriMesh::new(vec![[0.0; 3]], vec![[0, 1, 2]]);
        let e = bad.validate(Path::new("b.obj"), 10).unwrap_err().to_string();
        assert!(e.contains("b.obj") && e.contains("vertex 1"), "{e}");
        let mut nan =
            TriMesh::new(vec![[0.0; 3], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]], vec![[0, 1, 2]]);
        assert!(nan
            .validate(Path::new("c.obj"), 10)
            .unwrap_err()
            .to_string()
            .contains("not finite"));
    }
}
