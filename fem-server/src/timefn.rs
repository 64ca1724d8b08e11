//! Scalar time functions that scale loads and prescribed displacements.

use serde::{Deserialize, Serialize};

use crate::error::{FemError, Result};

/// A dimensionless multiplier f(t), t in seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum TimeFunction {
    /// f(t) = value.
    Constant {
        /// Value (-), default 1.
        #[serde(default = "one")]
        value: f64,
    },
    /// 0 before `t_start`, linear to `value` at `t_end`, then held.
    Ramp {
        /// Start of the ramp (s), default 0.
        #[serde(default)]
        t_start: f64,
        /// End of the ramp (s).
        t_end: f64,
        /// Final value (-), default 1.
        #[serde(default = "one")]
        value: f64,
    },
    /// f(t) = offset + amplitude sin(2 pi frequency t + phase).
    Sine {
        /// Amplitude (-), default 1.
        #[serde(default = "one")]
        amplitude: f64,
        /// Frequency (Hz).
        frequency: f64,
        /// Phase (rad), default 0.
        #[serde(default)]
        phase: f64,
        /// Offset (-), default 0.
        #[serde(default)]
        offset: f64,
    },
    /// Train of haversine pulses: within each `period` starting at `t_start`,
    /// f = amplitude sin^2(pi tau / duration) for 0 <= tau < duration, else 0; `count` pulses
    /// (unlimited when absent).
    Haversine {
        /// Peak value (-), default 1.
        #[serde(default = "one")]
        amplitude: f64,
        /// Pulse length (s).
        duration: f64,
        /// Pulse repetition period (s), default = duration.
        period: Option<f64>,
        /// Number of pulses, default unlimited.
        count: Option<u64>,
        /// Start of the first pulse (s), default 0.
        #[serde(default)]
        t_start: f64,
    },
    /// Piecewise linear through (`times[i]`, `values[i]`); held constant outside.
    Table {
        /// Strictly increasing times (s).
        times: Vec<f64>,
        /// Values (-), same length as `times`.
        values: Vec<f64>,
    },
}

fn one() -> f64 {
    1.0
}

impl Default for TimeFunction {
    fn default() -> Self {
        TimeFunction::Constant { value: 1.0 }
    }
}

impl TimeFunction {
    /// Checks parameters; `key` names the function in messages.
    pub fn validate(&self, key: &str) -> Result<()> {
        let bad = |m: String| Err(FemError::Config(format!("{key}: {m}")));
        match self {
            TimeFunction::Constant { .. } => Ok(()),
            TimeFunction::Ramp { t_start, t_end, .. } => {
                if t_end > t_start {
                    Ok(())
                } else {
                    bad(format!(
                        "ramp needs t_end > t_start (got {t_start} .. {t_end})"
                    ))
                }
            }
            TimeFunction::Sine { frequency, .. } => {
                if frequency.is_finite() {
                    Ok(())
                } else {
                    bad("sine frequency must be finite".into())
                }
            }
            TimeFunction::Haversine {
                duration, period, ..
            } => {
                if !(*duration > 0.0) {
                    return bad(format!("haversine duration must be > 0 s, got {duration}"));
                }
                match period {
                    Some(p) if *p < *duration => bad(format!(
                        "haversine period {p} s is shorter than its duration {duration} s"
                    )),
                    _ => Ok(()),
                }
            }
            TimeFunction::Table { times, values } => {
                if times.is_empty() || times.len() != values.len() {
                    return bad(format!(
                        "table needs equally long, non-empty times and values (got {} and {})",
                        times.len(),
                        values.len()
                    ));
                }
                if times.windows(2).any(|w| !(w[1] > w[0])) {
                    return bad("table times must increase strictly".into());
                }
                Ok(())
            }
        }
    }

    /// f(t).
    pub fn eval(&self, t: f64) -> f64 {
        match self {
            TimeFunction::Constant { value } => *value,
            TimeFunction::Ramp {
                t_start,
                t_end,
                value,
            } => value * ((t - t_start) / (t_end - t_start)).clamp(0.0, 1.0),
            TimeFunction::Sine {
                amplitude,
                frequency,
                phase,
                offset,
            } => offset + amplitude * (2.0 * std::f64::consts::PI * frequency * t + phase).sin(),
            TimeFunction::Haversine {
                amplitude,
                duration,
                period,
                count,
                t_start,
            } => {
                let p = period.unwrap_or(*duration);
                let s = t - t_start;
                if s < 0.0 {
                    return 0.0;
                }
                let k = (s / p).floor();
                if count.is_some_and(|c| k >= c as f64) {
                    return 0.0;
                }
                let tau = s - k * p;
                if tau < *duration {
                    amplitude * (std::f64::consts::PI * tau / duration).sin().powi(2)
                } else {
                    0.0
                }
            }
            TimeFunction::Table { times, values } => {
                let n = times.len();
                if t <= times[0] {
                    return values[0];
                }
                if t >= times[n - 1] {
                    return values[n - 1];
                }
                let i = times.partition_point(|&x| x <= t);
                let (t0, t1, v0, v1) = (times[i - 1], times[i], values[i - 1], values[i]);
                v0 + (v1 - v0) * (t - t0) / (t1 - t0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::TimeFunction;

    /// Checks each function at points where the value is known in closed form; tolerance 1e-12
    /// is f64 round-off of the few operations involved.
    #[test]
    fn values_at_known_points() {
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        let ramp = TimeFunction::Ramp {
            t_start: 1.0,
            t_end: 3.0,
            value: 4.0,
        };
        assert!(
            close(ramp.eval(0.0), 0.0) && close(ramp.eval(2.0), 2.0) && close(ramp.eval(9.0), 4.0)
        );
        let sine = TimeFunction::Sine {
            amplitude: 2.0,
            frequency: 0.25,
            phase: 0.0,
            offset: 1.0,
        };
        assert!(close(sine.eval(1.0), 3.0) && close(sine.eval(2.0), 1.0));
        let h = TimeFunction::Haversine {
            amplitude: 5.0,
            duration: 2.0,
            period: Some(3.0),
            count: Some(2),
            t_start: 1.0,
        };
        assert!(close(h.eval(0.5), 0.0));
        assert!(close(h.eval(2.0), 5.0)); // peak of pulse 1
        assert!(close(h.eval(3.5), 0.0)); // gap
        assert!(close(h.eval(5.0), 5.0)); // peak of pulse 2
        assert!(close(h.eval(8.0), 0.0)); // no third pulse
        let t = TimeFunction::Table {
            times: vec![0.0, 1.0, 3.0],
            values: vec![1.0, 3.0, -1.0],
        };
        assert!(
            close(t.eval(-1.0), 1.0)
                && close(t.eval(0.5), 2.0)
                && close(t.eval(2.0), 1.0)
                && close(t.eval(5.0), -1.0)
        );
        assert!(
            TimeFunction::Table {
                times: vec![0.0, 0.0],
                values: vec![1.0, 2.0]
            }
            .validate("k")
            .is_err()
        );
        assert!(
            TimeFunction::Haversine {
                amplitude: 1.0,
                duration: 2.0,
                period: Some(1.0),
                count: None,
                t_start: 0.0
            }
            .validate("k")
            .is_err()
        );
    }
}
