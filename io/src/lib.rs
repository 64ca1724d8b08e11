//! Output formats shared by the solvers and the orchestrator.
//!
//! Everything here writes files so that a run that dies at any moment leaves valid files behind:
//! whole files are written to a temporary sibling and renamed into place ([`write_atomic`]), and
//! append-only series ([`csv::CsvSeries`]) flush after every row. [`csv::CsvTable`] reads such a
//! series back.

pub mod csv;
pub mod pvd;
pub mod vtu;

mod atomic;

pub use atomic::write_atomic;

/// Errors of the writers and of the CSV reader; each names the file it concerns.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("cannot write {path}: {source}")]
    Io {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot read {path}: {source}")]
    Read {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A malformed line of a file being read (`line` counts from 1).
    #[error("{path}:{line}: {message}")]
    Parse {
        path: std::path::PathBuf,
        line: usize,
        message: String,
    },
    #[error("{path}: {message}")]
    Invalid {
        path: std::path::PathBuf,
        message: String,
    },
}

impl Error {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
