//! The run's time step and step count: the scenario's dt checked against the participants'
//! critical steps (or the automatic one), and the number of steps a duration takes.

use protocol::Role;

use crate::exit::{Exit, RunError};
use crate::scenario::{Length, Scenario};

/// The scenario's dt (refused if above a participant's critical step), or the automatic one.
/// `resumed` is a resumed run's dt, which takes the place of the scenario's; `critical` holds the
/// participants' critical steps (s, by [`Role::index`]; infinite when a participant sets no limit).
pub(crate) fn choose_dt(
    sc: &Scenario,
    resumed: Option<f64>,
    critical: [f64; 2],
) -> Result<f64, RunError> {
    let (limit, who) = if critical[0] <= critical[1] {
        (critical[0], Role::Dem)
    } else {
        (critical[1], Role::Fem)
    };
    if limit.is_nan() || limit <= 0.0 {
        return Err(RunError::new(
            Exit::Protocol,
            format!(
                "{who} participant reported a critical time step of {limit}, which is not positive"
            ),
        ));
    }
    match resumed.or(sc.dt) {
        Some(dt) if dt > limit => Err(RunError::new(
            Exit::BadScenario,
            format!(
                "{}: simulation.dt = {dt:e} s exceeds the {who} participant's critical time step {limit:e} s",
                sc.path.display()
            ),
        )),
        Some(dt) => Ok(dt),
        None if limit.is_finite() => Ok(sc.dt_safety * limit),
        None => Err(RunError::new(
            Exit::BadScenario,
            format!(
                "{}: no participant limits the time step; set simulation.dt",
                sc.path.display()
            ),
        )),
    }
}

/// The number of coupled steps of step `dt` (s): the scenario's count, or ceil(duration / dt),
/// at least 1.
pub(crate) fn step_count(length: Length, dt: f64) -> u64 {
    match length {
        Length::Steps(n) => n,
        Length::Duration(d) => (d / dt).ceil().max(1.0) as u64,
    }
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
        // The smaller step is found with `<=`, so a NaN is the limit only in the FEM's place.
        let e = choose_dt(&sc, None, [1.0, f64::NAN]).unwrap_err();
        assert!(e.message.starts_with("fem participant reported"), "{e}");
        assert_eq!(choose_dt(&sc, None, [f64::NAN, 1.0]).unwrap(), 0.5);
    }

    #[test]
    fn steps_of_a_duration_round_up_and_are_at_least_one() {
        assert_eq!(step_count(Length::Steps(7), 1.0), 7);
        assert_eq!(step_count(Length::Duration(1.0), 0.3), 4);
        assert_eq!(step_count(Length::Duration(1e-9), 1.0), 1);
    }
}
