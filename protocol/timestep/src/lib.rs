//! The time-step rules, one answer to "which dt, how many steps" for every run: the orchestrator's
//! coupled run, both solvers' standalone runs and the DEM's deposition.
//!
//! - [`choose_dt`]: a requested dt is used as given unless it exceeds the critical step, which
//!   refuses it; without a request, dt = safety × critical.
//! - [`steps_in`]: the number of equal steps that cover a duration.
//!
//! The crate has no dependencies on the coupling so that the physics libraries may use it
//! (ARCHITECTURE.md); `protocol` re-exports it as `protocol::timestep`.

/// Why no time step could be chosen.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DtError {
    /// The critical step is NaN, zero or negative (a solver reported nonsense).
    #[error("a critical time step of {0} s is not positive")]
    CriticalNotPositive(f64),
    /// The requested dt is not a positive finite number.
    #[error("dt = {0} s must be a positive finite number")]
    NotPositive(f64),
    /// The requested dt exceeds the critical step (an explicit scheme would blow up).
    #[error("dt = {dt:e} s exceeds the critical time step {critical:e} s")]
    AboveCritical { dt: f64, critical: f64 },
    /// No dt was requested and nothing limits the step (critical step infinite).
    #[error("nothing limits the time step; give dt")]
    Unlimited,
    /// The safety factor is outside (0, 1].
    #[error("the safety factor {0} must lie in (0, 1]")]
    BadSafety(f64),
}

/// Refuses a safety factor outside (0, 1] (NaN included): the callers' configuration readers name
/// the key, [`choose_dt`] applies the same rule.
pub fn check_safety(safety: f64) -> Result<(), DtError> {
    if safety > 0.0 && safety <= 1.0 {
        Ok(())
    } else {
        Err(DtError::BadSafety(safety))
    }
}

/// The step to use (s): `requested` if given and not above `critical`, else `safety × critical`.
///
/// `critical` is the largest stable step (s), the solver's own safety already applied; it may be
/// `f64::INFINITY` when nothing limits the step (then a dt must be requested). `safety` must lie
/// in (0, 1]: it is applied only to the automatic choice, since a requested dt is the user's own.
pub fn choose_dt(requested: Option<f64>, critical: f64, safety: f64) -> Result<f64, DtError> {
    if critical.is_nan() || critical <= 0.0 {
        return Err(DtError::CriticalNotPositive(critical));
    }
    check_safety(safety)?;
    match requested {
        Some(dt) if !(dt > 0.0 && dt.is_finite()) => Err(DtError::NotPositive(dt)),
        Some(dt) if dt > critical => Err(DtError::AboveCritical { dt, critical }),
        Some(dt) => Ok(dt),
        None if critical.is_finite() => Ok(safety * critical),
        None => Err(DtError::Unlimited),
    }
}

/// Relative tolerance of [`steps_in`]: a duration within this fraction of a whole number of steps
/// counts as that number, so that `0.01 s / 1e-5 s` is 1000 steps although the quotient rounds to
/// 1000.0000000000001.
pub const STEPS_TOLERANCE: f64 = 1e-9;

/// The number of steps of `dt` (s) that cover `duration` (s): ⌈duration / dt⌉ up to
/// [`STEPS_TOLERANCE`], at least 1. Both must be positive and finite (checked by the callers'
/// configuration readers).
pub fn steps_in(duration: f64, dt: f64) -> u64 {
    let r = duration / dt;
    // Snap to the nearest whole number within the tolerance; never subtract it from r, which
    // above 5e8 steps would drop whole steps and leave part of the duration uncovered.
    let k = r.round();
    let n = if (r - k).abs() <= STEPS_TOLERANCE * r.max(1.0) {
        k
    } else {
        r.ceil()
    };
    n.max(1.0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    // The rules are exact comparisons and integer rounding: no tolerance but the stated one.

    #[test]
    fn a_requested_dt_is_used_as_given_up_to_the_critical_step() {
        assert_eq!(choose_dt(Some(1e-5), 2e-5, 0.9), Ok(1e-5));
        assert_eq!(choose_dt(Some(2e-5), 2e-5, 0.9), Ok(2e-5));
        assert_eq!(
            choose_dt(Some(2.1e-5), 2e-5, 0.9),
            Err(DtError::AboveCritical {
                dt: 2.1e-5,
                critical: 2e-5
            })
        );
    }

    #[test]
    fn the_automatic_dt_is_safety_times_critical() {
        assert_eq!(choose_dt(None, 2e-5, 0.9), Ok(0.9 * 2e-5));
        assert_eq!(choose_dt(None, 2e-5, 1.0), Ok(2e-5));
        assert_eq!(choose_dt(None, f64::INFINITY, 0.9), Err(DtError::Unlimited));
        assert_eq!(choose_dt(Some(1e-3), f64::INFINITY, 0.9), Ok(1e-3));
    }

    #[test]
    fn nonsense_is_refused() {
        assert!(matches!(
            choose_dt(None, f64::NAN, 0.9),
            Err(DtError::CriticalNotPositive(_))
        ));
        assert_eq!(
            choose_dt(None, 0.0, 0.9),
            Err(DtError::CriticalNotPositive(0.0))
        );
        assert_eq!(
            choose_dt(Some(0.0), 1.0, 0.9),
            Err(DtError::NotPositive(0.0))
        );
        assert_eq!(
            choose_dt(Some(-1.0), 1.0, 0.9),
            Err(DtError::NotPositive(-1.0))
        );
        assert!(matches!(
            choose_dt(Some(f64::NAN), 1.0, 0.9),
            Err(DtError::NotPositive(_))
        ));
        assert_eq!(choose_dt(None, 1.0, 0.0), Err(DtError::BadSafety(0.0)));
        assert_eq!(choose_dt(None, 1.0, 1.5), Err(DtError::BadSafety(1.5)));
        assert_eq!(check_safety(1.0), Ok(()));
        assert!(matches!(check_safety(f64::NAN), Err(DtError::BadSafety(_))));
    }

    #[test]
    fn steps_cover_the_duration() {
        // 0.01 / 1e-5 = 1000.0000000000001 in floating point: still 1000 steps.
        assert_eq!(steps_in(0.01, 1e-5), 1000);
        assert_eq!(steps_in(0.15, 1e-5), 15000);
        // Anything clearly beyond a whole number of steps needs one more.
        assert_eq!(steps_in(1.5, 1.0), 2);
        assert_eq!(steps_in(1.0 + 1e-6, 1.0), 2);
        // At least one step, however short the duration.
        assert_eq!(steps_in(1e-9, 1.0), 1);
        // A step longer than the duration: one step.
        assert_eq!(steps_in(0.5, 1.0), 1);
        // Huge counts keep every step: the tolerance snaps, it does not subtract (1e-9 of 2e11
        // is 200 steps).
        assert_eq!(steps_in(1e6, 5e-6), 200_000_000_000);
        assert_eq!(steps_in(1e6 + 1e-3, 1e-3), 1_000_000_001);
    }
}
