//! The scenario file: the orchestrator's own tables (`[simulation]`, and the `command` key of
//! `[dem]` / `[fem]`). The rest of `[dem]`, `[fem]` and `[coupling]` belongs to the participants,
//! which read it from the same file (they get its path) and validate it themselves.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

/// A scenario error: file, line and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct ScenarioError {
    pub file: PathBuf,
    pub line: Option<usize>,
    pub message: String,
}

/// The whole file as the orchestrator sees it. Unknown top-level tables are errors.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    simulation: Simulation,
    dem: ParticipantTable,
    fem: ParticipantTable,
    /// `[coupling]`: the coupling window and the participants' sub-steps.
    coupling: Option<Coupling>,
    /// `[[plot]]`: PNG plots of monitor columns written into the run folder.
    #[serde(default)]
    plot: Vec<Spanned<crate::reports::plots::PlotSpec>>,
    /// `[cycles]`: per-cycle report of a cyclically loaded run.
    cycles: Option<Spanned<crate::reports::cycles::CycleSpec>>,
    /// `[push]`: report of a displacement-controlled push.
    push: Option<Spanned<crate::reports::push::PushSpec>>,
}

/// Wall time between the checkpoints a scenario gets without asking (s): five minutes of work
/// at most is lost to a crash, for a checkpoint that costs about a second (see scenarios/README.md).
pub const DEFAULT_CHECKPOINT_PERIOD_S: u64 = 300;

/// Complete checkpoints kept by default: the newest, and one more in case the newest is not what
/// the user wants to resume from.
pub const DEFAULT_CHECKPOINT_KEEP: usize = 2;

/// `[simulation]`: how long, how fine, which scheme, and the run's limits.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Simulation {
    /// Number of coupled steps. Exactly one of `steps` and `duration`.
    steps: Option<Spanned<i64>>,
    /// Simulated duration (s); the step count is ceil(duration / dt).
    duration: Option<Spanned<f64>>,
    /// Fixed time step (s). Default: automatic, `dt_safety` x min(critical steps).
    dt: Option<Spanned<f64>>,
    /// Factor on the smaller participant critical step when dt is automatic. Default 0.9.
    dt_safety: Option<Spanned<f64>>,
    /// "serial" (default) or "parallel".
    scheme: Option<Spanned<String>>,
    /// Longest time one step may take (s) before a participant counts as hung. Default 60.
    step_timeout: Option<Spanned<f64>>,
    /// Longest time participant start-up and setup may take (s). Default 600.
    setup_timeout: Option<Spanned<f64>>,
    /// Steps between output files (0 = only at the end). Default 0.
    output_interval: Option<Spanned<i64>>,
    /// Steps between coupled checkpoints (0 = none). Default 0.
    checkpoint_interval: Option<Spanned<i64>>,
    /// Wall time between coupled checkpoints (s; 0 = none). Default 300.
    checkpoint_period: Option<Spanned<f64>>,
    /// How many complete checkpoints to keep (0 = all). Default 2.
    checkpoint_keep: Option<Spanned<i64>>,
    /// Place the protocol-driving threads on one core and the solvers' workers on the others
    /// (`cosim_util::threads`). Default false.
    pin_threads: Option<bool>,
    /// Grant windows ahead when both participants take them (PROTOCOL.md §4, "Windows granted
    /// ahead"); false grants every window in turn, as protocol version 1 did. Default true.
    grant_ahead: Option<bool>,
    /// "iceoryx2" (default: shared memory, one host) or "zenoh" (across hosts).
    transport: Option<Spanned<String>>,
    /// `[simulation.zenoh]`: endpoints and certificates of a zenoh run.
    zenoh: Option<Spanned<crate::transport::ZenohTable>>,
}

/// `[coupling]`: sub-cycling (PROTOCOL.md §4, "Coupling windows").
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Coupling {
    /// Length of a coupling window (s), or "auto": `dt_safety` x the larger critical step.
    window: Option<Spanned<toml::Value>>,
    /// Sub-steps of the DEM per window (a positive integer), or "auto" (the default): the fewest
    /// whose length is within `dt_safety` x the DEM's critical step.
    dem_substeps: Option<Spanned<toml::Value>>,
    /// The same for the FEM.
    fem_substeps: Option<Spanned<toml::Value>>,
}

