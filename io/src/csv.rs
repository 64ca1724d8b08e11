//! Append-only CSV time series.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::Error;

/// A CSV file with a header line and one row of numbers per call; every row is flushed, so a run
/// that dies leaves a valid prefix of complete rows.
pub struct CsvSeries {
    path: PathBuf,
    columns: usize,
    out: BufWriter<File>,
}

impl CsvSeries {
    /// Creates (truncates) `path` and writes the header.
    pub fn create(path: &Path, header: &[&str]) -> Result<Self, Error> {
        let file = File::create(path).map_err(|e| Error::io(path, e))?;
        let mut s = CsvSeries {
            path: path.to_path_buf(),
            columns: header.len(),
            out: BufWriter::new(file),
        };
        s.write_line(&header.join(","))?;
        Ok(s)
    }

    /// Opens an existing series for appending (after a restart), checking that its header matches.
    pub fn append(path: &Path, header: &[&str]) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let first = text.lines().next().unwrap_or("");
        if first != header.join(",") {
            return Err(Error::Invalid {
                path: path.to_path_buf(),
                message: format!("header is '{first}', expected '{}'", header.join(",")),
            });
        }
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        Ok(CsvSeries {
            path: path.to_path_buf(),
            columns: header.len(),
            out: BufWriter::new(file),
        })
    }

    /// Continues a series after a restart from a checkpoint: keeps the header and the rows whose
    /// value in column `step_column` satisfies `keep` (the rows up to the checkpoint; a row cut
    /// short by a crash is dropped), rewrites the file atomically and opens it for appending.
    /// A missing file is created.
    pub fn resume(
        path: &Path,
        header: &[&str],
        step_column: usize,
        keep: impl Fn(f64) -> bool,
    ) -> Result<Self, Error> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Self::create(path, header);
            }
            Err(e) => return Err(Error::io(path, e)),
        };
        let mut kept = String::with_capacity(text.len());
        for (i, line) in text.lines().enumerate() {
            let fields: Vec<&str> = line.split(',').collect();
            let complete = fields.len() == header.len();
            let step = fields.get(step_column).and_then(|v| v.parse::<f64>().ok());
            if i == 0 || (complete && step.is_some_and(&keep)) {
                kept.push_str(line);
                kept.push('\n');
            }
        }
        crate::write_atomic(path, kept.as_bytes()).map_err(|e| Error::io(path, e))?;
        Self::append(path, header)
    }

    /// Appends one row; `values.len()` must equal the number of header columns.
    /// Numbers are written with Rust's shortest round-trip formatting, so they read back exactly.
    pub fn row(&mut self, values: &[f64]) -> Result<(), Error> {
        if values.len() != self.columns {
            return Err(Error::Invalid {
                path: self.path.clone(),
                message: format!(
                    "row has {} values, header has {}",
                    values.len(),
                    self.columns
                ),
            });
        }
        let mut line = String::with_capacity(values.len() * 12);
        for (i, v) in values.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            line.push_str(&format!("{v:?}"));
        }
        self.write_line(&line)
    }

    fn write_line(&mut self, line: &str) -> Result<(), Error> {
        let path = self.path.clone();
        writeln!(self.out, "{line}")
            .and_then(|_| self.out.flush())
            .map_err(|e| Error::io(&path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_and_length_is_checked() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.csv");
        let mut s = CsvSeries::create(&p, &["t", "x"]).unwrap();
        s.row(&[0.1, 1.0 / 3.0]).unwrap();
        assert!(s.row(&[1.0]).is_err());
        let text = std::fs::read_to_string(&p).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t,x"));
        let vals: Vec<f64> = lines
            .next()
            .unwrap()
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(vals, vec![0.1, 1.0 / 3.0]);
        drop(s);
        let mut a = CsvSeries::append(&p, &["t", "x"]).unwrap();
        a.row(&[2.0, 3.0]).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap().lines().count(), 3);
        assert!(CsvSeries::append(&p, &["t", "y"]).is_err());
    }

    /// Resuming keeps the rows the predicate accepts and drops a row cut short by a crash, then
    /// appends after them.
    #[test]
    fn resume_keeps_rows_up_to_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.csv");
        std::fs::write(&p, "step,x\n1.0,10.0\n2.0,20.0\n3.0,30.0\n4.0\n").unwrap();
        let mut s = CsvSeries::resume(&p, &["step", "x"], 0, |n| n <= 2.0).unwrap();
        s.row(&[3.0, 31.0]).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "step,x\n1.0,10.0\n2.0,20.0\n3.0,31.0\n"
        );
    }
}
