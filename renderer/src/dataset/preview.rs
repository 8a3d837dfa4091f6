//! `sarnet dataset preview`: one sample drawn in the normalized frame P:
//! the observed cloud (blue), the symmetric cloud SC (orange), the
//! template rotated by R and placed in the box (green: OC + ‖OS‖/2·R·K)
//! and the box (red: OC + R·(±OS/2)). Two orthographic panels: the camera
//! view (x right, y up) and the top view (x right, −z up). `--ply` writes
//! the same as coloured points plus box edges.

use super::format::manifest::read_manifest;
use super::format::sample::Sample;
use super::format::shard::{read_sidecar, SidecarLine};
use super::format::shard_file::ShardFile;
use super::format::template::read_template;
use super::DatasetError;
use crate::atomic_file::write_atomic;
use crate::bbox::{box_corners, BOX_EDGES};
use crate::image_io::write_png_rgb8;
use crate::Category;
use nalgebra::{Matrix3, Vector3};
use std::io::Write;
use std::path::{Path, PathBuf};

const OBSERVED: [u8; 3] = [40, 90, 220];
const SYMMETRIC: [u8; 3] = [245, 140, 20];
const TEMPLATE: [u8; 3] = [20, 170, 60];
const BOX: [u8; 3] = [220, 30, 30];

/// A sample with its model and template.
pub struct PreviewSample {
    pub sample: Sample,
    pub model: SidecarLine,
    pub template: Vec<[f32; 3]>,
    /// The shard file and the sample's index in it.
    pub shard: PathBuf,
    pub index_in_shard: usize,
}

/// Sample `index` of the dataset (counting across shards in order).
pub fn load_sample(dir: &Path, index: u64) -> Result<PreviewSample, DatasetError> {
    let manifest = read_manifest(dir)?;
    let mut base = 0u64;
    for e in &manifest.shards {
        if index < base + e.samples as u64 {
            let i = (index - base) as usize;
            let shard = dir.join(&e.file);
            let columns = ShardFile::open(&shard)?.columns()?;
            let lines = read_sidecar(&dir.join(&e.sidecar))?;
            let sample = columns.sample(i);
            let cat = Category::from_index(usize::from(sample.category)).ok_or_else(|| {
                DatasetError::Sample {
                    path: shard.clone(),
                    sample: i,
                    message: format!("category {} out of range", sample.category),
                }
            })?;
            let entry = manifest.build.templates.get(&cat).ok_or_else(|| {
                DatasetError::invalid(&dir.join("manifest.json"), format!("no template for {cat}"))
            })?;
            let template = read_template(&dir.join(&entry.file), manifest.build.template_points)?;
            let model = lines.get(i).cloned().ok_or_else(|| {
                DatasetError::invalid(&dir.join(&e.sidecar), format!("no line for sample {i}"))
            })?;
            return Ok(PreviewSample { sample, model, template, shard, index_in_shard: i });
        }
        base += e.samples as u64;
    }
    Err(DatasetError::Options(format!("--index {index}: the dataset has {base} samples")))
}

/// The point sets drawn, in frame P.
pub struct Layers {
    pub observed: Vec<Vector3<f64>>,
    pub symmetric: Vec<Vector3<f64>>,
    pub template: Vec<Vector3<f64>>,
    pub box_corners: [Vector3<f64>; 8],
}

impl Layers {
    /// The layers of a sample (only its distinct observed points).
    pub fn new(p: &PreviewSample) -> Layers {
        let s = &p.sample;
        let v = |a: &[f32; 3]| Vector3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]));
        let r = Matrix3::from_fn(|i, j| f64::from(s.rotation[i][j]));
        let (oc, os) = (v(&s.center), v(&s.size));
        let n = (s.num_valid.max(0) as usize).min(s.points.len());
        Layers {
            observed: s.points[..n].iter().map(v).collect(),
            symmetric: s.sym_points[..n].iter().map(v).collect(),
            template: p.template.iter().map(|k| oc + r * v(k) * (0.5 * os.norm())).collect(),
            box_corners: box_corners(&os).map(|c| oc + r * c),
        }
    }
}

/// An RGB8 canvas.
struct Canvas {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn dot(&mut self, x: f64, y: f64, r: i64, c: [u8; 3]) {
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        for yy in cy - r..=cy + r {
            for xx in cx - r..=cx + r {
                if xx >= 0 && yy >= 0 && (xx as usize) < self.w && (yy as usize) < self.h {
                    let i = 3 * (yy as usize * self.w + xx as usize);
                    self.rgb[i..i + 3].copy_from_slice(&c);
                }
            }
        }
    }

