//! Loop subdivision: the smooth subdivision of triangle meshes, used to make
//! heavy meshes at ShapeNet-like triangle counts from light real ones for the
//! benchmarks and the simplification test.
//!
//! Every step splits each face into four and smooths: a new point on an
//! interior edge (a, b) with opposite corners c and d is 3/8·(a + b) +
//! 1/8·(c + d); every old vertex of valence n moves to (1 − n·β)·v + β·Σ
//! neighbours (β = 3/16 for n = 3, else 3/(8n), Warren's weights). Boundary
//! and non-manifold edges (not exactly two faces) are creases: their new
//! points are midpoints, and a vertex on exactly two crease edges moves to
//! 3/4·v + 1/8·(its two crease neighbours); one on more stays. So the result
//! is a curved surface, not the original faces cut up (which a simplifier
//! would only undo). Vertices are welded by position first (file meshes split
//! them along texture seams), so the result has no seams.

use super::closed::weld;
use super::TriMesh;
use std::collections::HashMap;

type P = [f64; 3];

fn add(a: P, b: P) -> P {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scale(a: P, s: f64) -> P {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// An undirected edge: its faces and the corners opposite it in the first two.
struct Edge {
    ends: [u32; 2],
    faces: u32,
    opposite: [u32; 2],
}

/// One step of Loop subdivision (four times the faces, welded vertices).
pub fn loop_subdivide(mesh: &TriMesh) -> TriMesh {
    let (ids, n) = weld(&mesh.positions);
    let mut pos: Vec<P> = vec![[0.0; 3]; n];
    for (i, &id) in ids.iter().enumerate() {
        pos[id as usize] = mesh.positions[i].map(f64::from);
    }
    let faces: Vec<[u32; 3]> = mesh
        .indices
        .iter()
        .map(|t| t.map(|i| ids[i as usize]))
        .filter(|v| v[0] != v[1] && v[1] != v[2] && v[0] != v[2])
        .collect();

    let mut index: HashMap<(u32, u32), u32> = HashMap::with_capacity(faces.len() * 2);
    let mut edges: Vec<Edge> = Vec::with_capacity(faces.len() * 2);
    let face_edges: Vec<[u32; 3]> = faces
        .iter()
        .map(|f| {
            std::array::from_fn(|k| {
                let (a, b, c) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
                let e = *index.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    edges.push(Edge { ends: [a, b], faces: 0, opposite: [0; 2] });
                    edges.len() as u32 - 1
                });
                let edge = &mut edges[e as usize];
                if edge.faces < 2 {
                    edge.opposite[edge.faces as usize] = c;
                }
                edge.faces += 1;
                e
            })
        })
        .collect();

    // Neighbour sums and counts of every vertex, all edges and crease edges apart.
    let mut ring = vec![([0.0; 3], 0u32); n];
    let mut crease = vec![([0.0; 3], 0u32); n];
    for e in &edges {
        let [a, b] = e.ends.map(|v| v as usize);
        for (v, w) in [(a, b), (b, a)] {
            let r = &mut ring[v];
            *r = (add(r.0, pos[w]), r.1 + 1);
            if e.faces != 2 {
                let c = &mut crease[v];
                *c = (add(c.0, pos[w]), c.1 + 1);
            }
        }
    }
    let mut out: Vec<P> = (0..n)
        .map(|v| {
            let (p, (sum, valence), (crease_sum, creases)) = (pos[v], ring[v], crease[v]);
            match (creases, valence) {
                (2, _) => add(scale(p, 0.75), scale(crease_sum, 0.125)),
                (c, _) if c > 0 => p,
                (_, 0) => p,
                (_, k) => {
                    let k = f64::from(k);
                    let beta = if k == 3.0 { 3.0 / 16.0 } else { 3.0 / (8.0 * k) };
                    add(scale(p, 1.0 - k * beta), scale(sum, beta))
                }
            }
        })
        .collect();
    out.extend(edges.iter().map(|e| {
        let [a, b] = e.ends.map(|v| pos[v as usize]);
        if e.faces == 2 {
            let [c, d] = e.opposite.map(|v| pos[v as usize]);
            add(scale(add(a, b), 0.375), scale(add(c, d), 0.125))
        } else {
            scale(add(a, b), 0.5)
        }
    }));

    let mid = |e: u32| n as u32 + e;
    let mut indices = Vec::with_capacity(faces.len() * 4);
    for (f, fe) in faces.iter().zip(&face_edges) {
        let [ab, bc, ca] = fe.map(mid);
        indices.push([f[0], ab, ca]);
        indices.push([ab, f[1], bc]);
        indices.push([ca, bc, f[2]]);
        indices.push([ab, bc, ca]);
    }
    TriMesh::new(out.into_iter().map(|p| p.map(|c| c as f32)).collect(), indices)
}

/// Loop-subdivides `mesh` until it has at least `min_triangles` faces (at most
/// `max_levels` steps); returns the mesh and the number of steps taken.
pub fn subdivide_to(mesh: &TriMesh, min_triangles: usize, max_levels: u32) -> (TriMesh, u32) {
    let mut m = mesh.clone();
    let mut levels = 0;
    while m.num_triangles() < min_triangles && levels < max_levels {
        m = loop_subdivide(&m);
        levels += 1;
    }
    (m, levels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::is_closed_outward;
    use crate::{procedural, Category};

    use crate::mesh::test_meshes::tetrahedron;

    fn close(a: [f32; 3], b: [f64; 3]) -> bool {
        (0..3).all(|i| (f64::from(a[i]) - b[i]).abs() < 1e-6)
    }

    #[test]
    fn loop_weights_and_closedness() {
        let t = tetrahedron();
        let s = loop_subdivide(&t);
        assert_eq!(s.num_triangles(), 16);
        assert_eq!(s.positions.len(), 4 + 6);
        assert!(is_closed_outward(&s));
        // Old vertex 0 (valence 3): 7/16·v + 3/16·(sum of the other three).
        assert!(close(s.positions[0], [3.0 / 16.0; 3]));
        // Edge (0, 2) of faces [0,2,1] and [0,3,2]: opposite corners 1 and 3.
        assert!(close(s.positions[4], [0.125, 0.375, 0.125]));
        // A seam (vertex 3 split in two) is welded: the same result.
        let mut seam = t.clone();
        seam.positions.push([0.0, 0.0, 1.0]);
        seam.indices[3] = [1, 2, 4];
        assert_eq!(loop_subdivide(&seam), s);
        // A procedural mesh stays closed and outward; two steps: 16 times the faces.
        let mug = procedural::generate(Category::Mug, 0).mesh;
        let (heavy, levels) = subdivide_to(&mug, 4 * mug.num_triangles() + 1, 5);
        assert_eq!((levels, heavy.num_triangles()), (2, 16 * mug.num_triangles()));
        assert!(is_closed_outward(&heavy));
    }

    #[test]
    fn boundary_edges_are_creases() {
        // One triangle: every edge a boundary, every vertex on two crease edges.
        let t =
            TriMesh::new(vec![[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 4.0, 0.0]], vec![[0, 1, 2]]);
        let s = loop_subdivide(&t);
        assert_eq!(s.num_triangles(), 4);
        assert!(close(s.positions[0], [0.5, 0.5, 0.0]));
        assert!(close(s.positions[3], [2.0, 0.0, 0.0]));
    }
}
