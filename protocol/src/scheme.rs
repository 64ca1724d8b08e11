//! The coupling schemes' rules (PROTOCOL.md §4): which data of which step each side uses, and in
//! which order the orchestrator grants a step. The participant loop ([`crate::participant::driver`]) and the
//! orchestrator's stepping follow these functions; the Python participants mirror them
//! (`plugins/python/cosim_kit/participant.py`).
//!
//! Time levels: the FEM's kinematics tagged k are x_k, v_k at t_k (published at Setup for the
//! first step, then after each FEM step k - 1); the DEM's forces tagged n are those of DEM step n
//! (t_n to t_{n+1}).

use crate::Scheme;

/// The step whose DEM forces the FEM applies in its step `step` (from t_n to t_{n+1}), or `None`
/// when it keeps the load it holds.
///
/// Serial (Gauss–Seidel): the DEM has already taken step n, so its forces of step n. Parallel
/// (Jacobi): both step at once, so the forces of DEM step n - 1; none at the run's first step
/// (`first_step`, 0 or the resumed step), where the restored or initial load is kept.
pub fn fem_forces_step(scheme: Scheme, step: u64, first_step: u64) -> Option<u64> {
    match scheme {
        Scheme::Serial => Some(step),
        Scheme::Parallel if step > first_step => Some(step - 1),
        Scheme::Parallel => None,
    }
}

/// The step whose DEM forces the FEM takes in at Checkpoint{`step`} (after `step` completed
/// steps), or `None`.
///
/// Parallel: the forces its next step applies, those of DEM step `step` - 1, are already published
/// (the DEM's Done for that step came before the Checkpoint), so the FEM takes them in before it
/// writes its state. The checkpoint then holds the load of the step it resumes with, which is
/// what [`fem_forces_step`]'s `None` at a resumed run's first step keeps. Serial: the forces of
/// step `step` do not exist yet, and the held load is not used again.
pub fn fem_forces_at_checkpoint(scheme: Scheme, step: u64, first_step: u64) -> Option<u64> {
    match scheme {
        Scheme::Serial => None,
        Scheme::Parallel => fem_forces_step(scheme, step, first_step),
    }
}

/// The time level of the FEM kinematics the DEM uses in its step `step`: x_n, v_n, in both
/// schemes (in the parallel scheme the FEM published them at the end of its step n - 1, before
/// both were granted step n).
pub fn dem_kinematics_step(step: u64) -> u64 {
    step
}

/// Sub-step `i` of the `substeps` equal sub-steps of the window [`time`, `time` + `window`]
/// (PROTOCOL.md §4, "Coupling windows"): its start (s) and length (s). One sub-step is the
/// window itself, exactly.
pub fn substep(time: f64, window: f64, substeps: u32, i: u32) -> (f64, f64) {
    let h = window / substeps as f64;
    (time + i as f64 * h, h)
}

/// Where the DEM places an FEM interface node `elapsed` seconds into a window: it moves on a
/// straight line from the position it received at the window's start, at the velocity it
/// received, `[x + v·elapsed, v]`. At the window's start (`elapsed` = 0) that is the received
/// state, exactly.
pub fn surface_at(received: &[[f64; 3]; 2], elapsed: f64) -> [[f64; 3]; 2] {
    let [x, v] = received;
    [
        [
            x[0] + v[0] * elapsed,
            x[1] + v[1] * elapsed,
            x[2] + v[2] * elapsed,
        ],
        *v,
    ]
}

/// How many windows granted ahead (PROTOCOL.md §4, "Windows granted ahead") may be in flight
/// beyond the last one both participants finished: enough that a participant does not wait for
/// a grant while the orchestrator, woken by a Done, reacts (tens of µs on a virtual machine,
/// while a small window takes a few); few enough that a checkpoint due, or a Ctrl-C, waits for at
/// most this many windows, and that the grants and a Stop fit the control topic's receive buffer
/// (32), the Done statuses the status topic's.
pub const AHEAD: u64 = 16;

/// Every how many windows granted ahead the orchestrator asks to be woken by the Done
/// ([`crate::FLAG_REPORT`]); it grants more while [`AHEAD`] − this many are still in flight, so
/// that the participants never run dry while it reacts.
pub const REPORT_EVERY: u64 = 8;

