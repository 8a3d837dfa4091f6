//! The benchmark's seeded scenes: one to three objects on a support plane per scene,
//! procedural or from mesh files, and the heavy meshes written for both renderers.

use super::super::run::CrosscheckError;
use crate::bench::random_rotation;
use crate::bench_meshes::{heavy_mesh, FIXTURE_MESHES, HEAVY_FIXTURES};
use crate::mesh::UpAxis;
use crate::scene::{CameraSpec, Plane, Scene, SceneObject};
use crate::Category;

use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

/// The support plane and object offsets shared by every group's scenes.
pub(super) const PLANE: Plane =
    Plane { point: [0.0, 0.15, 0.8], normal: [0.0, -1.0, -0.2], size: 20.0 };
const OFFSETS: [[f64; 2]; 3] = [[-0.11, -0.02], [0.11, -0.02], [0.0, 0.05]];

/// `n` seeded scenes of one to three objects; object j of scene i is `mesh(i, j)`
/// (mesh name, category, up axis).
fn scenes_of(
    n: usize,
    seed: u64,
    mesh: impl Fn(usize, usize) -> (String, Category, UpAxis),
) -> Vec<Scene> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let count = 1 + i % 3;
            let objects = (0..count)
                .map(|j| {
                    let (mesh, category, up_axis) = mesh(i, j);
                    let rotation = random_rotation(&mut rng, 2.0);
                    let off = if count == 1 { [0.0, 0.0] } else { OFFSETS[j] };
                    SceneObject {
                        mesh,
                        category,
                        nocs_scale: 0.2,
                        rotation,
                        translation: [
                            off[0] + rng.random_range(-0.02..0.02),
                            off[1] + rng.random_range(-0.02..0.02),
                            rng.random_range(0.65..0.8),
                        ],
                        up_axis,
                    }
                })
                .collect();
            Scene {
                camera: CameraSpec::Preset { preset: "real".into() },
                objects,
                plane: Some(PLANE),
            }
        })
        .collect()
}

/// `n` seeded scenes of procedural objects (the `procedural` group).
pub fn bench_scenes(n: usize, seed: u64) -> Vec<Scene> {
    scenes_of(n, seed, |i, j| {
        let category = Category::ALL[(i + j) % 6];
        (format!("procedural:{}:{}", category.name(), (i / 6) as u64), category, UpAxis::Y)
    })
}

/// `n` seeded scenes of the given mesh files (name, category, up axis), each used in turn.
pub fn mesh_scenes(n: usize, seed: u64, meshes: &[(PathBuf, Category, UpAxis)]) -> Vec<Scene> {
    scenes_of(n, seed, |i, j| {
        let (p, c, up) = &meshes[(i + j) % meshes.len()];
        (p.display().to_string(), *c, *up)
    })
}

/// The fixture meshes under `fixtures` as absolute paths with category and up axis.
pub(super) fn fixture_list(fixtures: &Path) -> Vec<(PathBuf, Category, UpAxis)> {
    FIXTURE_MESHES
        .iter()
        .map(|(rel, c, up)| (super::super::prepare::absolute(&fixtures.join(rel)), *c, *up))
        .collect()
}

/// The heavy meshes made from the fixtures, written as OBJ under `dir` (their
/// NOCS frame: up axis y).
pub(super) fn write_heavy(
    fixtures: &Path,
    dir: &Path,
) -> Result<Vec<(PathBuf, Category, UpAxis)>, CrosscheckError> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    for &i in &HEAVY_FIXTURES {
        let (rel, category, up) = FIXTURE_MESHES[i];
        let source = fixtures.join(rel);
        let mesh = heavy_mesh(&source, up).map_err(|e| CrosscheckError::Invalid {
            path: source.clone(),
            message: e.to_string(),
        })?;
        let path =
            super::super::prepare::absolute(&dir.join(format!("heavy_{}.obj", category.name())));
        crate::mesh::write::write_obj(
            &path,
            &mesh,
            &format!("{}, Loop-subdivided by sarnet bench render --vs-blender", source.display()),
        )?;
        out.push((path, category, UpAxis::Y));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_scenes_are_valid_and_cover_all_categories() {
        let scenes = bench_scenes(20, 11);
        assert_eq!(scenes.len(), 20);
        let mut seen = std::collections::HashSet::new();
        for s in &scenes {
            s.validate().unwrap();
            seen.extend(s.objects.iter().map(|o| o.category));
        }
        assert_eq!(seen.len(), 6);
        assert_eq!(bench_scenes(3, 11), bench_scenes(3, 11));
    }

    #[test]
    fn mesh_scenes_use_every_mesh_with_its_up_axis() {
        let list = fixture_list(Path::new("/fixtures"));
        let scenes = mesh_scenes(12, 12, &list);
        let mut seen = std::collections::HashSet::new();
        for s in &scenes {
            s.validate().unwrap();
            assert!((1..=3).contains(&s.objects.len()));
            for o in &s.objects {
                let (_, c, up) = list.iter().find(|m| m.0.display().to_string() == o.mesh).unwrap();
                assert_eq!((o.category, o.up_axis), (*c, *up));
                seen.insert(o.mesh.clone());
            }
        }
        assert_eq!(seen.len(), list.len());
    }
}
