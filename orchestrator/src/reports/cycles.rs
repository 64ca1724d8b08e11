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
    /// Columns (of `columns`) fitted by v = a + b·log10 N over the cycles N = 1, 2, … (least squares): the
    /// fitted values go to `cycles.csv` as `<column>.fit`, a, b and R² to `summary.txt`.
    #[serde(default)]
    pub fit_log: Vec<String>,
    /// The bed's stiffness from the last complete cycle's force–displacement loop, in `summary.txt`.
    #[serde(default)]
    pub stiffness: Option<StiffnessSpec>,
}

/// `[cycles.stiffness]`: the secant slope of a force column against a displacement column over the last
/// complete load cycle.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessSpec {
    /// Monitor column of the force (N), e.g. `dem.fem_fz`.
    pub force: String,
    /// Monitor column of the displacement (m), e.g. `fem.rail_seat_left_uz`.
    pub displacement: String,
    /// Factor on the force before the slope is taken (e.g. to turn a half model's force into that of one
    /// rail seat). Default 1.
    #[serde(default = "one")]
    pub force_scale: f64,
}

fn one() -> f64 {
    1.0
}

/// A least-squares fit v = a + b·log10 N.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogFit {
    pub a: f64,
    pub b: f64,
    /// Coefficient of determination (1 for a perfect fit; NaN when the values do not vary).
    pub r2: f64,
}

impl LogFit {
    /// The fitted value at cycle `n`.
    pub fn at(&self, n: f64) -> f64 {
        self.a + self.b * n.log10()
    }
}

/// What [`write_cycles`] computed: the rows of `cycles.csv`, one fit per `fit_log` column and the stiffness.
#[derive(Debug, Clone, Default)]
pub struct CycleReport {
    pub rows: Vec<Vec<f64>>,
    pub fits: Vec<Option<LogFit>>,
    /// −ΔF/Δu of the last complete cycle (N/m; positive when the force rises as the displacement falls).
    pub stiffness: Option<f64>,
}

/// Name of the report file in the run folder.
pub const FILE: &str = "cycles.csv";

