//! The run's monitor series, `monitors.csv`: one row per coupled step with the step, the time at
//! its end and each participant's monitor values, in the columns the participants named in their
//! Ready status.

use std::path::Path;

use cosim_io::csv::CsvSeries;
use protocol::Role;
use protocol::coordinator::Received;

use crate::exit::{Exit, RunError};

/// Name of the series in the run folder.
pub const FILE: &str = "monitors.csv";

/// A participant's monitor columns, `<role>.<name>`, from the comma-separated names of its Ready
/// status.
pub(crate) fn role_columns(role: Role, names: &str) -> Vec<String> {
    names
        .split(',')
        .filter(|s| !s.is_empty())
        .map(|s| format!("{role}.{s}"))
        .collect()
}

/// All columns of the series: `step`, `time`, then the participants' (by [`Role::index`]).
pub(crate) fn columns(per_role: &[Vec<String>; 2]) -> Vec<String> {
    let mut header: Vec<&str> = vec!["step", "time"];
    header.extend(per_role.iter().flatten().map(String::as_str));
    header.iter().map(|h| h.to_string()).collect()
}

/// `monitors.csv`, open for appending rows.
pub(crate) struct MonitorLog {
    csv: CsvSeries,
    /// Number of monitor columns of each participant, by [`Role::index`].
    counts: [usize; 2],
    row: Vec<f64>,
}

impl MonitorLog {
    /// Creates the series in the run folder `out` with `columns`; a run resumed at step `first`
    /// instead keeps the rows of the steps before `first` (dropping those written after the
    /// checkpoint) and appends. `counts` is the number of monitor columns of each participant.
    pub(crate) fn open(
        out: &Path,
        columns: &[String],
        counts: [usize; 2],
        first: u64,
    ) -> Result<MonitorLog, RunError> {
        let header: Vec<&str> = columns.iter().map(String::as_str).collect();
        let path = out.join(FILE);
        let csv = match first {
            0 => CsvSeries::create(&path, &header),
            _ => CsvSeries::resume(&path, &header, 0, |n| n < first as f64),
        }
        .map_err(|e| RunError::new(Exit::Internal, e.to_string()))?;
        Ok(MonitorLog {
            csv,
            counts,
            row: Vec::with_capacity(header.len()),
        })
    }

    /// Appends the row of step `n`: the step, the time at its end, (n + 1)·dt (s), and each
    /// participant's monitors (NaN for a value it named but did not send). `statuses` are the
    /// step's Done statuses in role order.
    pub(crate) fn row(&mut self, n: u64, dt: f64, statuses: &[Received]) -> Result<(), RunError> {
        let row = &mut self.row;
        row.clear();
        row.push(n as f64);
        row.push((n + 1) as f64 * dt);
        for (r, &count) in statuses.iter().zip(&self.counts) {
            let m = r.status.monitors();
            row.extend((0..count).map(|i| m.get(i).copied().unwrap_or(f64::NAN)));
        }
        self.csv
            .row(row)
            .map_err(|e| RunError::new(Exit::Internal, e.to_string()))
    }
}
