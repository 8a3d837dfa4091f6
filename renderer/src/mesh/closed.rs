//! Whether a mesh may be drawn with back faces culled: it is closed and
//! consistently oriented with its faces pointing outward. Then, from any
//! camera outside it, every back face lies behind a front face, so culling
//! changes no pixel and halves the fragments. Detected, never assumed: a
//! file mesh that fails any check is drawn two-sided.
//!
//! Vertices are welded by their exact position first (file meshes split
//! vertices along texture seams); then every directed edge must occur once
//! and its reverse once (closed, 2-manifold along edges, consistently wound),
//! and the signed volume must be positive (outward).

use super::TriMesh;
use std::collections::HashMap;

/// Welds vertices by their exact position (−0 and +0 alike): per vertex the id of its
/// position, ids numbered in order of first appearance, and the number of ids.
pub fn weld(positions: &[[f32; 3]]) -> (Vec<u32>, usize) {
    let mut weld: HashMap<[u32; 3], u32> = HashMap::with_capacity(positions.len());
    let ids = positions
        .iter()
        .map(|p| {
            let key = p.map(|c| if c == 0.0 { 0 } else { c.to_bits() });
            let next = weld.len() as u32;
            *weld.entry(key).or_insert(next)
        })
        .collect();
    (ids, weld.len())
}

/// Whether `mesh` is closed, consistently wound and outward facing.
pub fn is_closed_outward(mesh: &TriMesh) -> bool {
    if mesh.indices.is_empty() {
        return false;
    }
    let (ids, _) = weld(&mesh.positions);
    let mut edges: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.indices.len() * 3);
    for t in &mesh.indices {
        let v = t.map(|i| ids[i as usize]);
        if v[0] == v[1] || v[1] == v[2] || v[0] == v[2] {
            return false;
        }
        for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
            let n = edges.entry((a, b)).or_insert(0);
            *n += 1;
            if *n > 1 {
                return false;
            }
        }
    }
    if !edges.keys().all(|&(a, b)| edges.contains_key(&(b, a))) {
        return false;
    }
    // Six times the signed volume, in f64 about the first vertex.
    let o = mesh.positions[0].map(f64::from);
    let volume: f64 = mesh
        .indices
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| {
                let p = mesh.positions[i as usize];
                [f64::from(p[0]) - o[0], f64::from(p[1]) - o[1], f64::from(p[2]) - o[2]]
            });
            a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0])
        })
        .sum();
    volume > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{procedural, Category};

    use crate::mesh::test_meshes::tetrahedron;

    #[test]
    fn closed_outward_meshes_are_told_from_the_rest() {
        assert!(is_closed_outward(&tetrahedron()));
        for c in Category::ALL {
            assert!(is_closed_outward(&procedural::generate(c, 3).mesh), "{c}");
        }
        // Inward facing.
        let mut inward = tetrahedron();
        inward.indices.iter_mut().for_each(|t| t.swap(1, 2));
        assert!(!is_closed_outward(&inward));
        // One face missing: open.
        let mut open = tetrahedron();
        open.indices.pop();
        assert!(!is_closed_outward(&open));
        // One face flipped: inconsistently wound.
        let mut flipped = tetrahedron();
        flipped.indices[0].swap(1, 2);
        assert!(!is_closed_outward(&flipped));
        // Split along a seam (a duplicated vertex) is still closed.
        let mut seam = tetrahedron();
        seam.positions.push([0.0, 0.0, 1.0]);
        seam.indices[3] = [1, 2, 4];
        assert!(is_closed_outward(&seam));
        // A face used twice (a doubled sheet) is not.
        let mut doubled = tetrahedron();
        doubled.indices.push([1, 2, 3]);
        assert!(!is_closed_outward(&doubled));
    }
}
