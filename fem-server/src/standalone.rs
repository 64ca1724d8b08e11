//! The standalone run loop behind `fem-server solve`: build the model, step it, write outputs
//! and checkpoints.

use std::path::{Path, PathBuf};

use crate::config::{RunConfig, Scenario};
use crate::error::{FemError, Result};
use crate::model::Model;
use crate::output::OutputWriter;

/// What a finished run reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    /// Steps taken in total (including those before a resume).
    pub steps: u64,
    /// Final simulated time (s).
    pub time: f64,
    /// Step used (s).
    pub dt: f64,
    /// Critical step of the model (s, safety factor applied).
    pub critical_dt: f64,
    /// Number of tetrahedra.
    pub tets: usize,
    /// Number of nodes.
    pub nodes: usize,
    /// Last checkpoint written.
    pub checkpoint: Option<PathBuf>,
}

/// Step size and step count of a run, by the shared time-step rules ([`cosim_timestep`]): a
/// given `dt` is refused above the model's critical step; without one, dt = `dt_safety` × the
/// critical step (which already holds the mesh's own safety factor, hence the default 1).
pub fn plan(run: &RunConfig, model: &Model) -> Result<(f64, u64)> {
    cosim_timestep::check_safety(run.dt_safety)
        .map_err(|e| FemError::Config(format!("run.dt_safety: {e}")))?;
    let dt = model
        .choose_dt(run.dt, run.dt_safety)
        .map_err(|e| FemError::Config(format!("run.dt: {e}")))?;
    let steps = match (run.steps, run.duration) {
        (Some(n), None) => n,
        (None, Some(d)) if d > 0.0 => cosim_timestep::steps_in(d, dt),
        (None, Some(d)) => {
            return Err(FemError::Config(format!(
                "run.duration must be > 0 s, got {d}"
            )));
        }
        (Some(_), Some(_)) => {
            return Err(FemError::Config(
                "run: give either `steps` or `duration`, not both".into(),
            ));
        }
        (None, None) => return Err(FemError::Config("run: give `steps` or `duration`".into())),
    };
    Ok((dt, steps))
}

/// Runs the scenario's `[fem]` table with its `[run]` table into `out`. With `resume`, the
/// state is read from that checkpoint and the run continues to the same final step.
/// `progress(done, total)` is called every few steps.
pub fn run(
    scenario: &Scenario,
    out: &Path,
    resume: Option<&Path>,
    progress: &mut (dyn FnMut(u64, u64) + Send),
) -> Result<RunSummary> {
    let run = scenario.file.run.clone().ok_or_else(|| {
        FemError::Config(format!("{}: missing [run] table", scenario.path.display()))
    })?;
    let body = || -> Result<RunSummary> {
        let fem = scenario.fem()?;
        let mut model = Model::from_config(fem, &scenario.base_dir)?;
        let (dt, total) = plan(&run, &model)?;
        if let Some(ck) = resume {
            let bytes = std::fs::read(ck).map_err(|source| FemError::Io {
                path: ck.to_path_buf(),
                source,
            })?;
            model.restore_state(&bytes)?;
        }
        std::fs::create_dir_all(out).map_err(|source| FemError::Io {
            path: out.to_path_buf(),
            source,
        })?;
        if resume.is_none() {
            let copy = out.join("scenario.toml");
            if let Ok(text) = std::fs::read(&scenario.path) {
                cosim_io::write_atomic(&copy, &text)
                    .map_err(|source| FemError::Io { path: copy, source })?;
            }
        }
        let mut w = OutputWriter::new(out, &fem.output, &mut model, resume.is_some())?;
        if resume.is_none() {
            w.write_fields(&model)?;
            w.write_history(&mut model)?;
        }
        let hist = run.history_interval.max(1);
        let mut checkpoint = None;
        while model.steps() < total {
            model.step(dt);
            let n = model.steps();
            if n % 64 == 0 || n == total {
                model.check_finite()?;
                progress(n, total);
            }
            if n % hist == 0 || n == total {
                w.write_history(&mut model)?;
            }
            if (run.output_interval > 0 && n % run.output_interval == 0) || n == total {
                w.write_fields(&model)?;
            }
            if (run.checkpoint_interval > 0 && n % run.checkpoint_interval == 0) || n == total {
                checkpoint = Some(w.write_checkpoint(&model)?);
            }
        }
        Ok(RunSummary {
            steps: model.steps(),
            time: model.time(),
            dt,
            critical_dt: model.critical_dt(),
            tets: model.mesh().n_tets(),
            nodes: model.mesh().n_nodes(),
            checkpoint,
        })
    };
    // Threads at least 1: `threads = 0` in the file means one, not rayon's default.
    cosim_util::threads::worker_pool(run.threads.map(|t| t.max(1)), None)
        .map_err(|e| FemError::Config(format!("run.threads: {e}")))?
        .install(body)
}
