//! The standalone run behind `dem-server simulate`: build (and settle) the scene or resume it from a checkpoint,
//! choose the step, step it, write the outputs, checkpoints and the final stones file.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::config::{DemConfig, OutputInterval, RunConfig};
use crate::error::DemError;
use crate::output::OutputWriter;
use crate::scene::{Monitors, Scene};

/// Why a standalone run stopped. The messages name the scenario file or checkpoint concerned.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene of the scenario file (or the checkpoint) `path` could not be built (or restored).
    #[error("{path}: {source}")]
    In {
        path: PathBuf,
        #[source]
        source: DemError,
    },
    /// The checkpoint could not be read.
    #[error("{path}: cannot read checkpoint")]
    ReadCheckpoint {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The scenario file's `[run]` table or scene cannot be run.
    #[error("{path}: {message}")]
    Scenario { path: PathBuf, message: String },
    /// The kinetic energy became infinite or NaN at an output step.
    #[error(
        "step {step}: kinetic energy is not finite (unstable: dt = {dt} s, critical {critical} s)"
    )]
    Unstable { step: u64, dt: f64, critical: f64 },
    /// Writing an output failed.
    #[error(transparent)]
    Dem(#[from] DemError),
    /// Writing a checkpoint failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// The step and the step count of a run, known once the scene is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    /// Stones in the scene.
    pub stones: usize,
    /// Step used (s).
    pub dt: f64,
    /// Critical step of the scene (s, [`Scene::critical_dt`]).
    pub critical_dt: f64,
    /// Steps to take.
    pub steps: u64,
    /// Broad-phase margin (m).
    pub margin: f64,
}

/// What the run reports while it goes, in this order: `Started`, per step `Output` (at the output steps) and
/// `Stepped`, then `Finished`.
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    /// The scene is built and the run planned; the initial output and the steps follow.
    Started(&'a Plan),
    /// The outputs of the step just taken are written; its monitors.
    Output(&'a Monitors),
    /// Step `step` (1-based) is done.
    Stepped { step: u64 },
    /// The last step is done; the final checkpoint and stones file follow.
    Finished,
}

/// What a finished run reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    pub plan: Plan,
    /// Wall time of the stepping (s): from after the initial output to `Finished`.
    pub wall_s: f64,
    /// Monitors of the final state.
    pub monitors: Monitors,
}

/// Runs the `[dem]` table `dem` of the scenario file `config` (relative paths are from its folder) with its
/// `[run]` table `run` into the folder `out`: VTU/PVD/CSV output every `output_interval` steps and after the last,
/// `checkpoint.bin` every `checkpoint_interval` steps and at the end, and `stones.json` at the end. Without
/// `restart` the scene is built and settled (`[dem.deposition]`); with it, built and restored from that
/// checkpoint, and run for the `[run]` duration from there. Runs on the current rayon pool.
pub fn run(
    config: &Path,
    dem: &DemConfig,
    run: &RunConfig,
    out: &Path,
    restart: Option<&Path>,
    progress: &mut dyn FnMut(Progress),
) -> Result<RunSummary, RunError> {
    let scenario = |message: String| RunError::Scenario {
        path: config.into(),
        message,
    };
    if run.checkpoint_every.is_some() {
        return Err(scenario(
            "[run] checkpoint_every is renamed `checkpoint_interval` (steps)".into(),
        ));
    }
    if run.dt_factor.is_some() {
        return Err(scenario(
            "[run] dt_factor is renamed `dt_safety` (as in [simulation] and the FEM's [run])"
                .into(),
        ));
    }
    if dem.bay.is_some() {
        return Err(scenario(
            "[dem.bay] is deposited around the sleeper's surface, which the FEM sends: run the scenario with `orchestrator run`"
                .into(),
        ));
    }
    let base = config.parent().unwrap_or(Path::new("."));
    let mut scene = match restart {
        Some(_) => dem.build(base),
        None => dem.build_settled(base).map(|(s, _)| s),
    }
    .map_err(|source| RunError::In {
        path: config.into(),
        source,
    })?;
    if let Some(ck) = restart {
        let bytes = std::fs::read(ck).map_err(|source| RunError::ReadCheckpoint {
            path: ck.into(),
            source,
        })?;
        scene.restore_state(&bytes).map_err(|source| RunError::In {
            path: ck.into(),
            source,
        })?;
    }
    if scene.bodies.is_empty() {
        return Err(scenario(
            "the scene has no stones ([dem.ballast] or stones_file)".into(),
        ));
    }
    let plan = plan(&scene, run).map_err(scenario)?;
    let Plan {
        dt,
        critical_dt: crit,
        steps,
        ..
    } = plan;
    let every = output_every(run.output_interval, dt, steps).map_err(scenario)?;
    progress(Progress::Started(&plan));
    let mut writer = OutputWriter::new(out)?;
    writer.write(&scene)?;
    let t0 = Instant::now();
    for k in 1..=steps {
        scene.step(dt);
        if k % every == 0 || k == steps {
            writer.write(&scene)?;
            let m = scene.monitors();
            progress(Progress::Output(&m));
            if !m.kinetic_energy.is_finite() {
                return Err(RunError::Unstable {
                    step: k,
                    dt,
                    critical: crit,
                });
            }
        }
        if run.checkpoint_interval > 0 && k % run.checkpoint_interval == 0 {
            cosim_io::write_atomic(&out.join("checkpoint.bin"), &scene.save_state())?;
        }
        progress(Progress::Stepped { step: k });
    }
    progress(Progress::Finished);
    let wall_s = t0.elapsed().as_secs_f64();
    cosim_io::write_atomic(&out.join("checkpoint.bin"), &scene.save_state())?;
    crate::stones_file::save(&scene, &out.join("stones.json"))?;
    Ok(RunSummary {
        plan,
        wall_s,
        monitors: scene.monitors(),
    })
}

