//! How the colour images of a build look (`--keep-images` writes them as
//! `_color.png`): per image, lights, per-instance albedo, the support
//! plane's colour and the background, all drawn from the stream
//! (seed, image, `Purpose::Appearance`), so they change neither any other
//! draw nor any depth, mask or NOCS byte.
//!
//! The ranges (fixed here, not in the config, because nothing else reads
//! them): a key light within 60° of the camera's up-and-behind direction,
//! intensity 0.6–1.0; a fill light anywhere in front of the scene,
//! intensity 0–0.4; ambient 0.05–0.25; objects' albedo uniform in HSV
//! (any hue, saturation 0.1–0.9, value 0.25–0.95) with specular strength
//! 0–0.5 and exponent 8–64; the plane a desaturated colour (saturation
//! 0–0.35, value 0.3–0.9) without specular; the background grey 40–200.

use super::rng::{Purpose, Stream};
use crate::gpu::{Light, Material, Shading};

/// Linear RGB of a colour given in HSV (h in [0, 1)), gamma-decoded with 2 (squared) so it looks
/// like the HSV colour once the shader encodes it again.
fn hsv_to_linear(h: f64, s: f64, v: f64) -> [f32; 3] {
    let i = (h * 6.0).floor();
    let f = h * 6.0 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - f * s), v * (1.0 - (1.0 - f) * s));
    let rgb = match (i as i64).rem_euclid(6) {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    };
    rgb.map(|c| (c * c) as f32)
}

/// A unit direction within `spread` radians of `axis` (unit), uniform in angle.
fn around(axis: [f64; 3], spread: f64, rng: &mut Stream) -> [f32; 3] {
    let theta = spread * rng.unit().sqrt();
    let phi = std::f64::consts::TAU * rng.unit();
    // Any two unit vectors perpendicular to the axis.
    let helper = if axis[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    };
    let norm = |a: [f64; 3]| {
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        a.map(|c| c / n)
    };
    let e1 = norm(cross(axis, helper));
    let e2 = cross(axis, e1);
    let (st, ct) = theta.sin_cos();
    let d = [0, 1, 2].map(|k| ct * axis[k] + st * (phi.cos() * e1[k] + phi.sin() * e2[k]));
    norm(d).map(|c| c as f32)
}

/// The shading of image `image` with `objects` objects drawn first, then the plane.
pub fn image_shading(seed: u64, image: u64, objects: usize) -> Shading {
    let mut rng = Stream::new(seed, image, Purpose::Appearance, 0);
    // OpenCV camera frame: up is −y, towards the camera is −z.
    let key = Light {
        towards: around([0.0, -0.8, -0.6], 60f64.to_radians(), &mut rng),
        intensity: rng.uniform([0.6, 1.0]) as f32,
    };
    let fill = Light {
        towards: around([0.0, 0.0, -1.0], 80f64.to_radians(), &mut rng),
        intensity: rng.uniform([0.0, 0.4]) as f32,
    };
    let ambient = rng.uniform([0.05, 0.25]) as f32;
    let shininess = rng.uniform([8.0, 64.0]) as f32;
    let mut materials: Vec<Material> = (0..objects)
        .map(|_| {
            let albedo =
                hsv_to_linear(rng.unit(), rng.uniform([0.1, 0.9]), rng.uniform([0.25, 0.95]));
            Material { albedo, specular: rng.uniform([0.0, 0.5]) as f32 }
        })
        .collect();
    let plane = hsv_to_linear(rng.unit(), rng.uniform([0.0, 0.35]), rng.uniform([0.3, 0.9]));
    materials.push(Material { albedo: plane, specular: 0.0 });
    let grey = rng.uniform([40.0, 200.0]).round() as u8;
    Shading { lights: [key, fill], ambient, shininess, materials, background: [grey; 3] }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shading_is_seeded_and_differs_between_images() {
        assert_eq!(image_shading(3, 7, 2), image_shading(3, 7, 2));
        assert_ne!(image_shading(3, 7, 2), image_shading(3, 8, 2));
        let s = image_shading(3, 7, 2);
        assert_eq!(s.materials.len(), 3);
        for l in &s.lights {
            let n: f32 = l.towards.iter().map(|c| c * c).sum();
            assert!((n - 1.0).abs() < 1e-5);
        }
        // The key light comes from above the camera (−y in OpenCV).
        assert!(s.lights[0].towards[1] < 0.3, "{:?}", s.lights[0]);
        assert!(s.materials.iter().all(|m| m.albedo.iter().all(|&c| (0.0..=1.0).contains(&c))));
    }

    #[test]
    fn hsv_primaries() {
        assert_eq!(hsv_to_linear(0.0, 1.0, 1.0), [1.0, 0.0, 0.0]);
        assert_eq!(hsv_to_linear(1.0 / 3.0, 1.0, 1.0), [0.0, 1.0, 0.0]);
        let g = hsv_to_linear(0.5, 0.0, 0.5);
        assert!((g[0] - 0.25).abs() < 1e-6 && g[0] == g[2]);
    }
}
