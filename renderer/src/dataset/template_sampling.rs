//! Making category templates (SARNET_SPEC.md §1.2): a template mesh
//! sampled densely and deterministically on its surface, reduced by
//! farthest-point sampling (start at index 0, greedy max-min distance) to
//! 36 (or 16, 128) points, then normalized to centroid 0 and max radius 1.
//! (The files they are kept in are `format::template`.)

use super::rng::{Purpose, Stream};
use crate::normalisation::Normalisation;
use crate::{Category, TriMesh};
use nalgebra::Vector3;

/// `n` points on the surface of `mesh`, area-weighted, from a fixed
/// stream of `seed` (the same mesh and seed always give the same points).
pub fn sample_surface(mesh: &TriMesh, n: usize, seed: u64, category: Category) -> Vec<[f64; 3]> {
    let p = |i: u32| mesh.positions[i as usize].map(f64::from);
    let mut cumulative = Vec::with_capacity(mesh.indices.len());
    let mut total = 0.0;
    for t in &mesh.indices {
        let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let cr = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        total += 0.5 * (cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]).sqrt();
        cumulative.push(total);
    }
    let mut rng = Stream::new(seed, category.index() as u64, Purpose::Template, 0);
    (0..n)
        .map(|_| {
            let x = rng.unit() * total;
            let k = cumulative.partition_point(|&c| c <= x).min(cumulative.len() - 1);
            let t = mesh.indices[k];
            let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
            // Uniform on the triangle: fold the unit square onto it.
            let (mut r1, mut r2) = (rng.unit(), rng.unit());
            if r1 + r2 > 1.0 {
                (r1, r2) = (1.0 - r1, 1.0 - r2);
            }
            std::array::from_fn(|i| a[i] + r1 * (b[i] - a[i]) + r2 * (c[i] - a[i]))
        })
        .collect()
}

/// Farthest-point sampling: index 0 first, then repeatedly the point
/// farthest from those chosen (ties: the lowest index). Returns `k`
/// indices (all points if there are fewer).
pub fn farthest_point_sampling(points: &[[f64; 3]], k: usize) -> Vec<usize> {
    let k = k.min(points.len());
    if k == 0 {
        return Vec::new();
    }
    let d2 = |a: &[f64; 3], b: &[f64; 3]| {
        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
    };
    let mut chosen = vec![0usize];
    let mut nearest: Vec<f64> = points.iter().map(|p| d2(p, &points[0])).collect();
    while chosen.len() < k {
        let mut best = 0;
        for (i, &d) in nearest.iter().enumerate() {
            if d > nearest[best] {
                best = i;
            }
        }
        chosen.push(best);
        let b = points[best];
        for (d, p) in nearest.iter_mut().zip(points) {
            *d = d.min(d2(p, &b));
        }
    }
    chosen
}

/// Moves the centroid to 0 and scales the largest radius to 1: the one
/// [`Normalisation`] of training samples and predictions. A cloud with no
/// such frame (empty, or one point repeated) is only moved to its first point.
pub fn normalize_cloud(points: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let cloud: Vec<Vector3<f64>> = points.iter().map(|&p| Vector3::from(p)).collect();
    let norm = Normalisation::fit(&cloud).unwrap_or(Normalisation {
        centre: cloud.first().copied().unwrap_or_default(),
        scale: 1.0,
    });
    cloud.iter().map(|q| norm.normalise(q).into()).collect()
}

/// The template of a mesh: `samples` surface points, FPS to `n`, normalized.
pub fn template_from_mesh(
    mesh: &TriMesh,
    category: Category,
    n: usize,
    samples: usize,
    seed: u64,
) -> Vec<[f32; 3]> {
    let cloud = sample_surface(mesh, samples, seed, category);
    let picked: Vec<[f64; 3]> =
        farthest_point_sampling(&cloud, n).into_iter().map(|i| cloud[i]).collect();
    normalize_cloud(&picked).into_iter().map(|p| p.map(|v| v as f32)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fps_starts_at_zero_and_takes_the_farthest_point_each_time() {
        let pts =
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [5.0, 0.0, 0.0], [2.0, 0.0, 0.0], [-3.0, 0.0, 0.0]];
        assert_eq!(farthest_point_sampling(&pts, 4), vec![0, 2, 4, 3]);
        assert_eq!(farthest_point_sampling(&pts, 9).len(), 5);
    }

    #[test]
    fn templates_are_normalized_deterministic_and_on_the_surface() {
        let mesh = crate::procedural::generate(Category::Can, 3).mesh;
        let a = template_from_mesh(&mesh, Category::Can, 36, 4000, 0);
        assert_eq!(a, template_from_mesh(&mesh, Category::Can, 36, 4000, 0));
        assert_eq!(a.len(), 36);
        let pts: Vec<[f64; 3]> = a.iter().map(|p| p.map(f64::from)).collect();
        let c: [f64; 3] = std::array::from_fn(|k| pts.iter().map(|p| p[k]).sum::<f64>() / 36.0);
        let r = pts
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
            .fold(0.0, f64::max);
        assert!(c.iter().all(|v| v.abs() < 1e-6) && (r - 1.0).abs() < 1e-6, "{c:?} {r}");
        // Spread: FPS points are far apart (a 36-point cover of a can).
        let min_gap = (0..36)
            .flat_map(|i| (0..i).map(move |j| (i, j)))
            .map(|(i, j)| (0..3).map(|k| (pts[i][k] - pts[j][k]).powi(2)).sum::<f64>().sqrt())
            .fold(f64::MAX, f64::min);
        assert!(min_gap > 0.15, "{min_gap}");
        // Surface samples lie on the can: its side is a cylinder of radius ext_x/2.
        let s = sample_surface(&mesh, 500, 1, Category::Can);
        let e = mesh.aabb().unwrap().extents();
        for p in s {
            let rho = (p[0] * p[0] + p[2] * p[2]).sqrt();
            let on_side = (rho - f64::from(e[0]) / 2.0).abs() < 0.01;
            let on_cap = (p[1].abs() - f64::from(e[1]) / 2.0).abs() < 0.05;
            assert!(on_side || on_cap || rho < f64::from(e[0]) / 2.0 + 1e-6, "{p:?}");
        }
    }
}
