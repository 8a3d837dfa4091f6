//! Errors of dataset building, merging, checking and previewing. Each
//! names the file (or option) and the problem.

use std::path::{Path, PathBuf};

/// A dataset operation failed.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A bad option or option combination.
    #[error("{0}")]
    Options(String),
    #[error(transparent)]
    Config(#[from] super::config::ConfigError),
    #[error(transparent)]
    Layout(#[from] crate::mesh::layout::LayoutError),
    #[error(transparent)]
    Mesh(#[from] crate::MeshError),
    #[cfg(feature = "gpu")]
    #[error(transparent)]
    Render(#[from] crate::gpu::RenderError),
    /// Reading or writing a file failed.
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    /// A file exists but its content is wrong (bad format, another build).
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    /// The output folder is held by another run, or is not a folder.
    #[error(transparent)]
    Lock(#[from] crate::output_lock::LockError),
    /// A sample of a shard breaks an invariant.
    #[error("{path}: sample {sample}: {message}")]
    Sample { path: PathBuf, sample: usize, message: String },
}

impl DatasetError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, e: impl std::fmt::Display) -> DatasetError {
        DatasetError::Io { path: path.to_path_buf(), message: e.to_string() }
    }

    /// Invalid content of `path`.
    pub fn invalid(path: &Path, message: impl Into<String>) -> DatasetError {
        DatasetError::Invalid { path: path.to_path_buf(), message: message.into() }
    }
}

/// An `std::io::Error` from the atomic writers (which already name the
/// path) as a dataset error about `path`.
pub(crate) fn write_error(path: &Path, e: std::io::Error) -> DatasetError {
    let message = crate::atomic_file::without_path(path, e).to_string();
    DatasetError::Io { path: path.to_path_buf(), message }
}
