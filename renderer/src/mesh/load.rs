//! Loading OBJ (tobj) and glTF/GLB (gltf) files into one TriMesh.
//!
//! [`load_mesh`] keeps the file's own units and axes and merges every part
//! (OBJ objects/groups, glTF primitives of every node) into one triangle
//! soup; [`load_normalized`] then brings it into the NOCS canonical frame.
//! Malformed input is reported as a [`MeshError`] naming the file, never a
//! panic; missing materials and textures are only warnings, since depth
//! rendering needs positions alone. With [`LoadOptions::appearance`] the
//! loaders also read texture coordinates, material colours and base-colour
//! textures for the colour image ([`crate::mesh::Surface`]).

mod accessor;
mod gltf;
mod gltf_container;
mod gltf_nodes;
mod gltf_surface;
mod mtl;
mod obj;
mod obj_scan;

use super::simplify::{simplify, Simplify, SimplifyReport};
use super::{normalize_nocs, MeshError, NormalizeInfo, TriMesh, UpAxis};
use std::path::Path;

/// Default limit on the number of triangles of one file.
pub const DEFAULT_MAX_TRIANGLES: usize = 2_000_000;

/// How to load a mesh file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadOptions {
    /// Which axis of the file points up; used by [`load_normalized`] only
    /// ([`load_mesh`] keeps the file's axes).
    pub up_axis: UpAxis,
    /// Files with more triangles than this fail with
    /// [`MeshError::TooManyTriangles`] (checked before the mesh is built).
    pub max_triangles: usize,
    /// Also read what the colour image needs: texture coordinates,
    /// materials and their base-colour textures ([`TriMesh::surface`]).
    /// Off, the files' materials are only checked for missing files.
    pub appearance: bool,
    /// Error-bounded simplification after normalization ([`load_normalized`] only);
    /// None keeps every face.
    pub simplify: Option<Simplify>,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            up_axis: UpAxis::Y,
            max_triangles: DEFAULT_MAX_TRIANGLES,
            appearance: false,
            simplify: None,
        }
    }
}

/// A mesh as stored in its file: file units and axes, all parts merged.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedMesh {
    /// Validated triangles (zero-area faces removed).
    pub mesh: TriMesh,
    /// Non-fatal problems, each naming the file (e.g. a missing .mtl or
    /// texture, skipped line primitives).
    pub warnings: Vec<String>,
    /// Faces dropped because they have zero area (including OBJ faces with
    /// fewer than three vertices).
    pub dropped_degenerate: usize,
    /// Number of merged parts that contributed triangles (OBJ objects and
    /// groups as tobj splits them; glTF primitive instances).
    pub parts: usize,
}

/// A mesh in the NOCS canonical frame: up-axis changed to +Y, tight
/// bounding box centred at the origin, bounding-box diagonal 1.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalizedMesh {
    /// Validated triangles in the canonical frame.
    pub mesh: TriMesh,
    /// The source box (after the up-axis change) and the scale applied.
    pub info: NormalizeInfo,
    /// As in [`LoadedMesh::warnings`].
    pub warnings: Vec<String>,
    /// As in [`LoadedMesh::dropped_degenerate`].
    pub dropped_degenerate: usize,
    /// What simplification did (None: the mesh has every face of the file).
    pub simplified: Option<SimplifyReport>,
}

/// Mesh file formats understood by [`load_mesh`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeshFormat {
    /// Wavefront `.obj`.
    Obj,
    /// `.gltf` (JSON) or `.glb` (binary) glTF 2.0.
    Gltf,
}

impl MeshFormat {
    /// The format of a path by its extension (case-insensitive), or None.
    pub fn from_path(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "obj" => Some(MeshFormat::Obj),
            "gltf" | "glb" => Some(MeshFormat::Gltf),
            _ => None,
        }
    }
}

/// Loads an `.obj`, `.gltf` or `.glb` file (extension case-insensitive) in
/// its own units and axes, merging all parts into one validated mesh.
///
/// Errors name the file: [`MeshError::NotFound`], [`MeshError::Malformed`]
/// (format "OBJ" or "glTF"), [`MeshError::NoTriangles`],
/// [`MeshError::TooManyTriangles`] (detected before building the mesh),
/// [`MeshError::IndexOutOfRange`], [`MeshError::NonFiniteVertex`], …
pub fn load_mesh(path: &Path, opts: &LoadOptions) -> Result<LoadedMesh, MeshError> {
    let format = MeshFormat::from_path(path)
        .ok_or_else(|| MeshError::UnsupportedFormat { path: path.to_path_buf() })?;
    let bytes = read_file(path)?;
    match format {
        MeshFormat::Obj => obj::load(path, &bytes, opts),
        MeshFormat::Gltf => gltf::load(path, &bytes, opts),
    }
}

