//! Append-only CSV time series ([`CsvSeries`]) and their reading back ([`CsvTable`]).

use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::Error;

/// A CSV file with a header line and one row of numbers per call. Every row goes to the file in
/// one write, so a run that dies leaves a valid prefix of complete rows; a row that cannot be
/// written whole (a full disk) is cut off again, so the file still ends with a complete row.
pub struct CsvSeries {
    path: PathBuf,
    columns: usize,
    out: File,
    /// Bytes of complete lines in the file.
    len: u64,
}

impl CsvSeries {
    /// Creates (truncates) `path` and writes the header.
    pub fn create(path: &Path, header: &[&str]) -> Result<Self, Error> {
        let file = File::create(path).map_err(|e| Error::io(path, e))?;
        let mut s = CsvSeries {
            path: path.to_path_buf(),
            columns: header.len(),
            out: file,
            len: 0,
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
            out: file,
            len: text.len() as u64,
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
        let mut bytes = Vec::with_capacity(line.len() + 1);
        bytes.extend_from_slice(line.as_bytes());
        bytes.push(b'\n');
        match self.out.write_all(&bytes) {
            Ok(()) => {
                self.len += bytes.len() as u64;
                Ok(())
            }
            Err(e) => {
                // Whatever part of the line reached the file goes again (truncating frees space,
                // so this works on a full disk too).
                let _ = self.out.set_len(self.len);
                let _ = self.out.seek(SeekFrom::Start(self.len));
                Err(Error::io(&self.path, e))
            }
        }
    }
}

/// A CSV file of numbers read back: the column names of its header line and its rows (the files
/// [`CsvSeries`] writes, e.g. `monitors.csv`, and header-less ones such as the test DEM's
/// `kinematics.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTable {
    /// The file the table was read from, named in errors.
    pub path: PathBuf,
    /// Column names; empty for a file without a header line.
    pub header: Vec<String>,
    /// The rows in file order, all of the same width (the header's, or the first row's).
    pub rows: Vec<Vec<f64>>,
}

impl CsvTable {
    /// Reads a CSV file with a header line. Every row must have as many values as the header has
    /// names, and every value must be a number (`NaN` and `inf` are numbers); otherwise the error
    /// names the file and the line.
    pub fn read(path: &Path) -> Result<Self, Error> {
        Self::parse(&read_text(path)?, path)
    }

    /// Reads a CSV file of numbers without a header line; every row must be as wide as the first.
    pub fn read_rows(path: &Path) -> Result<Self, Error> {
        Self::parse_rows(&read_text(path)?, path)
    }