impl CycleSpec {
    /// Checks the values and the column names against the run's monitor columns.
    pub fn check(&self, available: &[String]) -> Result<(), String> {
        self.check_values()?;
        let stiffness = self
            .stiffness
            .iter()
            .flat_map(|s| [&s.force, &s.displacement]);
        let named = self.columns.iter().map(|c| ("cycles.columns", c));
        for (key, c) in named.chain(stiffness.map(|c| ("cycles.stiffness", c))) {
            if !available.iter().any(|a| a == c) {
                return Err(format!(
                    "{key}: no monitor column '{c}' (available: {})",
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
        if let Some(c) = self.fit_log.iter().find(|c| !self.columns.contains(c)) {
            return Err(format!(
                "cycles.fit_log: '{c}' is not one of cycles.columns ({})",
                self.columns.join(", ")
            ));
        }
        if let Some(s) = &self.stiffness
            && !(s.force_scale.is_finite() && s.force_scale != 0.0)
        {
            return Err(format!(
                "cycles.stiffness.force_scale must be a non-zero number, got {}",
                s.force_scale
            ));
        }
        Ok(())
    }

    /// The columns of `cycles.csv`.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["cycle".to_string(), "time".to_string()];
        h.extend(self.columns.iter().cloned());
        h.extend(self.fit_log.iter().map(|c| format!("{c}.fit")));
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

/// Least-squares fit of v = a + b·log10 N to the points (N, v); `None` for fewer than two distinct N.
pub fn log_fit(n: &[f64], v: &[f64]) -> Option<LogFit> {
    let x: Vec<f64> = n.iter().map(|k| k.log10()).collect();
    let m = x.len() as f64;
    let (mx, mv) = (x.iter().sum::<f64>() / m, v.iter().sum::<f64>() / m);
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let sxv: f64 = x.iter().zip(v).map(|(a, b)| (a - mx) * (b - mv)).sum();
    if x.len() < 2 || sxx.is_nan() || sxx <= 0.0 {
        return None;
    }
    let b = sxv / sxx;
    let a = mv - b * mx;
    let fit = LogFit { a, b, r2: f64::NAN };
    let ss_res: f64 = n.iter().zip(v).map(|(k, y)| (y - fit.at(*k)).powi(2)).sum();
    let ss_tot: f64 = v.iter().map(|y| (y - mv).powi(2)).sum();
    Some(LogFit {
        r2: 1.0 - ss_res / ss_tot,
        ..fit
    })
}

/// Secant stiffness of one load cycle's loop, −ΔF/Δu (N/m): between the mean (u, F) of the samples in the top
/// tenth of the cycle's force range and that of the samples in its bottom tenth. The means, rather than the
/// single extreme samples, keep a DEM force's step-to-step noise out of the slope; the secant, rather than a
/// regression through the loop, is the track engineer's definition and is not biased by the loop's width.
/// `None` when the force does not vary or the displacement at both ends is the same.
pub fn loop_stiffness(u: &[f64], f: &[f64]) -> Option<f64> {
    let (lo, hi) = f
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if hi.is_nan() || lo.is_nan() || hi <= lo {
        return None;
    }
    let mean_where = |keep: &dyn Fn(f64) -> bool| {
        let (mut su, mut sf, mut k) = (0.0, 0.0, 0.0);
        for (a, b) in u.iter().zip(f) {
            if keep(*b) {
                su += a;
                sf += b;
                k += 1.0;
            }
        }
        (su / k, sf / k)
    };
    let band = 0.1 * (hi - lo);
    let (u_hi, f_hi) = mean_where(&|x| x >= hi - band);
    let (u_lo, f_lo) = mean_where(&|x| x <= lo + band);
    let k = -(f_hi - f_lo) / (u_hi - u_lo);
    k.is_finite().then_some(k)
}

/// Writes `cycles.csv` into `dir` from the run's monitors CSV; returns the report.
pub fn write_cycles(monitors: &Path, spec: &CycleSpec, dir: &Path) -> Result<CycleReport, String> {
    let table = super::plots::Columns::read(monitors)?;
    let col = |name: &str| table.get(name);
    let time = col("time")?;
    let chosen = spec
        .columns
        .iter()
        .map(|c| col(c))
        .collect::<Result<Vec<_>, _>>()?;
    let mut rows = cycle_rows(spec, time, &chosen);
    let n: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let fits: Vec<Option<LogFit>> = spec
        .fit_log
        .iter()
        .map(|c| {
            // fit_log ⊂ columns (checked), and the columns follow `cycle` and `time` in a row.
            let j = 2 + spec.columns.iter().position(|k| k == c).unwrap_or(0);
            let v: Vec<f64> = rows.iter().map(|r| r[j]).collect();
            log_fit(&n, &v)
        })
        .collect();
    for r in &mut rows {
        let k = r[0];
        r.extend(fits.iter().map(|f| f.map_or(f64::NAN, |f| f.at(k))));
    }
    let stiffness = match (&spec.stiffness, rows.last()) {
        (Some(s), Some(last)) => {
            let k = last[0];
            let (t0, t1) = (
                spec.t_start + (k - 1.0) * spec.period,
                spec.t_start + k * spec.period,
            );
            let (f, u) = (col(&s.force)?, col(&s.displacement)?);
            let in_cycle: Vec<usize> = (0..time.len())
                .filter(|&i| time[i] > t0 && time[i] <= t1)
                .collect();
            let u: Vec<f64> = in_cycle.iter().map(|&i| u[i]).collect();
            let f: Vec<f64> = in_cycle.iter().map(|&i| f[i] * s.force_scale).collect();
            loop_stiffness(&u, &f)
        }
        _ => None,
    };
    let path = dir.join(FILE);
    let head = spec.header();
    let head: Vec<&str> = head.iter().map(String::as_str).collect();
    let mut csv = CsvSeries::create(&path, &head).map_err(|e| e.to_string())?;
    for r in &rows {
        csv.row(r).map_err(|e| e.to_string())?;
    }
    Ok(CycleReport {
        rows,
        fits,
        stiffness,
    })
}

/// Summary lines of a cycle report: cycles completed, the last cycle's values, the log fits and the stiffness.
pub fn summary_lines(spec: &CycleSpec, report: &CycleReport) -> Vec<String> {
    let rows = &report.rows;
    let mut lines = vec![format!("cycles_completed = {}", rows.len())];
    if let Some(last) = rows.last() {
        for (c, v) in spec.columns.iter().zip(&last[2..]) {
            lines.push(format!("final.\"{c}\" = {v:e}"));
        }
    }
    for (c, f) in spec.fit_log.iter().zip(&report.fits) {
        match f {
            Some(f) => lines.push(format!(
                "log_fit.\"{c}\" = {{ a = {:e}, b = {:e}, r2 = {:.4} }}   # v = a + b log10 N",
                f.a, f.b, f.r2
            )),
            None => lines.push(format!(
                "# log_fit.\"{c}\": not computed (fewer than two cycles)"
            )),
        }
    }
    if let Some(s) = &spec.stiffness {
        match report.stiffness {
            Some(k) => lines.push(format!(
                "stiffness_kN_per_mm = {:.3}   # -d({} x {})/d({}), last cycle's secant",
                k * 1e-6,
                s.force,
                s.force_scale,
                s.displacement
            )),
            None => {
                lines.push("# stiffness: not computed (no complete cycle or no load change)".into())
            }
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
            fit_log: Vec::new(),
            stiffness: None,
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

    /// The fit recovers the coefficients of an exact v = a + b log10 N (to round-off), and R² = 1.
    #[test]
    fn log_fit_recovers_a_logarithmic_settlement() {
        let n: Vec<f64> = (1..=8).map(f64::from).collect();
        let v: Vec<f64> = n.iter().map(|k| -2e-3 - 1.5e-3 * k.log10()).collect();
        let f = log_fit(&n, &v).unwrap();
        assert!(
            (f.a + 2e-3).abs() < 1e-15 && (f.b + 1.5e-3).abs() < 1e-15,
            "{f:?}"
        );
        assert!((f.r2 - 1.0).abs() < 1e-12);
        assert!(log_fit(&[1.0], &[0.0]).is_none());
    }

    /// A loop F = k (u0 − u) with a hysteresis of ±h in u (an ellipse traversed once) gives back k: the secant
    /// through the means of the top and bottom tenths of the force range passes through the ellipse's centre
    /// line, so the error is only the sampling's, below 0.5 % with 2000 samples.
    #[test]
    fn loop_stiffness_of_an_elliptic_loop() {
        let (k, u0, h) = (80e6, -3e-3, 0.05e-3);
        let (mut u, mut f) = (Vec::new(), Vec::new());
        for i in 0..2000 {
            let p = 2.0 * std::f64::consts::PI * i as f64 / 2000.0;
            let load = 20e3 + 40e3 * (1.0 - p.cos());
            f.push(load);
            u.push(u0 - load / k + h * p.sin());
        }
        let got = loop_stiffness(&u, &f).unwrap();
        assert!((got / k - 1.0).abs() < 5e-3, "{got}");
        assert!(loop_stiffness(&u, &vec![1.0; u.len()]).is_none());
    }

    /// The stiffness's columns are checked against the monitors and named as its own key.
    #[test]
    fn stiffness_columns_are_checked() {
        let spec: CycleSpec = toml::from_str(
            "period = 0.1\ncount = 2\ncolumns = [\"u\"]\nstiffness = { force = \"f\", displacement = \"w\" }",
        )
        .unwrap();
        let have: Vec<String> = ["time", "u", "f"].map(String::from).to_vec();
        let e = spec.check(&have).unwrap_err();
        assert!(e.contains("cycles.stiffness: no monitor column 'w'"), "{e}");
    }
}
