//! Closed primitives that are not plain revolutions: boxes with rounded
//! edges and tubes swept along a centre line in the xy plane.

use super::detmath::sin_cos;
use super::mesh64::Mesh64;
use super::profile::P2;
use super::rings::{circle, ring_stack};

/// Coordinates along one box axis, symmetric about 0 bit for bit: a flat
/// middle of cells no longer than `max_cell`, then `arc` samples per side
/// spaced so the rounded edge gets equal angles (a·tan φ).
fn axis_samples(half: f64, radius: f64, arc: usize, max_cell: f64) -> Vec<f64> {
    let flat = half - radius;
    let cells = ((flat / max_cell).ceil() as usize).max(1);
    let mut pos: Vec<f64> = (0..=cells).map(|i| flat * i as f64 / cells as f64).collect();
    for i in 1..=arc {
        if i == arc {
            pos.push(half);
        } else {
            let (s, c) = sin_cos(std::f64::consts::FRAC_PI_4 * i as f64 / arc as f64);
            pos.push(flat + radius * s / c);
        }
    }
    let mut all: Vec<f64> = pos[1..].iter().rev().map(|x| -x).collect();
    all.extend(pos);
    all
}

/// A box of half extents `half` centred at the origin whose edges and
/// corners are rounded with `radius` (0 < radius < every half extent),
/// each quarter-round edge in 2·`arc` pieces and flat faces in cells of at
/// most `max_cell`.
///
/// Built as a subdivided cube whose points are pushed onto the rounded
/// surface; the grid is symmetric about each axis and the quads are split
/// mirror-symmetrically about z = 0, so the mesh maps onto itself (faces
/// included) under z → −z.
pub(crate) fn rounded_box(half: [f64; 3], radius: f64, arc: usize, max_cell: f64) -> Mesh64 {
    assert!(
        half.iter().all(|&h| radius > 0.0 && radius < h),
        "rounding radius must be below every half extent"
    );
    let arc = arc.max(1);
    let s: [Vec<f64>; 3] = std::array::from_fn(|a| axis_samples(half[a], radius, arc, max_cell));
    let n = [s[0].len() - 1, s[1].len() - 1, s[2].len() - 1];
    let inner = half.map(|h| h - radius);
    let mut ids = vec![u32::MAX; (n[0] + 1) * (n[1] + 1) * (n[2] + 1)];
    let mut positions = Vec::new();
    let mut vertex = |g: [usize; 3], positions: &mut Vec<[f64; 3]>| -> u32 {
        let slot = &mut ids[(g[0] * (n[1] + 1) + g[1]) * (n[2] + 1) + g[2]];
        if *slot == u32::MAX {
            let p = [s[0][g[0]], s[1][g[1]], s[2][g[2]]];
            let q: [f64; 3] = std::array::from_fn(|a| p[a].clamp(-inner[a], inner[a]));
            let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            *slot = positions.len() as u32;
            positions.push(std::array::from_fn(|a| q[a] + radius * d[a] / l));
        }
        *slot
    };
    let mut indices = Vec::new();
    for a in 0..3 {
        let (u, v) = ((a + 1) % 3, (a + 2) % 3);
        for side in [0, n[a]] {
            for iu in 0..n[u] {
                for iv in 0..n[v] {
                    let at = |du: usize, dv: usize| {
                        let mut g = [0; 3];
                        g[a] = side;
                        g[u] = iu + du;
                        g[v] = iv + dv;
                        g
                    };
                    let c00 = vertex(at(0, 0), &mut positions);
                    let c10 = vertex(at(1, 0), &mut positions);
                    let c11 = vertex(at(1, 1), &mut positions);
                    let c01 = vertex(at(0, 1), &mut positions);
                    // Diagonal c00–c11 ("A") or c10–c01 ("B"): mirrored about
                    // the middle of the z axis so z → −z keeps the face set.
                    let iz = if u == 2 {
                        Some(iu)
                    } else if v == 2 {
                        Some(iv)
                    } else {
                        None
                    };
                    let diag_a = iz.is_none_or(|iz| iz < n[2] / 2);
                    let tris = if diag_a {
                        [[c00, c10, c11], [c00, c11, c01]]
                    } else {
                        [[c00, c10, c01], [c10, c11, c01]]
                    };
                    for t in tris {
                        indices.push(if side == 0 { [t[0], t[2], t[1]] } else { t });
                    }
                }
            }
        }
    }
    Mesh64 { positions, indices }
}

/// A tube swept along a centre line in the z = 0 plane, capped with flat
/// fans at both ends. At path point i the cross-section is an ellipse with
/// in-plane radius `radii[i].0` and half-width along z `radii[i].1`,
/// sampled with `segments` vertices (a multiple of 4). The tube is
/// symmetric under z → −z. The path must not turn tighter than the radius.
pub(crate) fn tube_xy(path: &[P2], radii: &[(f64, f64)], segments: usize) -> Mesh64 {
    let n = path.len();
    assert!(
        n >= 2 && radii.len() == n,
        "a tube needs a path of 2+ points and one radius pair per point"
    );
    // The path must bend no tighter than the in-plane radius (the
    // circumradius of consecutive points bounds the radius of curvature).
    assert!(
        (1..n - 1).all(|i| {
            let (a, b, c) = (path[i - 1], path[i], path[i + 1]);
            let (u, v, w) = (
                [b[0] - a[0], b[1] - a[1]],
                [c[0] - b[0], c[1] - b[1]],
                [c[0] - a[0], c[1] - a[1]],
            );
            let l = |p: [f64; 2]| (p[0] * p[0] + p[1] * p[1]).sqrt();
            let twice_area = (u[0] * v[1] - u[1] * v[0]).abs();
            twice_area == 0.0 || l(u) * l(v) * l(w) / (2.0 * twice_area) > radii[i].0
        }),
        "tube path bends tighter than the tube radius"
    );
    let circ = circle(segments);
    let rings: Vec<Vec<[f64; 3]>> = (0..n)
        .map(|i| {
            let (a, b) = (path[i.saturating_sub(1)], path[(i + 1).min(n - 1)]);
            let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
            let l = (tx * tx + ty * ty).sqrt();
            // In-plane normal T × ẑ, so (along path) × (around ring) is outward.
            let nrm = [ty / l, -tx / l];
            let (rho, w) = radii[i];
            let c = path[i];
            circ.iter()
                .map(|&[cs, sn]| [c[0] + rho * cs * nrm[0], c[1] + rho * cs * nrm[1], w * sn])
                .collect()
        })
        .collect();
    let (s, e) = (path[0], path[n - 1]);
    ring_stack([s[0], s[1], 0.0], &rings, [e[0], e[1], 0.0])
}
