//! The run's time step and step count by the shared rules of `protocol::timestep`: the
//! scenario's dt checked against the participants' critical steps (or the automatic one), and the
//! number of steps a duration takes. This module only names who and where for the messages.

use protocol::Role;
use protocol::timestep::{self, DtError};

use crate::exit::{Exit, RunError};
use crate::scenario::{Length, Scenario};

/// The scenario's dt (refused if above a participant's critical step), or the automatic one
/// (`dt_safety` × the smaller critical step). `resumed` is a resumed run's dt, which takes the
/// place of the scenario's; `critical` holds the participants' critical steps (s, by
/// [`Role::index`]; infinite when a participant sets no limit).
pub(crate) fn choose_dt(
    sc: &Scenario,
    resumed: Option<f64>,
    critical: [f64; 2],
) -> Result<f64, RunError> {
    choose_dt_checks(critical)?;
    let (limit, who) = if critical[0] <= critical[1] {
        (critical[0], Role::Dem)
    } else {
        (critical[1], Role::Fem)
    };
    let path = sc.path.display();
    timestep::choose_dt(resumed.or(sc.dt), limit, sc.dt_safety).map_err(|e| match e {
        DtError::AboveCritical { dt, critical } => RunError::new(
            Exit::BadScenario,
            format!(
                "{path}: simulation.dt = {dt:e} s exceeds the {who} participant's critical time step {critical:e} s"
            ),
        ),
        DtError::Unlimited => RunError::new(
            Exit::BadScenario,
            format!("{path}: no participant limits the time step; set simulation.dt"),
        ),
        other => RunError::new(Exit::BadScenario, format!("{path}: simulation.dt: {other}")),
    })
}

/// The coupled step: a window of `length` seconds, in which each participant takes
/// `substeps[role.index()]` equal steps (PROTOCOL.md §4, "Coupling windows").
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Window {
    pub length: f64,
    pub substeps: [u32; 2],
}

impl Window {
    /// Whether either participant sub-cycles.
    pub(crate) fn sub_cycles(&self) -> bool {
        self.substeps != [1, 1]
    }
}

/// The run's coupling window. Without `[coupling]`: one step of [`choose_dt`] for both. With
/// it: the window's length is `coupling.window`, else `simulation.dt`, else `dt_safety` x the
/// larger critical step; each participant takes its `coupling.<role>_substeps` (refused when its
/// sub-step exceeds its critical step), else the fewest equal sub-steps within `dt_safety` x its
/// critical step. A resumed run keeps the window it was checkpointed with (`resumed`).
pub(crate) fn choose_window(
    sc: &Scenario,
    resumed: Option<Window>,
    critical: [f64; 2],
) -> Result<Window, RunError> {
    let Some(spec) = sc.window else {
        let dt = choose_dt(sc, resumed.map(|w| w.length), critical)?;
        return Ok(Window {
            length: dt,
            substeps: resumed.map_or([1, 1], |w| w.substeps),
        });
    };
    // The participants' nonsense first, as choose_dt does.
    choose_dt_checks(critical)?;
    let path = sc.path.display();
    if let Some(w) = resumed {
        return Ok(w);
    }
    let length = match spec.length.or(sc.dt) {
        Some(l) => l,
        None => {
            let larger = critical
                .iter()
                .copied()
                .filter(|c| c.is_finite())
                .fold(f64::NEG_INFINITY, f64::max);
            if larger == f64::NEG_INFINITY {
                return Err(RunError::new(
                    Exit::BadScenario,
                    format!("{path}: no participant limits the time step; set coupling.window"),
                ));
            }
            sc.dt_safety * larger
        }
    };
    let mut substeps = [1; 2];
    for role in Role::ALL {
        let i = role.index();
        let c = critical[i];
        let key = format!("coupling.{role}_substeps");
        substeps[i] = match spec.substeps[i] {
            Some(k) => {
                let h = length / k as f64;
                if h > c {
                    return Err(RunError::new(
                        Exit::BadScenario,
                        format!(
                            "{path}: {key} = {k} gives {role} steps of {h:e} s in a window of {length:e} s, above the {role} participant's critical time step {c:e} s"
                        ),
                    ));
                }
                k
            }
            None if c.is_finite() => {
                let k = timestep::steps_in(length, sc.dt_safety * c);
                u32::try_from(k).map_err(|_| {
                    RunError::new(
                        Exit::BadScenario,
                        format!(
                            "{path}: a window of {length:e} s needs {k} {role} steps of at most {:e} s; choose a shorter coupling.window",
                            sc.dt_safety * c
                        ),
                    )
                })?
            }
            None => 1,
        };
    }
    Ok(Window { length, substeps })
}

