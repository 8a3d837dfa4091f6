//! Helpers of the dataset tests: small procedural builds, reading every
//! sample back, and exact point-to-mesh distances.

#![allow(dead_code)]

mod file_tree;
mod synthetic;

#[allow(unused_imports)]
pub use file_tree::{files, tree};
#[allow(unused_imports)]
pub use synthetic::{synthetic_sample, synthetic_set, POINTS};

use nalgebra::Vector3;
use sarnet_renderer::dataset::format::manifest::read_manifest;
use sarnet_renderer::dataset::format::shard::{read_sidecar, SidecarLine};
use sarnet_renderer::dataset::format::Sample;
use sarnet_renderer::dataset::format::ShardFile;
use sarnet_renderer::dataset::{build, BuildOptions, BuildSummary, SourceSpec};
use sarnet_renderer::mesh::lists::Split;
use sarnet_renderer::TriMesh;
use std::collections::HashMap;
use std::path::Path;

/// Options of a small procedural train build into `out`.
pub fn small_build(out: &Path, images: u64, seed: u64) -> BuildOptions {
    let mut o =
        BuildOptions::new(SourceSpec::Procedural, Split::Train, out.to_path_buf(), images, seed);
    o.objects_per_image = (2, 4);
    o.images_per_file = Some(4);
    o.command_line = vec!["test".into()];
    o
}

/// Runs a build, panicking with the error.
pub fn run(o: &BuildOptions) -> BuildSummary {
    build(o).unwrap_or_else(|e| panic!("build failed: {e}"))
}

/// Every sample of a finished dataset with its sidecar line.
pub fn samples(dir: &Path) -> Vec<(Sample, SidecarLine)> {
    let m = read_manifest(dir).unwrap();
    let mut out = Vec::new();
    for e in &m.shards {
        let c = ShardFile::open(&dir.join(&e.file)).unwrap().columns().unwrap();
        let lines = read_sidecar(&dir.join(&e.sidecar)).unwrap();
        assert_eq!(c.len(), lines.len());
        for (i, l) in lines.into_iter().enumerate() {
            out.push((c.sample(i), l));
        }
    }
    out
}

/// The generator seed of a `procedural:CATEGORY:SEED` mesh reference.
pub fn procedural_seed(mesh: &str) -> u64 {
    mesh.rsplit(':').next().unwrap().parse().unwrap()
}

pub fn v3(a: [f32; 3]) -> Vector3<f64> {
    Vector3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]))
}

pub use sarnet_renderer::mesh::closest_on_triangle;

/// Triangles binned in a uniform grid for nearest-surface queries.
pub struct SurfaceIndex {
    tris: Vec<[Vector3<f64>; 3]>,
    cell: f64,
    grid: HashMap<[i64; 3], Vec<usize>>,
}

impl SurfaceIndex {
    pub fn new(mesh: &TriMesh, cell: f64) -> SurfaceIndex {
        let tris: Vec<[Vector3<f64>; 3]> =
            mesh.indices.iter().map(|t| t.map(|i| v3(mesh.positions[i as usize]))).collect();
        let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for (k, t) in tris.iter().enumerate() {
            let lo: [i64; 3] = std::array::from_fn(|a| {
                (t.iter().map(|p| p[a]).fold(f64::MAX, f64::min) / cell).floor() as i64
            });
            let hi: [i64; 3] = std::array::from_fn(|a| {
                (t.iter().map(|p| p[a]).fold(f64::MIN, f64::max) / cell).floor() as i64
            });
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        grid.entry([x, y, z]).or_default().push(k);
                    }
                }
            }
        }
        SurfaceIndex { tris, cell, grid }
    }

    /// Distance from `p` to the surface (searching shells of cells outward).
    pub fn distance(&self, p: Vector3<f64>) -> f64 {
        let c: [i64; 3] = std::array::from_fn(|a| (p[a] / self.cell).floor() as i64);
        let mut best = f64::MAX;
        for ring in 0..64i64 {
            for x in -ring..=ring {
                for y in -ring..=ring {
                    for z in -ring..=ring {
                        if x.abs().max(y.abs()).max(z.abs()) != ring {
                            continue;
                        }
                        for &k in
                            self.grid.get(&[c[0] + x, c[1] + y, c[2] + z]).into_iter().flatten()
                        {
                            let t = &self.tris[k];
                            best = best.min((closest_on_triangle(p, t[0], t[1], t[2]) - p).norm());
                        }
                    }
                }
            }
            // Every cell not yet visited is at least `ring` cells away.
            if best <= ring as f64 * self.cell {
                return best;
            }
        }
        best
    }
}