/// The coupling window a scenario asks for; `None` fields are automatic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowSpec {
    /// Window length (s); `None`: `dt_safety` x the larger critical step.
    pub length: Option<f64>,
    /// Sub-steps per window by [`protocol::Role::index`]; `None`: the fewest that are stable.
    pub substeps: [Option<u32>; 2],
}

/// `[dem]` / `[fem]`: the orchestrator reads `command`; everything else is the participant's.
#[derive(Debug, Deserialize)]
struct ParticipantTable {
    command: Option<Spanned<Vec<String>>>,
    #[serde(flatten)]
    #[allow(dead_code)]
    rest: toml::Table,
}

/// How the number of steps is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Length {
    Steps(u64),
    Duration(f64),
}

/// The validated orchestrator part of a scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Absolute path of the scenario file.
    pub path: PathBuf,
    /// The file's text, as read (copied into the run folder).
    pub text: String,
    pub length: Length,
    pub dt: Option<f64>,
    pub dt_safety: f64,
    /// `[coupling]`'s window and sub-steps; `None`: one step of dt for both, no sub-cycling.
    pub window: Option<WindowSpec>,
    pub scheme: protocol::Scheme,
    pub step_timeout: f64,
    pub setup_timeout: f64,
    pub output_interval: u64,
    pub checkpoint_interval: u64,
    /// Wall time between checkpoints (`None`: no periodic checkpoints).
    pub checkpoint_period: Option<std::time::Duration>,
    /// Complete checkpoints kept (0: all).
    pub checkpoint_keep: usize,
    /// Place the run's threads (`cosim_util::threads`): protocol threads on one core, workers on
    /// the others.
    pub pin_threads: bool,
    /// Grant windows ahead when both participants announce that they take them.
    pub grant_ahead: bool,
    /// Participant command lines (DEM, FEM); `None` means the built-in server.
    pub commands: [Option<Vec<String>>; 2],
    /// The run's transport, and what the participants' command lines get appended for it.
    pub transport: crate::transport::RunTransport,
    /// The `[[plot]]` tables with the line each starts on.
    pub plots: Vec<(crate::reports::plots::PlotSpec, usize)>,
    /// The `[cycles]` table and its line.
    pub cycles: Option<(crate::reports::cycles::CycleSpec, usize)>,
    /// The `[push]` table and its line.
    pub push: Option<(crate::reports::push::PushSpec, usize)>,
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let abs = std::fs::canonicalize(path).map_err(|e| ScenarioError {
            file: path.to_path_buf(),
            line: None,
            message: format!("cannot read: {e}"),
        })?;
        let text = std::fs::read_to_string(&abs).map_err(|e| ScenarioError {
            file: abs.clone(),
            line: None,
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(&abs, text)
    }

    /// Validates scenario text; `path` is used in messages and for relative command paths.
    pub fn parse(path: &Path, text: String) -> Result<Scenario, ScenarioError> {
        let err = |line: Option<usize>, message: String| ScenarioError {
            file: path.to_path_buf(),
            line,
            message,
        };
        let file: File = toml::from_str(&text).map_err(|e| {
            let line = e.span().map(|s| line_of(&text, s.start));
            // toml's message names what was wrong but not always the key: quote the line.
            let quoted = line
                .and_then(|l| text.lines().nth(l - 1))
                .map(|l| format!(" (in `{}`)", l.trim()))
                .unwrap_or_default();
            err(line, format!("{}{quoted}", e.message().trim()))
        })?;
        let at = |span: std::ops::Range<usize>| Some(line_of(&text, span.start));
        let sim = &file.simulation;

        let positive =
            |v: &Option<Spanned<f64>>, key: &str, default: f64| -> Result<f64, ScenarioError> {
                match v {
                    None => Ok(default),
                    Some(s) if s.get_ref().is_finite() && *s.get_ref() > 0.0 => Ok(*s.get_ref()),
                    Some(s) => Err(err(
                        at(s.span()),
                        format!(
                            "simulation.{key} must be a positive number of seconds, got {}",
                            s.get_ref()
                        ),
                    )),
                }
            };
        let count = |v: &Option<Spanned<i64>>, key: &str| -> Result<u64, ScenarioError> {
            match v {
                None => Ok(0),
                Some(s) if *s.get_ref() >= 0 => Ok(*s.get_ref() as u64),
                Some(s) => Err(err(
                    at(s.span()),
                    format!("simulation.{key} must be >= 0, got {}", s.get_ref()),
                )),
            }
        };

        let length = match (&sim.steps, &sim.duration) {
            (Some(s), None) if *s.get_ref() > 0 => Length::Steps(*s.get_ref() as u64),
            (Some(s), None) => {
                return Err(err(
                    at(s.span()),
                    format!(
                        "simulation.steps must be a positive integer, got {}",
                        s.get_ref()
                    ),
                ));
            }
            (None, Some(_)) => Length::Duration(positive(&sim.duration, "duration", 0.0)?),
            (Some(s), Some(_)) => {
                return Err(err(
                    at(s.span()),
                    "give either simulation.steps or simulation.duration, not both".into(),
                ));
            }
            (None, None) => {
                return Err(err(
                    None,
                    "[simulation] needs `steps` (a count) or `duration` (seconds)".into(),
                ));
            }
        };
        let dt = match &sim.dt {
            None => None,
            Some(_) => Some(positive(&sim.dt, "dt", 0.0)?),
        };
        let dt_safety = positive(&sim.dt_safety, "dt_safety", 0.9)?;
        if let Some(s) = &sim.dt_safety
            && protocol::timestep::check_safety(dt_safety).is_err()
        {
            return Err(err(
                at(s.span()),
                format!("simulation.dt_safety must be in (0, 1], got {dt_safety}"),
            ));
        }
        let scheme = match &sim.scheme {
            None => protocol::Scheme::Serial,
            Some(s) => match s.get_ref().as_str() {
                "serial" => protocol::Scheme::Serial,
                "parallel" => protocol::Scheme::Parallel,
                other => {
                    return Err(err(
                        at(s.span()),
                        format!(
                            "simulation.scheme must be \"serial\" or \"parallel\", got \"{other}\""
                        ),
                    ));
                }
            },
        };
        let command =
            |t: &ParticipantTable, role: &str| -> Result<Option<Vec<String>>, ScenarioError> {
                match &t.command {
                    None => Ok(None),
                    Some(c) if c.get_ref().is_empty() || c.get_ref()[0].is_empty() => Err(err(
                        at(c.span()),
                        format!("{role}.command must name a program as its first element"),
                    )),
                    Some(c) => Ok(Some(c.get_ref().clone())),
                }
            };
        if let Some(c) = &file.cycles {
            c.get_ref()
                .check_values()
                .map_err(|m| err(at(c.span()), m))?;
        }
        if let Some(p) = &file.push {
            p.get_ref()
                .check_values()
                .map_err(|m| err(at(p.span()), m))?;
        }
        let window = match &file.coupling {
            None => None,
            Some(c) => {
                let length = match &c.window {
                    None => None,
                    Some(v) => match v.get_ref() {
                        toml::Value::String(a) if a == "auto" => None,
                        toml::Value::Float(x) if x.is_finite() && *x > 0.0 => Some(*x),
                        other => {
                            return Err(err(
                                at(v.span()),
                                format!(
                                    "coupling.window must be a positive number of seconds or \"auto\", got {other}"
                                ),
                            ));
                        }
                    },
                };
                if let (Some(_), Some(d)) = (length, &sim.dt) {
                    return Err(err(
                        at(d.span()),
                        "give either simulation.dt or coupling.window, not both (the window is the coupled step)".into(),
                    ));
                }
                let substeps = |v: &Option<Spanned<toml::Value>>,
                                key: &str|
                 -> Result<Option<u32>, ScenarioError> {
                    match v {
                        None => Ok(None),
                        Some(v) => match v.get_ref() {
                            toml::Value::String(a) if a == "auto" => Ok(None),
                            toml::Value::Integer(k) if (1..=u32::MAX as i64).contains(k) => {
                                Ok(Some(*k as u32))
                            }
                            other => Err(err(
                                at(v.span()),
                                format!(
                                    "coupling.{key} must be a positive integer or \"auto\", got {other}"
                                ),
                            )),
                        },
                    }
                };
                Some(WindowSpec {
                    length,
                    substeps: [
                        substeps(&c.dem_substeps, "dem_substeps")?,
                        substeps(&c.fem_substeps, "fem_substeps")?,
                    ],
                })
            }
        };
        Ok(Scenario {
            path: path.to_path_buf(),
            length,
            dt,
            dt_safety,
            window,
            scheme,
            step_timeout: positive(&sim.step_timeout, "step_timeout", 60.0)?,
            setup_timeout: positive(&sim.setup_timeout, "setup_timeout", 600.0)?,
            output_interval: count(&sim.output_interval, "output_interval")?,
            checkpoint_interval: count(&sim.checkpoint_interval, "checkpoint_interval")?,
            checkpoint_period: match &sim.checkpoint_period {
                None => Some(std::time::Duration::from_secs(DEFAULT_CHECKPOINT_PERIOD_S)),
                Some(s) => match std::time::Duration::try_from_secs_f64(*s.get_ref()) {
                    Ok(d) if d.is_zero() => None,
                    Ok(d) => Some(d),
                    Err(_) => {
                        return Err(err(
                            at(s.span()),
                            format!(
                                "simulation.checkpoint_period must be a number of seconds >= 0 (0 = none), got {}",
                                s.get_ref()
                            ),
                        ));
                    }
                },
            },
            checkpoint_keep: match &sim.checkpoint_keep {
                None => DEFAULT_CHECKPOINT_KEEP,
                Some(_) => count(&sim.checkpoint_keep, "checkpoint_keep")? as usize,
            },
            pin_threads: sim.pin_threads.unwrap_or(false),
            grant_ahead: sim.grant_ahead.unwrap_or(true),
            commands: [command(&file.dem, "dem")?, command(&file.fem, "fem")?],
            transport: crate::transport::read(
                &sim.transport,
                &sim.zenoh,
                path.parent().unwrap_or(Path::new(".")),
            )
            .map_err(|(span, m)| err(span.and_then(at), m))?,
            plots: file
                .plot
                .iter()
                .map(|p| (p.get_ref().clone(), line_of(&text, p.span().start)))
                .collect(),
            cycles: file
                .cycles
                .as_ref()
                .map(|c| (c.get_ref().clone(), line_of(&text, c.span().start))),
            push: file
                .push
                .as_ref()
                .map(|p| (p.get_ref().clone(), line_of(&text, p.span().start))),
            text,
        })
    }

    /// The folder of the scenario file (relative command paths are resolved against it).
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new("."))
    }
}

