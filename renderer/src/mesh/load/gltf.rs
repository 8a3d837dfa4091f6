//! glTF 2.0 (`.gltf` with external or data-URI buffers, `.glb`) via the
//! gltf crate's document model.
//!
//! `gltf::import` is not used: it fails on a missing texture, and its GLB
//! reader and URI decoding can panic on malformed input (a GLB length field
//! below 12, bad percent-encoding). Buffers are read here, accessors by
//! [`super::accessor`], and images are only checked for existence.
//!
//! This file decodes the triangle primitives; the container, validation and
//! buffers are [`super::gltf_container`]'s, the node hierarchy
//! [`super::gltf_nodes`]'s.

use super::gltf_container::{image_warnings, load_buffers, split_container, validate};
use super::gltf_nodes::{instances, transformed};
use super::gltf_surface::GltfAppearance;
use super::{accessor, finish, malformed, LoadOptions, LoadedMesh};
use crate::mesh::{MeshError, TriMesh};
use ::gltf::accessor::Dimensions;
use ::gltf::json;
use ::gltf::mesh::Mode;
use ::gltf::{Document, Semantic};
use std::collections::HashMap;
use std::path::Path;

pub(super) const FORMAT: &str = "glTF";

/// Loads a glTF or GLB file (`bytes` is the whole file).
pub(super) fn load(path: &Path, bytes: &[u8], opts: &LoadOptions) -> Result<LoadedMesh, MeshError> {
    let bad = |m: String| malformed(path, FORMAT, m);
    let mut warnings = Vec::new();
    let (json_bytes, blob) = split_container(path, bytes)?;
    let root: json::Root = json::deserialize::from_slice(&json_bytes)
        .map_err(|e| bad(format!("invalid JSON: {e}")))?;
    validate(path, &root, &mut warnings)?;
    let doc = Document::from_json_without_validation(root);
    let buffers = load_buffers(path, &doc, blob)?;
    image_warnings(path, &doc, &mut warnings);
    let instances = instances(path, &doc, &mut warnings)?;

    // Count before reading anything large.
    let mut triangles = 0usize;
    for (mesh, _) in &instances {
        for prim in doc.meshes().nth(*mesh).into_iter().flat_map(|m| m.primitives()) {
            triangles = triangles.saturating_add(primitive_triangles(&prim));
        }
    }
    if triangles > opts.max_triangles {
        return Err(MeshError::TooManyTriangles {
            path: path.to_path_buf(),
            triangles,
            limit: opts.max_triangles,
        });
    }

    let max_elements = opts.max_triangles.saturating_mul(3).saturating_add(2);
    let appearance =
        opts.appearance.then(|| GltfAppearance::new(path, &doc, &buffers, &mut warnings));
    let (mut uvs, mut vertex_material) = (Vec::new(), Vec::new());
    let mut decoded: HashMap<usize, Vec<Primitive>> = HashMap::new();
    let mut merged = TriMesh::default();
    let mut parts = 0;
    for (mesh_index, matrix) in &instances {
        if !decoded.contains_key(mesh_index) {
            let mesh = doc
                .meshes()
                .nth(*mesh_index)
                .ok_or_else(|| bad(format!("mesh {mesh_index} does not exist")))?;
            let prims = decode_mesh(
                path,
                &mesh,
                &buffers,
                max_elements,
                merged.num_triangles(),
                appearance.as_ref(),
                &mut warnings,
            )?;
            decoded.insert(*mesh_index, prims);
        }
        for prim in &decoded[mesh_index] {
            merged.append(&transformed(&prim.mesh, matrix));
            uvs.extend_from_slice(&prim.uvs);
            vertex_material.extend(std::iter::repeat_n(prim.material, prim.uvs.len()));
            parts += 1;
        }
    }
    merged.surface = appearance.and_then(|a| a.finish(uvs, vertex_material));
    if merged.num_triangles() == 0 {
        let detail = if doc.meshes().len() == 0 {
            " (the file has no meshes)".to_owned()
        } else {
            " (no triangle primitives in the scene)".to_owned()
        };
        return Err(MeshError::NoTriangles { path: path.to_path_buf(), detail });
    }
    finish(path, FORMAT, merged, warnings, parts, 0, opts)
}

