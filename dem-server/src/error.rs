//! Library error type.

use std::path::PathBuf;

/// Errors of the DEM library. Every variant names what was wrong and, where there is one, the file.
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    /// A polyhedron could not be built (fewer than 4 non-coplanar points, unbounded half-spaces, ...).
    #[error("invalid polyhedron: {0}")]
    InvalidShape(String),
    /// A configuration value is out of its valid range.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file had the wrong content.
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    /// A checkpoint blob could not be decoded or has another format version.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// Output writing failed.
    #[error("output: {0}")]
    Output(String),
    /// Sizes of arrays passed by a caller do not match.
    #[error("size mismatch: {0}")]
    Size(String),
}

pub type Result<T> = std::result::Result<T, DemError>;
