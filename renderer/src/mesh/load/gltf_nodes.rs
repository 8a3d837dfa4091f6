//! The glTF scene graph: the mesh instances of the default scene (or of every
//! scene) with their world matrices, and primitives moved into world space.

use super::gltf::FORMAT;
use super::malformed;
use crate::mesh::{MeshError, TriMesh};
use ::gltf::Document;
use std::path::Path;

/// Node visits allowed while flattening the scene graph.
const MAX_NODE_VISITS: usize = 1_000_000;
/// Deepest node hierarchy accepted.
const MAX_DEPTH: usize = 512;

type Mat4 = [[f64; 4]; 4];
const IDENTITY: Mat4 =
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];

/// (mesh index, world matrix) for every mesh instance of the default scene,
/// or of all scenes when none is the default.
pub(super) fn instances(
    path: &Path,
    doc: &Document,
    warnings: &mut Vec<String>,
) -> Result<Vec<(usize, Mat4)>, MeshError> {
    let mut roots: Vec<usize> = match doc.default_scene() {
        Some(scene) => scene.nodes().map(|n| n.index()).collect(),
        None => {
            doc.scenes().flat_map(|s| s.nodes().map(|n| n.index()).collect::<Vec<_>>()).collect()
        }
    };
    if doc.scenes().len() == 0 {
        let mut is_child = vec![false; doc.nodes().len()];
        doc.nodes().flat_map(|n| n.children()).for_each(|c| is_child[c.index()] = true);
        roots = (0..is_child.len()).filter(|&i| !is_child[i]).collect();
        if doc.meshes().len() > 0 {
            warnings.push(format!("{}: no scene; using all root nodes", path.display()));
        }
    }
    let mut seen = vec![false; doc.nodes().len()];
    roots.retain(|&r| !std::mem::replace(&mut seen[r], true));

    let nodes: Vec<::gltf::Node> = doc.nodes().collect();
    let mut walk =
        Walk { nodes: &nodes, on_path: vec![false; nodes.len()], visits: 0, out: Vec::new() };
    for r in roots {
        walk.visit(r, &IDENTITY, 0).map_err(|m| malformed(path, FORMAT, m))?;
    }
    Ok(walk.out)
}

/// Depth-first flattening of the node hierarchy.
struct Walk<'a, 'd> {
    nodes: &'a [::gltf::Node<'d>],
    on_path: Vec<bool>,
    visits: usize,
    out: Vec<(usize, Mat4)>,
}

impl Walk<'_, '_> {
    fn visit(&mut self, index: usize, parent: &Mat4, depth: usize) -> Result<(), String> {
        self.visits += 1;
        if self.visits > MAX_NODE_VISITS || depth > MAX_DEPTH {
            return Err(format!("node hierarchy is too large or too deep (at node {index})"));
        }
        if self.on_path[index] {
            return Err(format!("node hierarchy has a cycle through node {index}"));
        }
        let node = &self.nodes[index];
        let world = mul(parent, &local_matrix(node.transform()));
        if let Some(mesh) = node.mesh() {
            self.out.push((mesh.index(), world));
        }
        self.on_path[index] = true;
        let children: Vec<usize> = node.children().map(|c| c.index()).collect();
        for c in children {
            self.visit(c, &world, depth + 1)?;
        }
        self.on_path[index] = false;
        Ok(())
    }
}

/// A node's local matrix in f64 (column-major, like glTF).
fn local_matrix(t: ::gltf::scene::Transform) -> Mat4 {
    match t {
        ::gltf::scene::Transform::Matrix { matrix } => matrix.map(|c| c.map(f64::from)),
        ::gltf::scene::Transform::Decomposed { translation: t, rotation: r, scale: s } => {
            let [x, y, z, w] = r.map(f64::from);
            let n = (x * x + y * y + z * z + w * w).sqrt();
            let (x, y, z, w) =
                if n > 0.0 { (x / n, y / n, z / n, w / n) } else { (0.0, 0.0, 0.0, 1.0) };
            let r = [
                [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + z * w), 2.0 * (x * z - y * w)],
                [2.0 * (x * y - z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + x * w)],
                [2.0 * (x * z + y * w), 2.0 * (y * z - x * w), 1.0 - 2.0 * (x * x + y * y)],
            ];
            let s = s.map(f64::from);
            let mut m = IDENTITY;
            for c in 0..3 {
                for row in 0..3 {
                    m[c][row] = r[c][row] * s[c];
                }
            }
            m[3] = [f64::from(t[0]), f64::from(t[1]), f64::from(t[2]), 1.0];
            m
        }
    }
}

/// a · b for column-major matrices.
fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut m = [[0.0; 4]; 4];
    for (c, col) in m.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    m
}

/// The primitive transformed to world space; winding is reversed when the
/// matrix mirrors (negative determinant), as glTF requires.
pub(super) fn transformed(prim: &TriMesh, m: &Mat4) -> TriMesh {
    let positions = prim
        .positions
        .iter()
        .map(|p| {
            let p = p.map(f64::from);
            std::array::from_fn(|r| {
                (m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r]) as f32
            })
        })
        .collect();
    let det = m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2])
        - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2])
        + m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2]);
    let indices = if det < 0.0 {
        prim.indices.iter().map(|t| [t[0], t[2], t[1]]).collect()
    } else {
        prim.indices.clone()
    };
    TriMesh::new(positions, indices)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decomposed_transform_matches_trs() {
        // 90° about +Y, scale 2, translate (1, 0, 0): x → -z.
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let m = local_matrix(::gltf::scene::Transform::Decomposed {
            translation: [1.0, 0.0, 0.0],
            rotation: [0.0, h, 0.0, h],
            scale: [2.0; 3],
        });
        let t = transformed(&TriMesh::new(vec![[1.0, 0.0, 0.0]], vec![]), &m);
        let p = t.positions[0];
        assert!(
            (p[0] - 1.0).abs() < 1e-6 && p[1].abs() < 1e-6 && (p[2] + 2.0).abs() < 1e-6,
            "{p:?}"
        );
        let both = mul(&m, &IDENTITY);
        assert_eq!(both, m);
    }
}