/// Loads a mesh like [`load_mesh`] and normalizes it into the NOCS canonical
/// frame: `opts.up_axis` is turned into +Y, then the tight bounding box is
/// centred and scaled to diagonal 1. Then, with `opts.simplify`, a mesh over its
/// triangle budget is simplified within its bound; `info` is the original's.
pub fn load_normalized(path: &Path, opts: &LoadOptions) -> Result<NormalizedMesh, MeshError> {
    let LoadedMesh { mut mesh, warnings, dropped_degenerate, .. } = load_mesh(path, opts)?;
    // The appearance splits vertices at texture seams, which the simplifier keeps as
    // borders: a mesh it will simplify is loaded again without its appearance, so its
    // faces, and every depth and mask byte, are the same with colour images on or off.
    let simplified_later = opts.simplify.is_some_and(|s| mesh.num_triangles() > s.above_triangles);
    if mesh.surface.is_some() && simplified_later {
        let mut n = load_normalized(path, &LoadOptions { appearance: false, ..*opts })?;
        n.warnings.push(format!(
            "{}: simplified at load, so its colour image uses no textures or material colours",
            path.display()
        ));
        return Ok(n);
    }
    let info = normalize_nocs(&mut mesh, opts.up_axis).ok_or_else(|| MeshError::Degenerate {
        path: path.to_path_buf(),
        message: "its bounding box has zero or non-finite size, so it cannot be normalized".into(),
    })?;
    let simplified = opts.simplify.and_then(|s| simplify(&mut mesh, &s));
    Ok(NormalizedMesh { mesh, info, warnings, dropped_degenerate, simplified })
}

/// Reads a whole file, mapping a missing file to [`MeshError::NotFound`].
fn read_file(path: &Path) -> Result<Vec<u8>, MeshError> {
    crate::input_file::read_regular(path, crate::input_file::MAX_BINARY_FILE_BYTES).map_err(|e| {
        match e.kind() {
            std::io::ErrorKind::NotFound => MeshError::NotFound { path: path.to_path_buf() },
            _ => MeshError::Io {
                path: path.to_path_buf(),
                message: crate::atomic_file::without_path(path, e).to_string(),
            },
        }
    })
}

/// Shorthand for a [`MeshError::Malformed`].
fn malformed(path: &Path, format: &'static str, message: impl Into<String>) -> MeshError {
    MeshError::Malformed { path: path.to_path_buf(), format, message: message.into() }
}

/// Validates a merged mesh and packs the result (shared by both formats).
fn finish(
    path: &Path,
    format: &'static str,
    mut mesh: TriMesh,
    warnings: Vec<String>,
    parts: usize,
    already_dropped: usize,
    opts: &LoadOptions,
) -> Result<LoadedMesh, MeshError> {
    if mesh.positions.len() > u32::MAX as usize {
        return Err(malformed(
            path,
            format,
            format!("{} vertices do not fit 32-bit indices", mesh.positions.len()),
        ));
    }
    let dropped = mesh.validate(path, opts.max_triangles)?;
    Ok(LoadedMesh { mesh, warnings, dropped_degenerate: dropped + already_dropped, parts })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_from_extension_is_case_insensitive() {
        assert_eq!(MeshFormat::from_path(Path::new("a/B.OBJ")), Some(MeshFormat::Obj));
        assert_eq!(MeshFormat::from_path(Path::new("x.GlB")), Some(MeshFormat::Gltf));
        assert_eq!(MeshFormat::from_path(Path::new("x.gltf")), Some(MeshFormat::Gltf));
        assert_eq!(MeshFormat::from_path(Path::new("x.ply")), None);
        assert_eq!(MeshFormat::from_path(Path::new("obj")), None);
    }

    #[test]
    fn unsupported_and_missing_files_name_the_path() {
        let e = load_mesh(Path::new("/nonexistent/m.ply"), &LoadOptions::default()).unwrap_err();
        assert!(matches!(e, MeshError::UnsupportedFormat { .. }));
        assert!(e.to_string().contains("m.ply"));
        let e = load_mesh(Path::new("/nonexistent/m.obj"), &LoadOptions::default()).unwrap_err();
        assert!(matches!(e, MeshError::NotFound { .. }), "{e}");
        assert!(e.to_string().contains("/nonexistent/m.obj"));
    }
}
