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

    /// Continues the series at `path` after a restart from a checkpoint at time `t_max` (s): keeps
    /// the entries of the existing file with time <= `t_max` and rewrites it (later entries were
    /// written after the checkpoint and are superseded). A missing or unreadable file starts empty.
    pub fn resume(path: &Path, t_max: f64) -> Result<Self, Error> {
        let mut s = PvdSeries::new(path);
        if let Ok(text) = std::fs::read_to_string(path) {
            for line in text.lines() {
                let t = attr(line, "timestep").and_then(|v| v.parse::<f64>().ok());
                if let (Some(t), Some(f)) = (t, attr(line, "file"))
                    && t <= t_max
                {
                    s.entries.push((t, xml_unescape(f)));
                }
            }
            s.write()?;
        }
        Ok(s)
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
        self.write()
    }

    /// Rewrites the collection file with the current entries.
    fn write(&self) -> Result<(), Error> {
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

/// The value of attribute `name` in one line of XML, if present.
fn attr<'a>(line: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = line.find(&key)? + key.len();
    let len = line[start..].find('"')?;
    Some(&line[start..start + len])
}

fn xml_unescape(s: &str) -> String {
    s.replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A resumed series keeps the entries up to the checkpoint time (file names with XML
    /// metacharacters included) and drops the later ones.
    #[test]
    fn resume_keeps_entries_up_to_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.pvd");
        let mut s = PvdSeries::new(&path);
        for (k, t) in [0.0, 0.5, 1.0].iter().enumerate() {
            s.add(*t, Path::new(&format!("a&b_{k}.vtu"))).unwrap();
        }
        let r = PvdSeries::resume(&path, 0.5).unwrap();
        assert_eq!(
            r.entries,
            vec![
                (0.0, "a&b_0.vtu".to_string()),
                (0.5, "a&b_1.vtu".to_string())
            ]
        );
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("a&amp;b_1.vtu") && !text.contains("a&amp;b_2.vtu"));
    }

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
