//! The error type of the model, import and training code. Every variant names the file (and,
//! for data, the shard and sample) and says what is wrong.

use std::path::PathBuf;

/// Result alias for the model, import and training code.
pub type Result<T> = std::result::Result<T, Error>;

/// What went wrong, with the file it concerns.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause (in the message, not a `source`: error chains would print it twice).
        cause: std::io::Error,
    },
    /// A file was read but its content is wrong (missing tensor, bad shape, NaN, ...).
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A dataset sample is unusable.
    #[error("{}: sample {sample}: {message}", shard.display())]
    Sample {
        /// The shard file.
        shard: PathBuf,
        /// 0-based sample index inside the shard.
        sample: usize,
        /// What is wrong.
        message: String,
    },
    /// An argument or option is invalid.
    #[error("{0}")]
    Invalid(String),
    /// A dataset folder is unreadable or breaks the format (its own error
    /// names the file, shard and sample).
    #[error(transparent)]
    Dataset(#[from] sarnet_renderer::dataset::DatasetError),
    /// The output folder is held by another run, or is not a folder.
    #[error(transparent)]
    Lock(#[from] sarnet_renderer::output_lock::LockError),
}

impl Error {
    /// A [`Error::Format`] for `path`.
    pub fn format(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::Format { path: path.into(), message: message.into() }
    }

    /// A closure turning an error of an atomic write (which names the path
    /// already) into [`Error::Io`] for `path`.
    pub fn write(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |e| Error::Io { cause: sarnet_renderer::atomic_file::without_path(&path, e), path }
    }

    /// A closure turning an I/O error into [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |cause| Error::Io { path, cause }
    }
}
