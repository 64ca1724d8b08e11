//! Per-cycle report of a cyclically loaded run (the scenario's `[cycles]` table): the chosen monitor columns
//! at the end of every load cycle, written to `cycles.csv` (for settlement against cycle number) and summarised
//! at the end of the run.

use std::path::Path;

use cosim_io::csv::CsvSeries;

/// `[cycles]`: load cycles k = 1..=count end at t_start + k·period (s).
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CycleSpec {
    /// Start of the first cycle (s). Default 0.
    #[serde(default)]
    pub t_start: f64,
    /// Length of one cycle (s).
    pub period: f64,
    /// Number of cycles.
    pub count: u64,
    /// Monitor columns to report (e.g. `fem.rail_seat_left_uz`).
    pub columns: Vec<String>,
    /// Report the mean of each column over the last `average` seconds of every cycle instead of
    /// its last value (smooths a vibration left from the load pulse). Default 0: the last value.
    #[serde(default)]
    pub average: f64,
}

/// Name of the report file in the run folder.
pub const FILE: &str = "cycles.csv";

impl CycleSpec {
    /// Checks the values and the column names against the run's monitor columns.
    pub fn check(&self, available: &[String]) -> Result<(), String> {
        self.check_values()?;
        for c in &self.columns {
            if !available.iter().any(|a| a == c) {
                return Err(format!(
                    "cycles.columns: no monitor column '{c}' (available: {})",
                    available.join(", ")
                ));
            }
        }
        Ok(())
    }

    /// Checks the values that need no run (times, count, a non-empty column list).
    pub fn check_values(&self) -> Result<(), String> {
        if !(self.period > 0.0 && self.period.is_finite()) {
            return Err(format!(
                "cycles.period must be a positive number of seconds, got {}",
                self.period
            ));
        }
        if !(self.t_start >= 0.0 && self.t_start.is_finite()) {
            return Err(format!("cycles.t_start must be >= 0, got {}", self.t_start));
        }
        if !(self.average >= 0.0 && self.average <= self.period) {
            return Err(format!(
                "cycles.average must be in [0, period = {}] s, got {}",
                self.period, self.average
            ));
        }
        if self.count == 0 {
            return Err("cycles.count must be at least 1".into());
        }
        if self.columns.is_empty() {
            return Err("cycles.columns must name at least one monitor column".into());
        }
        Ok(())
    }

    /// The columns of `cycles.csv`.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["cycle".to_string(), "time".to_string()];
        h.extend(self.columns.iter().cloned());
        h
    }
}

/// Rows of `cycles.csv`: for every cycle completed within the series, the cycle number, the time of the last
/// row at or before the cycle's end, and the chosen columns there (or their mean over the rows of the last
/// `average` seconds of the cycle). `time` and `cols` are the monitor series.
pub fn cycle_rows(spec: &CycleSpec, time: &[f64], cols: &[&[f64]]) -> Vec<Vec<f64>> {
    let mut rows = Vec::new();
    let mut i = 0;
    // Row times are sums of dt: allow a round-off of 1e-9 of the period at the cycle boundaries.
    let tol = 1e-9 * spec.period;
    for k in 1..=spec.count {
        let end = spec.t_start + k as f64 * spec.period;
        match time.last() {
            Some(&last) if last >= end - tol => {}
            _ => break,
        }
        while i + 1 < time.len() && time[i + 1] <= end + tol {
            i += 1;
        }
        let mut row = vec![k as f64, time[i]];
        let from = time[..=i].partition_point(|&t| t < time[i] - spec.average - tol);
        let n = (i + 1 - from) as f64;
        row.extend(cols.iter().map(|c| c[from..=i].iter().sum::<f64>() / n));
        rows.push(row);
    }
    rows
}

/// Writes `cycles.csv` into `dir` from the run's monitors CSV; returns its rows.
pub fn write_cycles(
    monitors: &Path,
    spec: &CycleSpec,
    dir: &Path,
) -> Result<Vec<Vec<f64>>, String> {
    let (header, cols) = super::plots::read_csv(monitors)?;
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .map(|i| cols[i].as_slice())
            .ok_or_else(|| format!("{}: no column '{name}'", monitors.display()))
    };
    let time = col("time")?;
    let chosen = spec
        .columns
        .iter()
        .map(|c| col(c))
        .collect::<Result<Vec<_>, _>>()?;
    let rows = cycle_rows(spec, time, &chosen);
    let path = dir.join(FILE);
    let head = spec.header();
    let head: Vec<&str> = head.iter().map(String::as_str).collect();
    let mut csv = CsvSeries::create(&path, &head).map_err(|e| e.to_string())?;
    for r in &rows {
        csv.row(r).map_err(|e| e.to_string())?;
    }
    Ok(rows)
}

/// Summary lines of a cycle report: cycles completed and the last cycle's values.
pub fn summary_lines(spec: &CycleSpec, rows: &[Vec<f64>]) -> Vec<String> {
    let mut lines = vec![format!("cycles_completed = {}", rows.len())];
    if let Some(last) = rows.last() {
        for (c, v) in spec.columns.iter().zip(&last[2..]) {
            lines.push(format!("final.\"{c}\" = {v:e}"));
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cycle ends fall between rows: each cycle takes the last row at or before its end, and a cycle the
    /// series does not reach is not reported.
    #[test]
    fn rows_at_cycle_ends() {
        let spec = CycleSpec {
            t_start: 0.1,
            period: 0.2,
            count: 5,
            columns: vec!["u".into()],
            average: 0.0,
        };
        let time: Vec<f64> = (0..=60).map(|k| k as f64 * 0.01).collect();
        let u: Vec<f64> = time.iter().map(|t| -t).collect();
        let rows = cycle_rows(&spec, &time, &[&u]);
        assert_eq!(rows.len(), 2, "{rows:?}");
        assert_eq!(rows[0][0], 1.0);
        assert!((rows[0][1] - 0.3).abs() < 1e-12 && (rows[1][1] - 0.5).abs() < 1e-12);
        assert!((rows[1][2] + 0.5).abs() < 1e-12);
        // Averaged over the last 0.02 s: rows at 0.28, 0.29, 0.30.
        let avg = CycleSpec {
            average: 0.02,
            ..spec
        };
        let rows = cycle_rows(&avg, &time, &[&u]);
        assert!((rows[0][2] + 0.29).abs() < 1e-12, "{rows:?}");
    }
}