/// The windows to grant ahead now, of a run of `end` windows, when `done` are finished by both
/// and those before `granted` are granted: up to [`AHEAD`] in flight, and none while more than
/// [`AHEAD`] − [`REPORT_EVERY`] still are (an empty range).
pub fn ahead_grant(done: u64, granted: u64, end: u64) -> std::ops::Range<u64> {
    if granted >= end || granted > done + (AHEAD - REPORT_EVERY) {
        return granted..granted;
    }
    granted..end.min(done + AHEAD)
}

/// Whether the Step of window `n`, in a grant whose last window is `last`, asks for a
/// notification with its Done ([`crate::FLAG_REPORT`]): every [`REPORT_EVERY`]-th window, so
/// that the orchestrator wakes while [`AHEAD`] − [`REPORT_EVERY`] windows are still in flight,
/// and the last one granted, so that it wakes when they have all finished.
pub fn ahead_reports(n: u64, last: u64) -> bool {
    n == last || (n + 1).is_multiple_of(REPORT_EVERY)
}

/// Whether the orchestrator grants a step to the DEM and the FEM one after the other (serial:
/// DEM first, its Done before the FEM's Step), or to both at once (parallel).
pub fn grants_in_turn(scheme: Scheme) -> bool {
    matches!(scheme, Scheme::Serial)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serial_uses_this_steps_forces() {
        assert_eq!(fem_forces_step(Scheme::Serial, 0, 0), Some(0));
        assert_eq!(fem_forces_step(Scheme::Serial, 7, 5), Some(7));
        assert!(grants_in_turn(Scheme::Serial));
    }

    #[test]
    fn parallel_lags_by_one_and_keeps_the_load_at_the_first_step() {
        assert_eq!(fem_forces_step(Scheme::Parallel, 0, 0), None);
        assert_eq!(fem_forces_step(Scheme::Parallel, 1, 0), Some(0));
        // A resumed run at step 5 keeps the restored load at its first step.
        assert_eq!(fem_forces_step(Scheme::Parallel, 5, 5), None);
        assert_eq!(fem_forces_step(Scheme::Parallel, 6, 5), Some(5));
        assert!(!grants_in_turn(Scheme::Parallel));
    }

    #[test]
    fn a_parallel_checkpoint_takes_in_the_next_steps_forces() {
        // After 7 steps the FEM's step 7 will apply the DEM's forces of step 6, already published.
        assert_eq!(fem_forces_at_checkpoint(Scheme::Parallel, 7, 0), Some(6));
        // A checkpoint right at a resumed run's first step: the restored load is already held.
        assert_eq!(fem_forces_at_checkpoint(Scheme::Parallel, 5, 5), None);
        assert_eq!(fem_forces_at_checkpoint(Scheme::Serial, 7, 0), None);
    }

    #[test]
    fn one_substep_is_the_window_and_substeps_tile_it() {
        assert_eq!(substep(0.25, 1e-5, 1, 0), (0.25, 1e-5));
        let (t0, h) = substep(1.0, 4e-5, 4, 0);
        assert_eq!((t0, h), (1.0, 1e-5));
        let (t3, _) = substep(1.0, 4e-5, 4, 3);
        assert!((t3 - 1.00003).abs() < 1e-15);
    }

    #[test]
    fn the_surface_moves_on_a_line_and_starts_where_it_was_received() {
        let k = [[1.0, 2.0, 3.0], [0.5, -1.0, 0.0]];
        assert_eq!(surface_at(&k, 0.0), k);
        assert_eq!(surface_at(&k, 2.0), [[2.0, 0.0, 3.0], [0.5, -1.0, 0.0]]);
    }

    #[test]
    fn windows_granted_ahead_are_topped_up_before_they_run_dry() {
        // A fresh run: the first 16 windows; window 7 and the last granted wake the orchestrator.
        assert_eq!(ahead_grant(0, 0, 1000), 0..16);
        assert!(ahead_reports(7, 15) && ahead_reports(15, 15) && !ahead_reports(8, 15));
        // Woken by window 7's Done: 8 windows in flight, so 8 more; none while 9 are.
        assert_eq!(ahead_grant(8, 16, 1000), 16..24);
        assert_eq!(ahead_grant(7, 16, 1000), 16..16);
        // Never beyond the run's end.
        assert_eq!(ahead_grant(990, 998, 1000), 998..1000);
        assert_eq!(ahead_grant(1000, 1000, 1000), 1000..1000);
    }

    #[test]
    fn the_dem_uses_the_kinematics_of_its_own_step() {
        assert_eq!(dem_kinematics_step(0), 0);
        assert_eq!(dem_kinematics_step(42), 42);
    }
}
