//! ParaView collection files (`.pvd`): a time series of VTK files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::Error;

/// A ParaView collection. The `.pvd` file is rewritten atomically after every [`PvdSeries::add`],
/// so it always lists exactly the data files that exist completely.
pub struct PvdSeries {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

impl PvdSeries {
    /// A new, empty series to be written at `path` (nothing is written until the first `add`).
    pub fn new(path: &Path) -> Self {
        PvdSeries {
            path: path.to_path_buf(),
            entries: Vec::new(),
        }
    }

    /// Number of entries so far.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the series has no entries.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Drops entries with time > `t` (used when a run resumes from an earlier checkpoint).
    pub fn truncate_after(&mut self, t: f64) {
        self.entries.retain(|(time, _)| *time <= t);
    }

    /// Adds a data file at simulated time `time` (s) and rewrites the collection. A relative `file`
    /// is taken relative to the `.pvd`'s folder; an absolute one is made relative to it when possible.
    pub fn add(&mut self, time: f64, file: &Path) -> Result<(), Error> {
        let dir = self.path.parent().unwrap_or(Path::new(""));
        let rel = file.strip_prefix(dir).unwrap_or(file);
        self.entries
            .push((time, rel.to_string_lossy().into_owned()));
        let mut xml = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, f) in &self.entries {
            let _ = writeln!(
                xml,
                "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{}\"/>",
                xml_escape(f)
            );
        }
        xml.push_str("  </Collection>\n</VTKFile>\n");
        crate::write_atomic(&self.path, xml.as_bytes()).map_err(|e| Error::io(&self.path, e))
    }
}

pub(crate) fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_entries_relative_to_collection() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = PvdSeries::new(&dir.path().join("mesh.pvd"));
        s.add(0.0, &dir.path().join("mesh_0.vtu")).unwrap();
        s.add(1e-3, Path::new("mesh_1.vtu")).unwrap();
        let text = std::fs::read_to_string(dir.path().join("mesh.pvd")).unwrap();
        assert!(text.contains("timestep=\"0e0\" group=\"\" part=\"0\" file=\"mesh_0.vtu\""));
        assert!(text.contains("timestep=\"1e-3\" group=\"\" part=\"0\" file=\"mesh_1.vtu\""));
        s.truncate_after(0.0);
        assert_eq!(s.len(), 1);
    }
}