/// 1-based line number of byte offset `pos` in `text`.
fn line_of(text: &str, pos: usize) -> usize {
    text[..pos.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(t: &str) -> Result<Scenario, ScenarioError> {
        Scenario::parse(Path::new("/x/s.toml"), t.to_string())
    }

    const OK: &str = "[simulation]\nsteps = 10\n[dem]\n[fem]\ncommand = [\"a\"]\nmesh = \"m\"\n";

    #[test]
    fn minimal_scenario_and_defaults() {
        let s = parse(OK).unwrap();
        assert_eq!(s.length, Length::Steps(10));
        assert_eq!(s.dt, None);
        assert_eq!(s.dt_safety, 0.9);
        assert_eq!(s.scheme, protocol::Scheme::Serial);
        assert_eq!(s.commands[1], Some(vec!["a".to_string()]));
        assert_eq!(s.commands[0], None);
        assert!(!s.pin_threads);
        assert!(s.grant_ahead);
    }

    /// Checks: the boolean keys `pin_threads` and `grant_ahead` are read, and a value of the
    /// wrong type is refused naming its line.
    #[test]
    fn boolean_keys() {
        for key in ["pin_threads", "grant_ahead"] {
            let flip = if key == "pin_threads" {
                "true"
            } else {
                "false"
            };
            let s = parse(&OK.replace("steps = 10\n", &format!("steps = 10\n{key} = {flip}\n")))
                .unwrap();
            assert_eq!(
                (s.pin_threads, s.grant_ahead),
                (key == "pin_threads", key != "grant_ahead")
            );
            let e = parse(&OK.replace("steps = 10\n", &format!("steps = 10\n{key} = \"yes\"\n")))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("/x/s.toml:3: "), "{e}");
            assert!(e.contains(key), "{e}");
        }
    }

    #[test]
    fn unknown_key_names_key_and_line() {
        let e = parse("[simulation]\nsteps = 10\nstpes = 3\n[dem]\n[fem]\n").unwrap_err();
        let m = e.to_string();
        assert!(m.starts_with("/x/s.toml:3: "), "{m}");
        assert!(m.contains("stpes"), "{m}");
    }

    #[test]
    fn wrong_type_names_line() {
        let e = parse("[simulation]\nsteps = \"ten\"\n[dem]\n[fem]\n").unwrap_err();
        assert_eq!(e.line, Some(2), "{e}");
    }

    #[test]
    fn coupling_windows_are_read_and_bad_values_name_key_and_line() {
        let base = "[simulation]\nsteps = 10\n[dem]\n[fem]\n[coupling]\n";
        let s = parse(&format!("{base}window = 2e-5\nfem_substeps = 4\n")).unwrap();
        assert_eq!(
            s.window,
            Some(WindowSpec {
                length: Some(2e-5),
                substeps: [None, Some(4)]
            })
        );
        let s = parse(&format!("{base}window = \"auto\"\n")).unwrap();
        assert_eq!(s.window.unwrap().length, None);
        assert_eq!(
            parse("[simulation]\nsteps = 10\n[dem]\n[fem]\n")
                .unwrap()
                .window,
            None
        );
        for (bad, key, line) in [
            ("window = -1.0", "coupling.window", 6),
            ("window = \"fast\"", "coupling.window", 6),
            ("dem_substeps = 0", "coupling.dem_substeps", 6),
            ("fem_substeps = 2.5", "coupling.fem_substeps", 6),
        ] {
            let e = parse(&format!("{base}{bad}\n")).unwrap_err();
            assert_eq!(e.line, Some(line), "{bad}: {e}");
            assert!(e.message.contains(key), "{bad}: {e}");
        }
        let e = parse(&format!("{base}windw = 1e-5\n")).unwrap_err();
        assert!(e.message.contains("windw"), "{e}");
    }

    #[test]
    fn bad_values_name_key_and_line() {
        let e = parse("[simulation]\nsteps = 10\ndt = -1.0\n[dem]\n[fem]\n").unwrap_err();
        assert_eq!(e.line, Some(3));
        assert!(e.message.contains("simulation.dt"), "{e}");
        let e = parse("[simulation]\nsteps = 10\nscheme = \"jacobi\"\n[dem]\n[fem]\n").unwrap_err();
        assert!(e.message.contains("scheme"), "{e}");
        let e = parse("[simulation]\nsteps = 10\nduration = 1.0\n[dem]\n[fem]\n").unwrap_err();
        assert!(e.message.contains("not both"), "{e}");
        let e = parse("[simulation]\n[dem]\n[fem]\n").unwrap_err();
        assert!(e.message.contains("steps"), "{e}");
        let e = parse("[simulation]\nsteps = 1\n[dem]\ncommand = []\n[fem]\n").unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
    }

    #[test]
    fn unknown_table_and_missing_table_are_errors() {
        assert!(parse(&format!("{OK}[extra]\n")).is_err());
        assert!(parse("[simulation]\nsteps = 1\n[dem]\n").is_err());
    }
}