    /// Parses the text of a CSV file with a header line, as [`CsvTable::read`]; `path` is only
    /// named in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, Error> {
        let mut lines = text.lines();
        let Some(first) = lines.next() else {
            return Err(Error::Parse {
                path: path.to_path_buf(),
                line: 1,
                message: "empty file: no header line".into(),
            });
        };
        let header: Vec<String> = first.split(',').map(String::from).collect();
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            rows.push(parse_row(line, i + 2, &header, header.len(), path)?);
        }
        Ok(CsvTable {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    /// Parses the text of a CSV file without a header line, as [`CsvTable::read_rows`].
    pub fn parse_rows(text: &str, path: &Path) -> Result<Self, Error> {
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let width = rows.first().map_or(line.split(',').count(), Vec::len);
            rows.push(parse_row(line, i + 1, &[], width, path)?);
        }
        Ok(CsvTable {
            path: path.to_path_buf(),
            header: Vec::new(),
            rows,
        })
    }

    /// Reads a CSV file with a header line as a run's own reports read its monitors: a row of
    /// another width than the header is skipped (a run killed mid-write leaves at most one short
    /// last line) and a value that is not a number reads as NaN. Only a file that cannot be read
    /// is an error; an empty file has the one column `""` and no rows.
    pub fn read_lenient(path: &Path) -> Result<Self, Error> {
        let text = read_text(path)?;
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(String::from)
            .collect();
        let rows = lines
            .map(|line| {
                line.split(',')
                    .map(|v| v.parse().unwrap_or(f64::NAN))
                    .collect::<Vec<f64>>()
            })
            .filter(|row| row.len() == header.len())
            .collect();
        Ok(CsvTable {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    /// Index of the column `name`, or an error naming the file and the columns it has.
    pub fn column_index(&self, name: &str) -> Result<usize, Error> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::Invalid {
                path: self.path.clone(),
                message: format!("no column '{name}' (columns: {})", self.header.join(", ")),
            })
    }

    /// The values of column `name`, one per row.
    pub fn column(&self, name: &str) -> Result<Vec<f64>, Error> {
        let k = self.column_index(name)?;
        Ok(self.rows.iter().map(|row| row[k]).collect())
    }
}

fn read_text(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|source| Error::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Line `line` (1-based) of `path` as `width` numbers; `header` names the columns in messages.
fn parse_row(
    text: &str,
    line: usize,
    header: &[String],
    width: usize,
    path: &Path,
) -> Result<Vec<f64>, Error> {
    let error = |message: String| Error::Parse {
        path: path.to_path_buf(),
        line,
        message,
    };
    let fields: Vec<&str> = text.split(',').collect();
    if fields.len() != width {
        let of = if header.is_empty() {
            "the first row"
        } else {
            "the header"
        };
        return Err(error(format!(
            "row has {} values, {of} has {width}",
            fields.len()
        )));
    }
    fields
        .iter()
        .enumerate()
        .map(|(c, v)| {
            v.parse::<f64>().map_err(|_| {
                let column = header
                    .get(c)
                    .map_or(format!("{}", c + 1), |h| format!("'{h}'"));
                error(format!("value '{v}' of column {column} is not a number"))
            })
        })
        .collect()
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

    /// The reader gives back what the writer wrote, bit for bit, and finds columns by name.
    #[test]
    fn table_reads_back_a_series() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.csv");
        let mut s = CsvSeries::create(&p, &["t", "x"]).unwrap();
        s.row(&[0.1, 1.0 / 3.0]).unwrap();
        s.row(&[0.2, f64::NAN]).unwrap();
        drop(s);
        let t = CsvTable::read(&p).unwrap();
        assert_eq!(t.header, ["t", "x"]);
        assert_eq!(t.rows[0], [0.1, 1.0 / 3.0]);
        assert!(t.rows[1][1].is_nan());
        assert_eq!(t.column("t").unwrap(), [0.1, 0.2]);
        let e = t.column("y").unwrap_err().to_string();
        assert!(e.ends_with("s.csv: no column 'y' (columns: t, x)"), "{e}");
    }

    /// A ragged row, a value that is not a number and an empty file are refused, naming the file
    /// and the line; a missing file names the file.
    #[test]
    fn table_errors_name_the_file_and_line() {
        let p = Path::new("run/monitors.csv");
        let e = CsvTable::parse("t,x\n1,2\n3\n", p).unwrap_err().to_string();
        assert_eq!(e, "run/monitors.csv:3: row has 1 values, the header has 2");
        let e = CsvTable::parse("t,x\n1,a\n", p).unwrap_err().to_string();
        assert_eq!(
            e,
            "run/monitors.csv:2: value 'a' of column 'x' is not a number"
        );
        let e = CsvTable::parse("", p).unwrap_err().to_string();
        assert_eq!(e, "run/monitors.csv:1: empty file: no header line");
        let e = CsvTable::parse_rows("1,2,3\n4,5\n", p)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "run/monitors.csv:2: row has 2 values, the first row has 3"
        );
        let e = CsvTable::parse_rows("1,x\n", p).unwrap_err().to_string();
        assert_eq!(
            e,
            "run/monitors.csv:1: value 'x' of column 2 is not a number"
        );
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("none.csv");
        let e = CsvTable::read(&missing).unwrap_err().to_string();
        assert!(
            e.starts_with("cannot read ") && e.contains("none.csv: "),
            "{e}"
        );
    }

    /// Without a header every line is a row; all rows as wide as the first.
    #[test]
    fn rows_without_header() {
        let t = CsvTable::parse_rows("0,0.5,1e-3\n1,1,-2\n", Path::new("k.csv")).unwrap();
        assert!(t.header.is_empty());
        assert_eq!(t.rows, [vec![0.0, 0.5, 1e-3], vec![1.0, 1.0, -2.0]]);
        assert!(
            CsvTable::parse_rows("", Path::new("k.csv"))
                .unwrap()
                .rows
                .is_empty()
        );
    }

    /// The lenient reading skips rows of another width and reads non-numbers as NaN.
    #[test]
    fn lenient_reading_skips_short_rows() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.csv");
        std::fs::write(&p, "t,x\n1,2\n3,oops\n4\n").unwrap();
        let t = CsvTable::read_lenient(&p).unwrap();
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.rows[0], [1.0, 2.0]);
        assert!(t.rows[1][1].is_nan());
        std::fs::write(&p, "").unwrap();
        let t = CsvTable::read_lenient(&p).unwrap();
        assert_eq!((t.header, t.rows.len()), (vec![String::new()], 0));
    }
}
