//! Loading the meshes a scene names (each distinct mesh once).

use super::{Scene, SceneError};
use crate::camera::Intrinsics;
use crate::mesh::load::{load_normalized, LoadOptions};
use crate::mesh::simplify::{SimplifyConfig, SimplifyReport};
use crate::mesh::{MeshError, TriMesh, UpAxis};
use crate::{procedural, Category};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A scene object with its mesh resolved.
#[derive(Debug, Clone)]
pub struct LoadedObject {
    /// Index into `LoadedScene::meshes`.
    pub mesh_index: usize,
    /// Extents of the normalized mesh (object axes; diagonal 1).
    pub extents: [f32; 3],
}

/// A scene with its meshes loaded and normalized into the NOCS frame.
#[derive(Debug, Clone)]
pub struct LoadedScene {
    pub scene: Scene,
    pub intrinsics: Intrinsics,
    /// Distinct meshes, normalized.
    pub meshes: Vec<TriMesh>,
    /// Per mesh: closed and outward-wound (procedural, or a file mesh found to be by
    /// [`crate::mesh::is_closed_outward`]), so back faces may be culled.
    pub closed: Vec<bool>,
    /// Per mesh: what simplification did (None: every face of the file, or procedural).
    pub simplified: Vec<Option<SimplifyReport>>,
    pub objects: Vec<LoadedObject>,
    /// Warnings from the loaders (missing materials, dropped faces).
    pub warnings: Vec<String>,
}

/// A `procedural:CATEGORY:SEED` mesh name, parsed.
pub fn parse_procedural(name: &str) -> Option<Result<(Category, u64), String>> {
    let rest = name.strip_prefix("procedural:")?;
    let mut parts = rest.splitn(2, ':');
    let cat = parts.next().unwrap_or_default();
    let seed = parts.next().unwrap_or_default();
    Some(match (cat.parse::<Category>(), seed.parse::<u64>()) {
        (Ok(c), Ok(s)) => Ok((c, s)),
        _ => Err(format!("bad procedural mesh '{name}': expected procedural:CATEGORY:SEED")),
    })
}

impl LoadedScene {
    /// Reads a scene file and loads its meshes. Relative mesh paths are
    /// relative to the scene file.
    pub fn read(path: &Path) -> Result<LoadedScene, SceneError> {
        Self::read_with(path, &SimplifyConfig::default())
    }

    /// [`LoadedScene::read`] with the given simplification of heavy file meshes.
    pub fn read_with(path: &Path, simplify: &SimplifyConfig) -> Result<LoadedScene, SceneError> {
        let scene = Scene::read(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::load_with(scene, base, path, simplify)
    }

    /// Loads the meshes of an already parsed scene; `scene_path` names the
    /// scene in errors. File meshes over the default triangle budget are simplified
    /// within the default bound ([`crate::mesh::simplify`]).
    pub fn load(scene: Scene, base: &Path, scene_path: &Path) -> Result<LoadedScene, SceneError> {
        Self::load_with(scene, base, scene_path, &SimplifyConfig::default())
    }

    /// [`LoadedScene::load`] with the given simplification: the bound holds at the
    /// largest `nocs_scale` a mesh is drawn at in the scene.
    pub fn load_with(
        scene: Scene,
        base: &Path,
        scene_path: &Path,
        simplify: &SimplifyConfig,
    ) -> Result<LoadedScene, SceneError> {
        scene
            .validate()
            .map_err(|message| SceneError::Invalid { path: scene_path.to_path_buf(), message })?;
        let intrinsics = scene
            .camera
            .intrinsics()
            .map_err(|message| SceneError::Invalid { path: scene_path.to_path_buf(), message })?;
        let mut largest: HashMap<(&str, UpAxis), f64> = HashMap::new();
        for o in &scene.objects {
            let s = largest.entry((o.mesh.as_str(), o.up_axis)).or_insert(0.0);
            *s = s.max(o.nocs_scale);
        }
        let mut cache: HashMap<(String, UpAxis), (usize, [f32; 3])> = HashMap::new();
        let mut meshes = Vec::new();
        let mut closed = Vec::new();
        let mut simplified = Vec::new();
        let mut objects = Vec::new();
        let mut warnings = Vec::new();
        for (index, o) in scene.objects.iter().enumerate() {
            let key = (o.mesh.clone(), o.up_axis);
            let (mesh_index, extents) = match cache.get(&key) {
                Some(v) => *v,
                None => {
                    let err = |mesh: MeshError| SceneError::Mesh {
                        path: scene_path.to_path_buf(),
                        index,
                        mesh,
                    };
                    let (mesh, extents, is_closed, report) = match parse_procedural(&o.mesh) {
                        Some(Ok((category, seed))) => {
                            let m = procedural::generate(category, seed).mesh;
                            let e = m.aabb().map(|b| b.extents()).unwrap_or_default();
                            (m, e, true, None)
                        }
                        Some(Err(message)) => {
                            return Err(SceneError::Invalid {
                                path: scene_path.to_path_buf(),
                                message: format!("object {index}: {message}"),
                            })
                        }
                        None => {
                            let p = resolve(base, &o.mesh);
                            // The appearance too: `render` draws the colour image.
                            let scale = largest[&(o.mesh.as_str(), o.up_axis)];
                            let opts = LoadOptions {
                                up_axis: o.up_axis,
                                appearance: true,
                                simplify: simplify.for_scale(scale),
                                ..Default::default()
                            };
                            let n = load_normalized(&p, &opts).map_err(err)?;
                            warnings.extend(n.warnings);
                            if n.dropped_degenerate > 0 {
                                warnings.push(format!(
                                    "{}: dropped {} zero-area faces",
                                    p.display(),
                                    n.dropped_degenerate
                                ));
                            }
                            // Culled only where that changes no pixel (detected).
                            let closed = crate::mesh::is_closed_outward(&n.mesh);
                            (n.mesh, n.info.extents, closed, n.simplified)
                        }
                    };
                    meshes.push(mesh);
                    closed.push(is_closed);
                    simplified.push(report);
                    let v = (meshes.len() - 1, extents);
                    cache.insert(key, v);
                    v
                }
            };
            objects.push(LoadedObject { mesh_index, extents });
        }
        Ok(LoadedScene { scene, intrinsics, meshes, closed, simplified, objects, warnings })
    }
}

fn resolve(base: &Path, mesh: &str) -> PathBuf {
    let p = Path::new(mesh);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

/// Object-to-camera 4x4 (row-major) of a scene object, scale included.
pub fn model_matrix(rotation: &[[f64; 3]; 3], scale: f64, translation: &[f64; 3]) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = rotation[i][j] * scale;
        }
        m[i][3] = translation[i];
    }
    m[3][3] = 1.0;
    m
}

/// The support plane as a square of two triangles, in camera coordinates.
pub fn plane_mesh(point: [f64; 3], normal: [f64; 3], size: f64) -> TriMesh {
    let n = nalgebra::Vector3::from(normal).normalize();
    let helper = if n.x.abs() < 0.9 { nalgebra::Vector3::x() } else { nalgebra::Vector3::y() };
    let a = n.cross(&helper).normalize() * (size / 2.0);
    let b = n.cross(&a);
    let p = nalgebra::Vector3::from(point);
    let corners = [p - a - b, p + a - b, p + a + b, p - a + b];
    TriMesh::new(
        corners.iter().map(|c| [c.x as f32, c.y as f32, c.z as f32]).collect(),
        vec![[0, 1, 2], [0, 2, 3]],
    )
}
