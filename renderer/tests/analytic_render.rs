//! Analytic tests of the renderer on lavapipe (or whatever adapter is
//! present): a sphere, a tilted plane and a box at 0.3 to 2 m, compared
//! with exact ray casts at pixel centres.
//!
//! - every interior pixel's depth within 0.1 mm of the ray-cast value;
//! - every back-projected pixel within 0.2 mm of the surface;
//! - mask edges within one pixel of the analytic silhouette.

mod render_common;

use nalgebra::{Matrix3, Vector3};
use render_common::{render_one, renderer};
use sarnet_renderer::frame::{Frame, MASK_BACKGROUND};
use sarnet_renderer::{Intrinsics, TriMesh};

/// An icosphere of radius 1 subdivided `levels` times.
fn icosphere(levels: u32) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<Vector3<f64>> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| Vector3::from(*p).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut cache = std::collections::HashMap::new();
        let mut mid = |a: u32, b: u32, v: &mut Vec<Vector3<f64>>| {
            *cache.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                (v.len() - 1) as u32
            })
        };
        let mut nf = Vec::with_capacity(f.len() * 4);
        for [a, b, c] in f {
            let ab = mid(a, b, &mut v);
            let bc = mid(b, c, &mut v);
            let ca = mid(c, a, &mut v);
            nf.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = nf;
    }
    TriMesh::new(v.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect(), f)
}

/// An axis-aligned box with half-extents `h`, centred at the origin.
fn cuboid(h: [f32; 3]) -> TriMesh {
    let mut p = Vec::new();
    for i in 0..8u32 {
        p.push([
            if i & 1 == 0 { -h[0] } else { h[0] },
            if i & 2 == 0 { -h[1] } else { h[1] },
            if i & 4 == 0 { -h[2] } else { h[2] },
        ]);
    }
    let f = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    TriMesh::new(p, f)
}

fn model(r: Matrix3<f64>, s: f64, t: Vector3<f64>) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = r[(i, j)] * s;
        }
        m[i][3] = t[i];
    }
    m[3][3] = 1.0;
    m
}

fn rot(axis: [f64; 3], deg: f64) -> Matrix3<f64> {
    *nalgebra::Rotation3::from_axis_angle(
        &nalgebra::Unit::new_normalize(Vector3::from(axis)),
        deg.to_radians(),
    )
    .matrix()
}

/// Exact hit depth (camera z) of a ray with a sphere, or None.
fn hit_sphere(d: Vector3<f64>, c: Vector3<f64>, r: f64) -> Option<f64> {
    let a = d.dot(&d);
    let b = -2.0 * d.dot(&c);
    let cc = c.dot(&c) - r * r;
    let disc = b * b - 4.0 * a * cc;
    (disc >= 0.0).then(|| (-b - disc.sqrt()) / (2.0 * a))
}

/// Exact hit depth of a ray with an oriented box (slab method).
fn hit_box(d: Vector3<f64>, r: &Matrix3<f64>, t: Vector3<f64>, h: [f64; 3]) -> Option<f64> {
    let o = r.transpose() * (-t);
    let dl = r.transpose() * d;
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..3 {
        let (lo, hi) = ((-h[a] - o[a]) / dl[a], (h[a] - o[a]) / dl[a]);
        t0 = t0.max(lo.min(hi));
        t1 = t1.min(lo.max(hi));
    }
    (t0 <= t1 && t0 > 0.0).then_some(t0)
}

struct Check {
    interior: usize,
    max_depth_err_mm: f64,
    max_surface_err_mm: f64,
    mask_mismatch_far_from_edge: usize,
}

/// Compares a frame with an exact ray cast. `hit(u, v, offset)` returns
/// the ray-cast depth through (u + offset.0, v + offset.1); `dist(p)` the
/// distance of a camera point from the surface. A pixel is interior when
/// the rays through all four pixel corners hit too.
fn check(
    frame: &Frame,
    k: &Intrinsics,
    id: u8,
    hit: impl Fn(f64, f64) -> Option<f64>,
    dist: impl Fn(Vector3<f64>) -> f64,
) -> Check {
    let mut c = Check {
        interior: 0,
        max_depth_err_mm: 0.0,
        max_surface_err_mm: 0.0,
        mask_mismatch_far_from_edge: 0,
    };
    for v in 0..k.height {
        for u in 0..k.width {
            let (uf, vf) = (f64::from(u), f64::from(v));
            let centre = hit(uf, vf);
            let rendered = frame.mask_at(u, v) == id;
            // Silhouette within one pixel: a mask disagreement is allowed
            // only where the analytic silhouette passes within a pixel.
            let near_edge = [
                (-1.0, -1.0),
                (1.0, -1.0),
                (-1.0, 1.0),
                (1.0, 1.0),
                (0.0, 1.0),
                (1.0, 0.0),
                (0.0, -1.0),
                (-1.0, 0.0),
            ]
            .iter()
            .any(|(du, dv)| hit(uf + du, vf + dv).is_some() != centre.is_some());
            if rendered != centre.is_some() && !near_edge {
                c.mask_mismatch_far_from_edge += 1;
            }
            let corners = [(-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5), (0.5, 0.5)];
            let interior =
                centre.is_some() && corners.iter().all(|(du, dv)| hit(uf + du, vf + dv).is_some());
            if interior && rendered {
                let z = f64::from(frame.depth_at(u, v));
                let zt = centre.unwrap();
                c.interior += 1;
                c.max_depth_err_mm = c.max_depth_err_mm.max((z - zt).abs() * 1000.0);
                let p = Vector3::from(k.back_project(uf, vf, z));
                c.max_surface_err_mm = c.max_surface_err_mm.max(dist(p) * 1000.0);
            } else if interior {
                c.mask_mismatch_far_from_edge += 1;
            }
        }
    }
    c
}

