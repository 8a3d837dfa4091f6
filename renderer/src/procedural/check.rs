//! Test helpers: watertightness per connected component and exact
//! symmetry of a mesh (vertex set and face set).

use crate::TriMesh;
use std::collections::HashMap;

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Asserts that every connected component (vertices joined by faces) is a
/// closed, consistently oriented 2-manifold of sphere topology facing
/// outward: each directed edge used once and its reverse once (so each
/// undirected edge by exactly two faces), each vertex link a single
/// cycle, V − E + F = 2, positive signed volume; and that no vertex is
/// unused. Returns the number of components.
pub(crate) fn assert_watertight(mesh: &TriMesh) -> usize {
    let nv = mesh.positions.len();
    let mut parent: Vec<usize> = (0..nv).collect();
    let mut used = vec![false; nv];
    for t in &mesh.indices {
        assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "face {t:?} repeats a vertex");
        for &i in t {
            used[i as usize] = true;
        }
        let a = find(&mut parent, t[0] as usize);
        for &i in &t[1..] {
            let b = find(&mut parent, i as usize);
            parent[b] = a;
        }
    }
    assert!(used.iter().all(|&u| u), "mesh has unused vertices");
    let mut comps: HashMap<usize, Vec<[u32; 3]>> = HashMap::new();
    for t in &mesh.indices {
        comps.entry(find(&mut parent, t[0] as usize)).or_default().push(*t);
    }
    for (root, faces) in &comps {
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next: HashMap<(u32, u32), u32> = HashMap::new();
        let mut volume = 0.0f64;
        for t in faces {
            for k in 0..3 {
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                *directed.entry((a, b)).or_default() += 1;
                // Around vertex a, this face leads from b to c.
                assert!(next.insert((a, b), c).is_none(), "vertex {a}: link not a cycle");
            }
            let p = t.map(|i| mesh.positions[i as usize].map(f64::from));
            volume += p[0][0] * (p[1][1] * p[2][2] - p[1][2] * p[2][1])
                - p[0][1] * (p[1][0] * p[2][2] - p[1][2] * p[2][0])
                + p[0][2] * (p[1][0] * p[2][1] - p[1][1] * p[2][0]);
        }
        for (&(a, b), &n) in &directed {
            assert_eq!(n, 1, "component {root}: directed edge {a}->{b} used {n} times");
            assert_eq!(
                directed.get(&(b, a)),
                Some(&1),
                "component {root}: edge {a}-{b} is a boundary edge"
            );
        }
        // Vertex links: following b → c around a must close after all faces.
        let mut around: HashMap<u32, (u32, usize)> = HashMap::new();
        for &(a, b) in next.keys() {
            let e = around.entry(a).or_insert((b, 0));
            e.1 += 1;
        }
        for (&a, &(start, count)) in &around {
            let (mut b, mut steps) = (start, 0);
            loop {
                b = next[&(a, b)];
                steps += 1;
                if b == start {
                    break;
                }
                assert!(steps <= count, "vertex {a}: link not a cycle");
            }
            assert_eq!(steps, count, "vertex {a}: link has several cycles (non-manifold vertex)");
        }
        let (v, e, f) = (around.len() as i64, directed.len() as i64 / 2, faces.len() as i64);
        assert_eq!(v - e + f, 2, "component {root}: Euler characteristic {}", v - e + f);
        assert!(
            volume > 0.0,
            "component {root}: signed volume {volume} not positive (faces inward)"
        );
    }
    comps.len()
}

/// Asserts that `map` (a rotation if `reflection` is false, a reflection
/// otherwise) maps the mesh onto itself: every mapped vertex lies within
/// `tol` of exactly one vertex (a bijection), and every mapped face is a
/// face, with the same cyclic order for a rotation and the reversed one
/// for a reflection.
pub(crate) fn assert_symmetric(
    mesh: &TriMesh,
    map: impl Fn([f32; 3]) -> [f32; 3],
    reflection: bool,
    tol: f32,
) {
    let cell = 4.0 * tol;
    let key = |p: [f32; 3]| p.map(|x| (x / cell).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for (i, p) in mesh.positions.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(i as u32);
    }
    let mut image = vec![0u32; mesh.positions.len()];
    let mut hit = vec![false; mesh.positions.len()];
    for (i, p) in mesh.positions.iter().enumerate() {
        let q = map(*p);
        let k = key(q);
        let mut found = Vec::new();
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &j in grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]).into_iter().flatten() {
                        let r = mesh.positions[j as usize];
                        if (0..3).all(|a| (r[a] - q[a]).abs() <= tol) {
                            found.push(j);
                        }
                    }
                }
            }
        }
        assert_eq!(found.len(), 1, "vertex {i} {p:?} maps to {q:?}, matching {found:?}");
        image[i] = found[0];
        assert!(!hit[found[0] as usize], "two vertices map onto vertex {}", found[0]);
        hit[found[0] as usize] = true;
    }
    let canon = |t: [u32; 3]| {
        let k = (0..3).min_by_key(|&k| t[k]).unwrap();
        [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
    };
    let faces: std::collections::HashSet<[u32; 3]> =
        mesh.indices.iter().map(|&t| canon(t)).collect();
    for t in &mesh.indices {
        let m = t.map(|i| image[i as usize]);
        let m = if reflection { [m[0], m[2], m[1]] } else { m };
        assert!(faces.contains(&canon(m)), "face {t:?} maps to {m:?}, which is not a face");
    }
}