    fn line(&mut self, a: (f64, f64), b: (f64, f64), c: [u8; 3]) {
        let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            self.dot(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1), 0, c);
        }
    }
}

/// Draws the two panels (`size` pixels square each) side by side.
pub fn draw(layers: &Layers, size: usize) -> (u32, u32, Vec<u8>) {
    let mut canvas = Canvas { w: 2 * size, h: size, rgb: vec![255; 2 * size * size * 3] };
    type View = fn(&Vector3<f64>) -> (f64, f64);
    let views: [View; 2] = [|p| (p.x, p.y), |p| (p.x, -p.z)];
    for (panel, view) in views.iter().enumerate() {
        let all: Vec<(f64, f64)> = layers
            .observed
            .iter()
            .chain(&layers.symmetric)
            .chain(&layers.template)
            .chain(&layers.box_corners)
            .map(view)
            .collect();
        let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
        for &(x, y) in &all {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
        let span = (hi.0 - lo.0).max(hi.1 - lo.1).max(1e-9);
        let scale = 0.9 * size as f64 / span;
        let mid = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
        let offset = (panel * size) as f64;
        let px = |p: &Vector3<f64>| {
            let (x, y) = view(p);
            (
                offset + size as f64 / 2.0 + (x - mid.0) * scale,
                size as f64 / 2.0 - (y - mid.1) * scale,
            )
        };
        for (a, b) in BOX_EDGES {
            canvas.line(px(&layers.box_corners[a]), px(&layers.box_corners[b]), BOX);
        }
        for (points, color, r) in [
            (&layers.observed, OBSERVED, 1),
            (&layers.symmetric, SYMMETRIC, 1),
            (&layers.template, TEMPLATE, 2),
        ] {
            for p in points {
                let (x, y) = px(p);
                canvas.dot(x, y, r, color);
            }
        }
        if panel == 1 {
            canvas.line((size as f64, 0.0), (size as f64, size as f64), [160, 160, 160]);
        }
    }
    (canvas.w as u32, canvas.h as u32, canvas.rgb)
}

/// Writes the preview image.
pub fn write_preview_png(layers: &Layers, path: &Path) -> Result<(), DatasetError> {
    let (w, h, rgb) = draw(layers, 480);
    write_png_rgb8(path, w, h, &rgb).map_err(|e| super::error::write_error(path, e))
}

/// Writes an ASCII PLY: coloured vertices of all layers and the 12 box edges.
pub fn write_ply(layers: &Layers, path: &Path) -> Result<(), DatasetError> {
    let groups = [
        (&layers.observed[..], OBSERVED),
        (&layers.symmetric[..], SYMMETRIC),
        (&layers.template[..], TEMPLATE),
        (&layers.box_corners[..], BOX),
    ];
    let n: usize = groups.iter().map(|g| g.0.len()).sum();
    let first_corner = n - 8;
    write_atomic(path, |w| {
        write!(w, "ply\nformat ascii 1.0\ncomment sarnet dataset preview: observed (blue), SC (orange), template (green), box (red)\n")?;
        write!(w, "element vertex {n}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n")?;
        write!(w, "element edge 12\nproperty int vertex1\nproperty int vertex2\nend_header\n")?;
        for (points, c) in groups {
            for p in points {
                writeln!(w, "{} {} {} {} {} {}", p.x as f32, p.y as f32, p.z as f32, c[0], c[1], c[2])?;
            }
        }
        for (a, b) in BOX_EDGES {
            writeln!(w, "{} {}", first_corner + a, first_corner + b)?;
        }
        Ok(())
    })
    .map_err(|e| super::error::write_error(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_every_layer_in_its_colour() {
        let layers = Layers {
            observed: vec![Vector3::new(-0.5, 0.0, 0.0)],
            symmetric: vec![Vector3::new(0.5, 0.0, 0.0)],
            template: vec![Vector3::new(0.0, 0.5, 0.3)],
            box_corners: box_corners(&Vector3::new(1.5, 1.5, 1.5)),
        };
        let (w, h, rgb) = draw(&layers, 100);
        assert_eq!((w, h), (200, 100));
        for c in [OBSERVED, SYMMETRIC, TEMPLATE, BOX] {
            assert!(rgb.chunks_exact(3).any(|p| p == c), "colour {c:?} missing");
        }
        let dir = tempfile::tempdir().unwrap();
        let ply = dir.path().join("x.ply");
        write_ply(&layers, &ply).unwrap();
        let text = std::fs::read_to_string(&ply).unwrap();
        assert!(text.contains("element vertex 11\n") && text.contains("element edge 12\n"));
        assert_eq!(text.lines().count(), 14 + 11 + 12);
        assert!(text.trim_end().ends_with("6 10"), "last edge joins corners 3 and 7");
    }
}
