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
    // A participant's nonsense is named even when the other's step is smaller.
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
