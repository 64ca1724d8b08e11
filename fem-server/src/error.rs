//! Library error type: every variant names the file, key, line or element that is wrong.

use std::path::PathBuf;

/// Errors of the `fem` library.
#[derive(Debug, thiserror::Error)]
pub enum FemError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A mesh file is malformed (1-based line number).
    #[error("{path}:{line}: {msg}")]
    MeshFormat {
        path: PathBuf,
        line: usize,
        msg: String,
    },
    /// A tetrahedron with non-positive volume.
    #[error(
        "tetrahedron {index} (source element {id}) is {kind}: signed volume {volume:e} m^3 (nodes {nodes:?})"
    )]
    BadElement {
        index: usize,
        id: u64,
        kind: &'static str,
        volume: f64,
        nodes: [u32; 4],
    },
    /// A mesh that is inconsistent (bad node index, empty, ...).
    #[error("mesh: {0}")]
    Mesh(String),
    /// A configuration value that is invalid; the message names the key.
    #[error("{0}")]
    Config(String),
    /// A checkpoint that does not fit this model.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// Non-finite displacement or velocity.
    #[error(
        "the solution is not finite at step {step} (t = {time:e} s), node {node}: diverged or NaN input"
    )]
    Diverged { step: u64, time: f64, node: usize },
    /// Output writing failed.
    #[error("output {path}: {msg}")]
    Output { path: PathBuf, msg: String },
}

/// Result alias of the library.
pub type Result<T> = std::result::Result<T, FemError>;