/// A participant's nonsense is named even when the other's step is smaller.
fn choose_dt_checks(critical: [f64; 2]) -> Result<(), RunError> {
    for role in Role::ALL {
        let c = critical[role.index()];
        if c.is_nan() || c <= 0.0 {
            return Err(RunError::new(
                Exit::Protocol,
                format!(
                    "{role} participant reported a critical time step of {c}, which is not positive"
                ),
            ));
        }
    }
    Ok(())
}

/// The number of coupled steps of step `dt` (s): the scenario's count, or
/// [`timestep::steps_in`] of its duration.
pub(crate) fn step_count(length: Length, dt: f64) -> u64 {
    match length {
        Length::Steps(n) => n,
        Length::Duration(d) => timestep::steps_in(d, dt),
    }
}

/// More coupled steps than a run on this class of machine can finish: at 8000 steps/s, the
/// fastest coupled rate we measure (drop-on-block, one stone), 1e11 steps take four months.
pub(crate) const MAX_STEPS: u64 = 100_000_000_000;

/// A dt this many times below the largest stable step is warned about (with the step count now,
/// and the projected wall time once the first steps are timed).
pub(crate) const WASTEFUL_DT: f64 = 100.0;

/// Refuses a run of more than [`MAX_STEPS`] steps (naming the key that makes it so long), and
/// warns when dt is [`WASTEFUL_DT`] times below the smaller critical step. Returns whether dt is
/// that small.
pub(crate) fn check_length(
    sc: &Scenario,
    dt: f64,
    steps: u64,
    critical: [f64; 2],
) -> Result<bool, RunError> {
    let path = sc.path.display();
    if steps > MAX_STEPS {
        let key = match sc.length {
            Length::Steps(n) => format!("simulation.steps = {n}"),
            Length::Duration(d) => {
                format!("simulation.duration = {d:e} s at dt = {dt:e} s is {steps:e} steps")
            }
        };
        return Err(RunError::new(
            Exit::BadScenario,
            format!(
                "{path}: {key}: more than {MAX_STEPS:e}, which would take over {:.0} days even at 8000 steps/s, the fastest coupled rate measured; choose a shorter run",
                MAX_STEPS as f64 / 8000.0 / 86400.0
            ),
        ));
    }
    let (limit, who) = if critical[0] <= critical[1] {
        (critical[0], Role::Dem)
    } else {
        (critical[1], Role::Fem)
    };
    let wasteful = limit.is_finite() && dt * WASTEFUL_DT < limit;
    if wasteful {
        // With a duration, the automatic dt would need fewer steps; with a step count, the run
        // only covers less time.
        let instead = match sc.length {
            Length::Duration(d) => format!(
                ", where the automatic dt would take {}",
                timestep::steps_in(d, sc.dt_safety * limit)
            ),
            Length::Steps(_) => String::new(),
        };
        tracing::warn!(
            "{path}: simulation.dt = {dt:e} s is 1/{:.0} of the largest stable step ({limit:e} s, {who} participant): {steps} steps{instead}; the projected wall time follows after the first seconds",
            limit / dt
        );
    }
    Ok(wasteful)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    fn scenario(sim: &str) -> Scenario {
        let text = format!("[simulation]\n{sim}\n[dem]\n[fem]\n");
        Scenario::parse(Path::new("/x/s.toml"), text).unwrap()
    }

    #[test]
    fn given_dt_is_kept_below_the_critical_step_and_refused_above() {
        let sc = scenario("steps = 10\ndt = 1e-3");
        assert_eq!(choose_dt(&sc, None, [2e-3, f64::INFINITY]).unwrap(), 1e-3);
        let e = choose_dt(&sc, None, [f64::INFINITY, 5e-4]).unwrap_err();
        assert_eq!(e.exit, Exit::BadScenario);
        assert_eq!(
            e.message,
            "/x/s.toml: simulation.dt = 1e-3 s exceeds the fem participant's critical time step 5e-4 s"
        );
        // A resumed run keeps its own dt, also against the scenario's.
        assert_eq!(choose_dt(&sc, Some(4e-4), [5e-4, 1.0]).unwrap(), 4e-4);
    }

    #[test]
    fn automatic_dt_is_the_safety_factor_times_the_smaller_critical_step() {
        let sc = scenario("steps = 10\ndt_safety = 0.5");
        assert_eq!(choose_dt(&sc, None, [3e-3, 2e-3]).unwrap(), 0.5 * 2e-3);
        let e = choose_dt(&sc, None, [f64::INFINITY; 2]).unwrap_err();
        assert_eq!(e.exit, Exit::BadScenario);
        assert!(
            e.message.contains("no participant limits the time step"),
            "{e}"
        );
        for bad in [0.0, -1.0] {
            let e = choose_dt(&sc, None, [bad, 1.0]).unwrap_err();
            assert_eq!(e.exit, Exit::Protocol);
            assert!(e.message.starts_with("dem participant reported"), "{e}");
        }
        // A NaN is refused in either place, naming the participant.
        let e = choose_dt(&sc, None, [1.0, f64::NAN]).unwrap_err();
        assert!(e.message.starts_with("fem participant reported"), "{e}");
        let e = choose_dt(&sc, None, [f64::NAN, 1.0]).unwrap_err();
        assert!(e.message.starts_with("dem participant reported"), "{e}");
    }

    fn windowed(sim: &str, coupling: &str) -> Scenario {
        let text = format!("[simulation]\n{sim}\n[dem]\n[fem]\n[coupling]\n{coupling}\n");
        Scenario::parse(Path::new("/x/s.toml"), text).unwrap()
    }

    #[test]
    fn automatic_window_is_the_larger_step_and_the_other_side_sub_cycles() {
        // DEM 2e-5 s, FEM 5.2e-6 s at safety 0.9: window 1.8e-5 s, the FEM takes
        // ceil(1.8e-5 / 4.68e-6) = 4 steps, the DEM one.
        let sc = windowed("steps = 10", "window = \"auto\"");
        let w = choose_window(&sc, None, [2e-5, 5.2e-6]).unwrap();
        assert_eq!(w.length, 0.9 * 2e-5);
        assert_eq!(w.substeps, [1, 4]);
        assert!(w.sub_cycles());
        // Without [coupling]: the plain dt, one step each.
        let plain = choose_window(&scenario("steps = 10"), None, [2e-5, 5.2e-6]).unwrap();
        assert_eq!(plain.length, 0.9 * 5.2e-6);
        assert!(!plain.sub_cycles());
        // A resumed run keeps its window and counts whatever the scenario says.
        let kept = Window {
            length: 1e-5,
            substeps: [2, 3],
        };
        assert_eq!(
            choose_window(&sc, Some(kept), [2e-5, 5.2e-6]).unwrap(),
            kept
        );
    }

    #[test]
    fn given_substeps_are_kept_below_the_critical_step_and_refused_above() {
        let sc = windowed(
            "steps = 10",
            "window = 2e-5\ndem_substeps = 2\nfem_substeps = 3",
        );
        let w = choose_window(&sc, None, [1e-5, 1e-5]).unwrap();
        assert_eq!((w.length, w.substeps), (2e-5, [2, 3]));
        let e = choose_window(&sc, None, [1e-5, 6e-6]).unwrap_err();
        assert_eq!(e.exit, Exit::BadScenario);
        assert!(
            e.message
                .starts_with("/x/s.toml: coupling.fem_substeps = 3 gives fem steps of"),
            "{e}"
        );
        let e = choose_window(&sc, None, [f64::NAN, 1.0]).unwrap_err();
        assert!(e.message.starts_with("dem participant reported"), "{e}");
    }

    #[test]
    fn endless_runs_are_refused_and_tiny_steps_are_flagged() {
        let sc = scenario("duration = 1e6");
        let e =
            check_length(&sc, 5e-6, step_count(sc.length, 5e-6), [5e-6 / 0.9, 1.0]).unwrap_err();
        assert_eq!(e.exit, Exit::BadScenario);
        assert!(
            e.message
                .starts_with("/x/s.toml: simulation.duration = 1e6 s at dt = 5e-6 s is 2e11 steps"),
            "{e}"
        );
        let sc = scenario("duration = 0.1\ndt = 1e-9");
        assert!(check_length(&sc, 1e-9, 100_000_000, [5e-6, 1e-3]).unwrap());
        assert!(!check_length(&sc, 1e-7, 1_000_000, [5e-6, 1e-3]).unwrap());
    }

    #[test]
    fn steps_of_a_duration_round_up_and_are_at_least_one() {
        assert_eq!(step_count(Length::Steps(7), 1.0), 7);
        assert_eq!(step_count(Length::Duration(1.0), 0.3), 4);
        assert_eq!(step_count(Length::Duration(1e-9), 1.0), 1);
        // A duration that is a whole number of steps up to round-off is that number.
        assert_eq!(step_count(Length::Duration(0.01), 1e-5), 1000);
    }
}