fn assert_check(name: &str, c: &Check, min_interior: usize) {
    eprintln!(
        "{name}: {} interior px, max |dz| {:.4} mm, max surface dist {:.4} mm, {} mask errors off the edge",
        c.interior, c.max_depth_err_mm, c.max_surface_err_mm, c.mask_mismatch_far_from_edge
    );
    assert!(c.interior >= min_interior, "{name}: only {} interior pixels", c.interior);
    assert!(c.max_depth_err_mm <= 0.1, "{name}: depth error {} mm > 0.1 mm", c.max_depth_err_mm);
    assert!(
        c.max_surface_err_mm <= 0.2,
        "{name}: back-projection {} mm off the surface > 0.2 mm",
        c.max_surface_err_mm
    );
    assert_eq!(
        c.mask_mismatch_far_from_edge, 0,
        "{name}: mask differs from the silhouette by more than one pixel"
    );
}

#[test]
fn sphere_depth_matches_ray_cast() {
    let mut r = renderer();
    let k = Intrinsics::preset("camera").unwrap();
    // Level 7: 327,680 faces, fine enough that the mesh is within ~2 µm of the sphere.
    let sphere = r.upload(&icosphere(7));
    for (centre, radius) in
        [([0.03, -0.02, 0.3], 0.05), ([-0.1, 0.05, 0.9], 0.12), ([0.2, 0.1, 2.0], 0.2)]
    {
        let c = Vector3::from(centre);
        let frame = render_one(&mut r, k, &sphere, model(Matrix3::identity(), radius, c), 1, true);
        let hit = |u: f64, v: f64| hit_sphere(Vector3::from(k.ray(u, v)), c, radius);
        let res = check(&frame, &k, 1, hit, |p| ((p - c).norm() - radius).abs());
        assert_check(&format!("sphere at {} m", centre[2]), &res, 1000);
    }
}

#[test]
fn tilted_plane_depth_matches_ray_cast() {
    let mut r = renderer();
    let k = Intrinsics::preset("real").unwrap();
    // A large thin box seen face-on is a plane; tilt it 35° about x and 20° about y.
    let slab = r.upload(&cuboid([0.5, 0.5, 0.0005]));
    for z in [0.3, 1.0, 2.0] {
        let rm = rot([1.0, 0.0, 0.0], 35.0) * rot([0.0, 1.0, 0.0], 20.0);
        let t = Vector3::new(0.02, -0.01, z);
        let s = z * 0.5; // keep the plane larger than the view's centre
        let frame = render_one(&mut r, k, &slab, model(rm, s, t), 3, false);
        let h = [0.5 * s, 0.5 * s, 0.0005 * s];
        let hit = |u: f64, v: f64| hit_box(Vector3::from(k.ray(u, v)), &rm, t, h);
        let n = rm * Vector3::z();
        let front = t - n * h[2] * n.dot(&t).signum();
        let res = check(&frame, &k, 3, hit, |p| (p - front).dot(&n).abs());
        assert_check(&format!("plane at {z} m"), &res, 20_000);
    }
}

#[test]
fn box_depth_and_silhouette_match_ray_cast() {
    let mut r = renderer();
    let k = Intrinsics::preset("d435").unwrap();
    let cube = r.upload(&cuboid([0.5, 0.5, 0.5]));
    for (z, size) in [(0.3, 0.08), (0.8, [0.2, 0.12, 0.1][0]), (2.0, 0.4)] {
        let rm = rot([0.3, 1.0, 0.2], 40.0);
        let t = Vector3::new(-0.03, 0.02, z);
        let h = [0.5 * size; 3];
        let frame = render_one(&mut r, k, &cube, model(rm, size, t), 7, false);
        let hit = |u: f64, v: f64| hit_box(Vector3::from(k.ray(u, v)), &rm, t, h);
        let dist = |p: Vector3<f64>| {
            // Distance to the box surface from a point on or near it.
            let l = rm.transpose() * (p - t);
            (0..3).map(|a| (l[a].abs() - h[a]).abs()).fold(f64::INFINITY, f64::min)
        };
        let res = check(&frame, &k, 7, hit, dist);
        assert_check(&format!("box at {z} m"), &res, 1000);
        // Background is 255 and depth 0 there.
        let bg = frame.mask.iter().zip(&frame.depth).filter(|(m, _)| **m == MASK_BACKGROUND);
        assert!(bg.clone().count() > 0);
        assert!(bg.into_iter().all(|(_, d)| *d == 0.0));
    }
}
