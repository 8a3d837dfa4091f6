//! Closed surfaces built as a stack of vertex rings between two apex
//! vertices (the topology of a sphere), and the exactly symmetric unit
//! circle they are sampled on.
//!
//! The quads between rings are split with diagonals that alternate with
//! the ring position j, which (with a ring size divisible by 4) keeps the
//! triangulation invariant under both the half turn j → j + n/2 and the
//! mirror j → −j of the ring.

use super::detmath::sin_cos;
use super::mesh64::Mesh64;

/// Rounds a requested ring size up to a multiple of 4, at least 8.
pub(crate) fn ring_size(requested: u32) -> usize {
    (requested.max(8) as usize).div_ceil(4) * 4
}

/// Samples (cos θ, sin θ) of θ = 2πj/n, j = 0..n, for n divisible by 4.
/// The table is exactly symmetric: entry n−j is (c, −s) and entry j + n/2
/// is (−c, −s) of entry j, bit for bit.
pub(crate) fn circle(n: usize) -> Vec<[f64; 2]> {
    assert!(n >= 4 && n.is_multiple_of(4), "ring size {n} must be a multiple of 4");
    let q = n / 4;
    let mut t = vec![[0.0; 2]; n];
    for (j, e) in t.iter_mut().enumerate().take(q).skip(1) {
        let (s, c) = sin_cos(std::f64::consts::TAU * j as f64 / n as f64);
        *e = [c, s];
    }
    t[0] = [1.0, 0.0];
    t[q] = [0.0, 1.0];
    for j in q + 1..=2 * q {
        let [c, s] = t[2 * q - j];
        t[j] = [-c, s];
    }
    for j in 2 * q + 1..n {
        let [c, s] = t[n - j];
        t[j] = [c, -s];
    }
    t
}

/// Builds the closed surface apex `start` → rings → apex `end`.
///
/// All rings have the same size (divisible by 4) and no two consecutive
/// rings share a vertex. The surface faces outward when, at each vertex,
/// (direction to the next ring) × (direction to the next vertex in the
/// ring) points outward; the fans at the apexes follow.
pub(crate) fn ring_stack(start: [f64; 3], rings: &[Vec<[f64; 3]>], end: [f64; 3]) -> Mesh64 {
    assert!(!rings.is_empty(), "a ring stack needs at least one ring");
    let m = rings[0].len();
    assert!(m >= 4 && m.is_multiple_of(4), "ring size {m} must be a multiple of 4");
    let k_rings = rings.len();
    let mut positions = Vec::with_capacity(k_rings * m + 2);
    positions.push(start);
    for ring in rings {
        assert_eq!(ring.len(), m, "rings must have equal sizes");
        positions.extend_from_slice(ring);
    }
    positions.push(end);
    let end_id = (k_rings * m + 1) as u32;
    let v = |k: usize, j: usize| (1 + k * m + j % m) as u32;

    let mut indices = Vec::with_capacity(2 * m * k_rings);
    for j in 0..m {
        indices.push([0, v(0, j), v(0, j + 1)]);
    }
    for k in 0..k_rings - 1 {
        for j in 0..m {
            let (c00, c10, c01, c11) = (v(k, j), v(k + 1, j), v(k, j + 1), v(k + 1, j + 1));
            if j % 2 == 0 {
                indices.push([c00, c10, c01]);
                indices.push([c10, c11, c01]);
            } else {
                indices.push([c00, c10, c11]);
                indices.push([c00, c11, c01]);
            }
        }
    }
    for j in 0..m {
        indices.push([end_id, v(k_rings - 1, j + 1), v(k_rings - 1, j)]);
    }
    Mesh64 { positions, indices }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_is_exactly_symmetric() {
        for n in [8, 12, 64, 128] {
            let t = circle(n);
            for j in 0..n {
                let [c, s] = t[j];
                assert!((c - (std::f64::consts::TAU * j as f64 / n as f64).cos()).abs() < 1e-15);
                assert_eq!(t[(n - j) % n], [c, if j == 0 { s } else { -s }]);
                assert_eq!(t[(j + n / 2) % n], [-c, -s]);
            }
        }
        assert_eq!(ring_size(6), 8);
        assert_eq!(ring_size(130), 132);
    }
}