/// The step and step count of `run` for `scene` by the shared time-step rules ([`cosim_timestep`]): `dt`,
/// refused above the critical step as the orchestrator refuses it, or `dt_safety` × the critical step; `steps`,
/// or the steps that cover `duration`. Errors are messages about `[run]`.
fn plan(scene: &Scene, run: &RunConfig) -> Result<Plan, String> {
    cosim_timestep::check_safety(run.dt_safety).map_err(|e| format!("[run] dt_safety: {e}"))?;
    let crit = scene.critical_dt();
    let dt =
        cosim_timestep::choose_dt(run.dt, crit, run.dt_safety).map_err(|e| format!("[run] {e}"))?;
    let steps = match (run.steps, run.duration) {
        (Some(n), None) => n,
        (None, Some(t)) if t > 0.0 => cosim_timestep::steps_in(t, dt),
        _ => return Err("[run] needs exactly one of 'steps' or 'duration' (> 0)".into()),
    };
    Ok(Plan {
        stones: scene.bodies.len(),
        dt,
        critical_dt: crit,
        steps,
        margin: scene.margin,
    })
}

/// Steps between outputs: `output_interval` (0: the first and the last state only), or 20 outputs over `steps`
/// when it is absent. The old form in seconds is refused with the step count at step `dt` (s) that it meant.
fn output_every(interval: Option<OutputInterval>, dt: f64, steps: u64) -> Result<u64, String> {
    const STEPS_NOW: &str = "is in steps now (as in the FEM's [run] and [simulation])";
    match interval {
        Some(OutputInterval::Steps(n)) if n > 0 => Ok(n as u64),
        // As in the FEM's [run]: 0 writes the first and the last state only.
        Some(OutputInterval::Steps(0)) => Ok(steps.max(1)),
        Some(OutputInterval::Steps(n)) => Err(format!("[run] output_interval = {n} must be ≥ 0")),
        Some(OutputInterval::Seconds(t)) if t > 0.0 => {
            // The old conversion of an interval in seconds to steps.
            let n = ((t / dt).round() as u64).max(1);
            Err(format!(
                "[run] output_interval = {t} {STEPS_NOW}; for {t} s at this dt ({dt:e} s) give \
                 output_interval = {n}"
            ))
        }
        Some(OutputInterval::Seconds(t)) => Err(format!(
            "[run] output_interval = {t} {STEPS_NOW}; give a whole number of steps > 0"
        )),
        None => Ok((steps / 20).max(1)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_interval_in_steps_and_the_old_form_refused() {
        assert_eq!(
            output_every(Some(OutputInterval::Steps(7)), 1e-3, 100),
            Ok(7)
        );
        assert_eq!(output_every(None, 1e-3, 100), Ok(5));
        assert_eq!(output_every(None, 1e-3, 10), Ok(1));
        // 0: the first and the last state only, as in the FEM's [run]; negative is refused.
        assert_eq!(
            output_every(Some(OutputInterval::Steps(0)), 1e-3, 100),
            Ok(100)
        );
        assert!(
            output_every(Some(OutputInterval::Steps(-1)), 1e-3, 100)
                .unwrap_err()
                .contains("must be ≥ 0")
        );
        let e = output_every(Some(OutputInterval::Seconds(0.05)), 1e-3, 100).unwrap_err();
        assert!(
            e.contains("is in steps now") && e.ends_with("give output_interval = 50"),
            "{e}"
        );
    }

    #[test]
    fn old_run_keys_are_read_and_refused_by_name() {
        let file: crate::config::ScenarioFile = toml::from_str(
            "[dem]\n[[dem.materials]]\nname = \"a\"\nkn = 1e9\n\
             [run]\nsteps = 10\noutput_interval = 0.5\ncheckpoint_every = 5\n",
        )
        .unwrap();
        let run = file.run.unwrap();
        assert_eq!(run.output_interval, Some(OutputInterval::Seconds(0.5)));
        let dir = tempfile::tempdir().unwrap();
        let config = dir.path().join("s.toml");
        let e = super::run(
            &config,
            &file.dem.unwrap(),
            &run,
            dir.path(),
            None,
            &mut |_| {},
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.ends_with("[run] checkpoint_every is renamed `checkpoint_interval` (steps)"),
            "{e}"
        );
        let run: RunConfig = toml::from_str("steps = 10\noutput_interval = 500").unwrap();
        assert_eq!(run.output_interval, Some(OutputInterval::Steps(500)));
    }
}