/// Triangles a primitive will produce (0 for points and lines).
fn primitive_triangles(prim: &::gltf::Primitive) -> usize {
    let n = match prim.indices() {
        Some(a) => a.count(),
        None => prim.get(&Semantic::Positions).map_or(0, |a| a.count()),
    };
    match prim.mode() {
        Mode::Triangles => n / 3,
        Mode::TriangleStrip | Mode::TriangleFan => n.saturating_sub(2),
        _ => 0,
    }
}

/// A decoded triangle primitive: its mesh in its own space and, when the
/// appearance is read, its material and per-vertex texture coordinates.
struct Primitive {
    mesh: TriMesh,
    material: u32,
    uvs: Vec<[f32; 2]>,
}

/// Decodes the triangle primitives of one mesh in its own space, checking
/// indices against each primitive's vertex count. `first_face` numbers
/// faces in errors.
fn decode_mesh(
    path: &Path,
    mesh: &::gltf::Mesh,
    buffers: &[Vec<u8>],
    max_elements: usize,
    first_face: usize,
    appearance: Option<&GltfAppearance>,
    warnings: &mut Vec<String>,
) -> Result<Vec<Primitive>, MeshError> {
    let mut out = Vec::new();
    for prim in mesh.primitives() {
        let name = match mesh.name() {
            Some(n) => format!("mesh {} ('{n}') primitive {}", mesh.index(), prim.index()),
            None => format!("mesh {} primitive {}", mesh.index(), prim.index()),
        };
        let mode = prim.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            warnings.push(format!(
                "{}: {name}: {mode:?} skipped (only triangles are used)",
                path.display()
            ));
            continue;
        }
        let Some(pos) = prim.get(&Semantic::Positions) else {
            warnings.push(format!("{}: {name}: no POSITION attribute, skipped", path.display()));
            continue;
        };
        let bad = |what: &str, i: usize, m: String| {
            malformed(path, FORMAT, format!("{name}: {what} accessor {i} {m}"))
        };
        let positions = accessor::read_floats(&pos, buffers, max_elements, Dimensions::Vec3)
            .map_err(|m| bad("POSITION", pos.index(), m))?;
        let indices = match prim.indices() {
            Some(a) => accessor::read_indices(&a, buffers, max_elements)
                .map_err(|m| bad("index", a.index(), m))?,
            None => (0..positions.len() as u32).collect(),
        };
        let faces =
            first_face + out.iter().map(|p: &Primitive| p.mesh.num_triangles()).sum::<usize>();
        if let Some(k) = indices.iter().position(|&i| i as usize >= positions.len()) {
            let face = faces + k / if mode == Mode::Triangles { 3 } else { 1 };
            return Err(MeshError::IndexOutOfRange {
                path: path.to_path_buf(),
                face,
                index: indices[k],
                count: positions.len(),
            });
        }
        if mode == Mode::Triangles && indices.len() % 3 != 0 {
            warnings.push(format!(
                "{}: {name}: {} indices are not a multiple of 3; the last ones are ignored",
                path.display(),
                indices.len()
            ));
        }
        let (material, uvs) = match appearance {
            Some(a) => a
                .primitive(&prim, buffers, positions.len(), max_elements)
                .map_err(|m| malformed(path, FORMAT, format!("{name}: {m}")))?,
            None => (0, Vec::new()),
        };
        out.push(Primitive {
            mesh: TriMesh::new(positions, assemble(mode, &indices)),
            material,
            uvs,
        });
    }
    Ok(out)
}

/// Triangles of a triangle list, strip or fan (glTF 2.0 §3.7.2.1).
fn assemble(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i], idx[i + 1], idx[i + 2]]
                } else {
                    [idx[i], idx[i + 2], idx[i + 1]]
                }
            })
            .collect(),
        Mode::TriangleFan => {
            (0..idx.len().saturating_sub(2)).map(|i| [idx[i + 1], idx[i + 2], idx[0]]).collect()
        }
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_follow_the_spec() {
        assert_eq!(assemble(Mode::TriangleStrip, &[0, 1, 2, 3]), vec![[0, 1, 2], [1, 3, 2]]);
        assert_eq!(assemble(Mode::TriangleFan, &[0, 1, 2, 3]), vec![[1, 2, 0], [2, 3, 0]]);
        assert_eq!(assemble(Mode::Triangles, &[0, 1, 2, 3]), vec![[0, 1, 2]]);
        assert!(assemble(Mode::TriangleFan, &[0, 1]).is_empty());
    }
}
