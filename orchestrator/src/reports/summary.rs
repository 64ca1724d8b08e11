//! `summary.txt`: the totals of the step loop and, after a complete run with a `[cycles]` table,
//! the cycle report's lines. Written once, when the run is over.

use std::path::Path;
use std::time::Duration;

use crate::exit::{Exit, RunError};

/// Name of the file in the run folder.
pub const FILE: &str = "summary.txt";

/// What the step loop did, as far as it got before Stop was acknowledged.
#[derive(Debug, Clone, Copy)]
pub struct Totals {
    /// Completed steps (counted from 0, also for a resumed run).
    pub steps: u64,
    /// The step this session's loop began at: 0, or the checkpoint's for a resumed run.
    pub first: u64,
    /// The time step, the coupling window (s).
    pub dt: f64,
    /// Sub-steps of the DEM and the FEM per window (`[1, 1]` without sub-cycling).
    pub substeps: [u32; 2],
    /// Wall-clock time of this session's step loop and stop (a resumed run's: since the resume).
    pub wall: Duration,
    /// Whether a Ctrl-C or SIGTERM ended the steps early.
    pub interrupted: bool,
}

impl Totals {
    /// Simulated time (s): `steps`·dt.
    pub fn simulated(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// Steps per wall-clock second of this session: the steps after `first` over `wall`, so that a
    /// resumed run's rate counts only the steps it ran.
    pub fn steps_per_second(&self) -> f64 {
        self.steps.saturating_sub(self.first) as f64 / self.wall.as_secs_f64().max(1e-9)
    }
}

/// The text of `summary.txt`: the totals, then each of the `report` lines.
pub fn text(t: &Totals, report: &[String]) -> String {
    let mut text = format!(
        "steps = {}\ndt = {:e}\nsimulated_time = {:e}\nwall_time_s = {:.3}\nsteps_per_second = {:.1}\ninterrupted = {}\n",
        t.steps,
        t.dt,
        t.simulated(),
        t.wall.as_secs_f64(),
        t.steps_per_second(),
        t.interrupted,
    );
    if t.first > 0 {
        text.push_str(&format!("resumed_at_step = {}\n", t.first));
    }
    if t.substeps != [1, 1] {
        text.push_str(&format!(
            "dem_substeps = {}\nfem_substeps = {}\n",
            t.substeps[0], t.substeps[1]
        ));
    }
    for l in report {
        text.push_str(l);
        text.push('\n');
    }
    text
}

/// Writes `summary.txt` into the run folder `out`.
pub fn write(out: &Path, t: &Totals, report: &[String]) -> Result<(), RunError> {
    cosim_io::write_atomic(&out.join(FILE), text(t, report).as_bytes())
        .map_err(|e| RunError::new(Exit::Internal, format!("cannot write summary.txt: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn totals_then_report_lines() {
        let t = Totals {
            steps: 40,
            first: 0,
            dt: 1e-3,
            substeps: [1, 1],
            wall: Duration::from_millis(2500),
            interrupted: false,
        };
        let report = [
            "cycles_completed = 2".to_string(),
            "final.\"fem.u\" = -1e-3".into(),
        ];
        assert_eq!(
            text(&t, &report),
            "steps = 40\ndt = 1e-3\nsimulated_time = 4e-2\nwall_time_s = 2.500\nsteps_per_second = 16.0\ninterrupted = false\ncycles_completed = 2\nfinal.\"fem.u\" = -1e-3\n"
        );
        let t0 = t;
        let t = Totals {
            steps: 0,
            wall: Duration::ZERO,
            interrupted: true,
            ..t
        };
        assert_eq!(
            text(&t, &[]),
            "steps = 0\ndt = 1e-3\nsimulated_time = 0e0\nwall_time_s = 0.000\nsteps_per_second = 0.0\ninterrupted = true\n"
        );
        // A run resumed at step 30 that ran its last 10 steps in 2.5 s: 4 steps/s, not 16.
        let t = Totals { first: 30, ..t0 };
        assert_eq!(
            text(&t, &[]),
            "steps = 40\ndt = 1e-3\nsimulated_time = 4e-2\nwall_time_s = 2.500\nsteps_per_second = 4.0\ninterrupted = false\nresumed_at_step = 30\n"
        );
    }
}
