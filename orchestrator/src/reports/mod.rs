//! The reports derived from the run's outputs: the per-cycle report (`cycles.csv`), the summary
//! (`summary.txt`) and the PNG plots. They are written when the run is over, also after a
//! failure (from whatever was computed); their column names are checked before the first step.

pub mod cycles;
pub mod plots;
pub mod push;
pub mod summary;

use std::path::Path;

use crate::exit::{Exit, RunError};
use crate::monitors;
use crate::scenario::Scenario;
use plots::PlotData;

/// Checks the scenario's `[cycles]` and `[[plot]]` tables against the columns they read:
/// `columns` of `monitors.csv`, or those of `cycles.csv` for a plot of the cycles.
pub(crate) fn check_columns(sc: &Scenario, columns: &[String]) -> Result<(), RunError> {
    let bad = |line: usize, m: String| {
        RunError::new(
            Exit::BadScenario,
            format!("{}:{line}: {m}", sc.path.display()),
        )
    };
    if let Some((c, line)) = &sc.cycles {
        c.check(columns).map_err(|m| bad(*line, m))?;
    }
    if let Some((p, line)) = &sc.push {
        p.check(columns).map_err(|m| bad(*line, m))?;
    }
    for (plot, line) in &sc.plots {
        let available = match (plot.data, &sc.cycles) {
            (PlotData::Monitors, _) => columns.to_vec(),
            (PlotData::Cycles, Some((c, _))) => c.header(),
            (PlotData::Cycles, None) => {
                return Err(bad(
                    *line,
                    format!(
                        "plot '{}': data = \"cycles\" needs a [cycles] table",
                        plot.file
                    ),
                ));
            }
        };
        plot.check(&available).map_err(|m| bad(*line, m))?;
    }
    Ok(())
}

/// Writes `cycles.csv` into the run folder `out` if the scenario has a `[cycles]` table, and
/// evaluates its `[push]` table, if the run wrote `monitors.csv`; returns the reports' lines for
/// the summary. A report that cannot be written is a warning, not a failure of the run.
pub(crate) fn write_derived_reports(sc: &Scenario, out: &Path) -> Option<Vec<String>> {
    let csv = out.join(monitors::FILE);
    if !csv.exists() || (sc.cycles.is_none() && sc.push.is_none()) {
        return None;
    }
    let mut lines = Vec::new();
    if let Some((spec, _)) = &sc.cycles {
        match cycles::write_cycles(&csv, spec, out) {
            Ok(report) => lines.extend(cycles::summary_lines(spec, &report)),
            Err(m) => tracing::warn!("cycle report not written: {m}"),
        }
    }
    if let Some((spec, _)) = &sc.push {
        match push::read_curve(&csv, spec) {
            Ok(curve) => lines.extend(push::summary_lines(spec, &curve)),
            Err(m) => tracing::warn!("push report not computed: {m}"),
        }
    }
    Some(lines)
}

/// Draws the scenario's `[[plot]]` tables into the run folder `out`, from `monitors.csv` and
/// `cycles.csv` where those exist. Plots that cannot be drawn are a warning.
pub(crate) fn write_plots(sc: &Scenario, out: &Path) {
    for (data, file) in [
        (PlotData::Monitors, out.join(monitors::FILE)),
        (PlotData::Cycles, out.join(cycles::FILE)),
    ] {
        let specs: Vec<_> = sc
            .plots
            .iter()
            .filter(|(p, _)| p.data == data)
            .map(|(p, _)| p.clone())
            .collect();
        if specs.is_empty() || !file.exists() {
            continue;
        }
        match plots::write_plots(&file, &specs, out) {
            Ok(files) => tracing::info!(count = files.len(), "plots written"),
            Err(m) => tracing::warn!("plots not written: {m}"),
        }
    }
}
