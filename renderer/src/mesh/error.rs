//! Errors raised while loading or validating a mesh. Each names the file.

use std::path::PathBuf;

/// A mesh could not be loaded or is unusable. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{path}: file not found")]
    NotFound { path: PathBuf },
    #[error("{path}: cannot read: {message}")]
    Io { path: PathBuf, message: String },
    #[error("{path}: malformed {format}: {message}")]
    Malformed { path: PathBuf, format: &'static str, message: String },
    #[error("{path}: unsupported mesh format (expected .obj, .gltf or .glb)")]
    UnsupportedFormat { path: PathBuf },
    #[error("{path}: mesh has no triangles{detail}")]
    NoTriangles { path: PathBuf, detail: String },
    #[error("{path}: vertex {index} is not finite ({value:?})")]
    NonFiniteVertex { path: PathBuf, index: usize, value: [f32; 3] },
    #[error("{path}: face {face} references vertex {index} but the mesh has {count} vertices")]
    IndexOutOfRange { path: PathBuf, face: usize, index: u32, count: usize },
    #[error(
        "{path}: {triangles} triangles exceed the limit of {limit} (raise it with --max-triangles)"
    )]
    TooManyTriangles { path: PathBuf, triangles: usize, limit: usize },
    #[error("{path}: mesh is degenerate: {message}")]
    Degenerate { path: PathBuf, message: String },
}
