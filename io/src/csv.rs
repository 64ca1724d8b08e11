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
}
