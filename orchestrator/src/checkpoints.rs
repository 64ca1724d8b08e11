//! Coupled checkpoints during a run (PROTOCOL.md §4, Checkpoint): both participants write their
//! state into one fresh folder, which becomes `checkpoints/step-<n>` only when both are done and
//! the orchestrator's metadata is in it; then only the newest few are kept. Reading them back to
//! resume is [`crate::resume`].

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use protocol::coordinator::{Coordinator, Received};
use protocol::{CommandKind, FailCode, Role, Scheme, StatusKind};

use crate::exit::{Exit, RunError};
use crate::resume::{self, CheckpointMeta};
use crate::session::Procs;
use crate::stepping::{cmd, expect, wait_for};
use crate::timestep::Window;

/// Where, how and how often coupled checkpoints are written.
pub(crate) struct CheckpointPlan<'a> {
    /// The run folder.
    pub out: &'a Path,
    /// The run's coupling window (s) and sub-steps.
    pub window: Window,
    pub scheme: Scheme,
    /// Longest wait for both participants' answers.
    pub timeout: Duration,
    /// Steps between checkpoints (0: none by step count).
    pub every: u64,
    /// Wall time between checkpoints (`None`: none by time).
    pub period: Option<Duration>,
    /// How many complete checkpoints to keep (0: all).
    pub keep: usize,
    /// When the last checkpoint was written (or the steps began).
    pub last: Instant,
    /// A participant that announced in Ready that it cannot checkpoint
    /// ([`protocol::CAP_NO_CHECKPOINT`]): it is never asked.
    pub unable: Option<Role>,
}

/// Why a checkpoint is written; it decides what a refusal means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reason {
    /// `checkpoint_interval`: the scenario asked for it.
    Interval,
    /// `checkpoint_period`: the default safety net, given up if a participant cannot checkpoint.
    Period,
    /// After a Ctrl-C or SIGTERM.
    Interrupt,
}

/// A participant answered Checkpoint with Failed{Unsupported}, or announced that it cannot
/// checkpoint and was not asked (`asked` false).
pub(crate) struct Refusal {
    pub role: Role,
    pub message: String,
    pub asked: bool,
}

impl CheckpointPlan<'_> {
    /// Whether a checkpoint is due after `steps` completed steps, and why.
    pub(crate) fn due(&self, steps: u64) -> Option<Reason> {
        if self.every > 0 && steps.is_multiple_of(self.every) {
            Some(Reason::Interval)
        } else if self.period.is_some_and(|p| self.last.elapsed() >= p) {
            Some(Reason::Period)
        } else {
            None
        }
    }

    /// Writes the checkpoint due for `reason` after `steps` completed steps. A refusal (a
    /// participant that cannot checkpoint) fails the run when the scenario asked for checkpoints;
    /// otherwise it is a warning, and periodic checkpoints stop for the rest of the run.
    pub(crate) fn write_due(
        &mut self,
        coord: &mut Coordinator,
        procs: &mut Procs,
        steps: u64,
        reason: Reason,
    ) -> Result<(), RunError> {
        let refusal = match self.unable {
            Some(role) => Some(Refusal {
                role,
                message: "it says so in Ready".into(),
                asked: false,
            }),
            None => self.write(coord, procs, steps)?,
        };
        let Some(r) = refusal else {
            return Ok(());
        };
        match reason {
            Reason::Interval => Err(RunError::new(
                Exit::ParticipantFailed,
                format!(
                    "{} participant failed {} (unsupported): {}; it cannot checkpoint, so remove simulation.checkpoint_interval to run it",
                    r.role,
                    phase(steps),
                    r.message
                ),
            )),
            Reason::Period => {
                tracing::warn!(
                    "no checkpoint after {steps} steps: the {} participant cannot checkpoint ({}); no further periodic checkpoints in this run",
                    r.role,
                    r.message
                );
                self.period = None;
                Ok(())
            }
            Reason::Interrupt => {
                // One that refused may exit after its Failed, as the protocol allows.
                procs.excused[r.role.index()] = r.asked;
                tracing::warn!(
                    "no checkpoint at the interrupt after {steps} steps: the {} participant cannot checkpoint ({})",
                    r.role,
                    r.message
                );
                Ok(())
            }
        }
    }

    /// Asks both participants for a checkpoint of `steps` completed steps, in
    /// `checkpoints/step-<steps>`; the folder is renamed into place only when both are done and
    /// the metadata is written, and older checkpoints beyond `keep` are removed only then. On any
    /// failure or refusal the partial folder is removed, and the complete checkpoints stay as
    /// they were. Returns the refusal of a participant that cannot checkpoint.
    pub(crate) fn write(
        &mut self,
        coord: &mut Coordinator,
        procs: &mut Procs,
        steps: u64,
    ) -> Result<Option<Refusal>, RunError> {
        let dir = self.out.join("checkpoints");
        let tmp = dir.join(format!(".step-{steps}.partial"));
        let r = self.write_into(coord, procs, steps, &tmp);
        if !matches!(r, Ok(None)) {
            let _ = std::fs::remove_dir_all(&tmp);
        }
        self.last = Instant::now();
        r
    }

    fn write_into(
        &self,
        coord: &mut Coordinator,
        procs: &mut Procs,
        steps: u64,
        tmp: &Path,
    ) -> Result<Option<Refusal>, RunError> {
        let started = Instant::now();
        let fin = self.out.join("checkpoints").join(format!("step-{steps}"));
        std::fs::create_dir_all(tmp).map_err(|e| {
            RunError::new(
                Exit::Internal,
                format!("cannot create {}: {e}", tmp.display()),
            )
        })?;
        let mut c = cmd(CommandKind::Checkpoint);
        c.step = steps;
        c.set_path(&tmp.to_string_lossy())
            .map_err(|e| RunError::new(Exit::Internal, e.to_string()))?;
        let phase = phase(steps);
        for role in Role::ALL {
            coord.send(role, c).map_err(|e| {
                RunError::new(
                    Exit::Internal,
                    format!("cannot send Checkpoint to {role}: {e}"),
                )
            })?;
        }
        let answers = wait_for_each(coord, procs, self.timeout, &phase)?;
        let refused = |r: &Received| {
            r.status.kind == StatusKind::Failed as u32
                && FailCode::from_u32(r.status.code) == FailCode::Unsupported
        };
        // A real failure outranks a refusal; a refusal outranks the other's Done.
        for a in answers.iter().filter(|a| !refused(a)) {
            expect(a, StatusKind::Done, Some(steps), &phase)?;
        }
        if let Some(a) = answers.iter().find(|a| refused(a)) {
            return Ok(Some(Refusal {
                role: a.role,
                message: a.status.message(),
                asked: true,
            }));
        }
        let meta = CheckpointMeta {
            format: "cosim-checkpoint".into(),
            version: resume::CHECKPOINT_FORMAT_VERSION,
            step: steps,
            time: steps as f64 * self.window.length,
            dt: self.window.length,
            scheme: resume::scheme_name(self.scheme).into(),
            dem_substeps: self.window.substeps[Role::Dem.index()],
            fem_substeps: self.window.substeps[Role::Fem.index()],
        };
        resume::write_meta(tmp, &meta).map_err(|m| RunError::new(Exit::Internal, m))?;
        if fin.exists() {
            // A resumed run passes the step of an earlier run's checkpoint again: replace it.
            let _ = std::fs::remove_dir_all(&fin);
        }
        std::fs::rename(tmp, &fin).map_err(|e| {
            RunError::new(
                Exit::Internal,
                format!("cannot finish checkpoint {}: {e}", fin.display()),
            )
        })?;
        let bytes: u64 = std::fs::read_dir(&fin)
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| e.metadata().ok())
            .map(|m| m.len())
            .sum();
        tracing::info!(
            steps,
            dir = %fin.display(),
            bytes,
            seconds = started.elapsed().as_secs_f64(),
            "checkpoint written"
        );
        prune(&self.out.join("checkpoints"), self.keep);
        Ok(None)
    }

    /// After a Ctrl-C ended the steps with `steps` completed: a checkpoint, so the work done so
    /// far can be resumed. From here on a further Ctrl-C no longer cuts the orderly stop short,
    /// and a participant that cannot checkpoint (answers Unsupported) or fails to does not spoil
    /// it: a failure is a warning.
    pub(crate) fn write_at_interrupt(
        &mut self,
        coord: &mut Coordinator,
        procs: &mut Procs,
        steps: u64,
    ) {
        procs.stopping = true;
        if let Err(e) = self.write_due(coord, procs, steps, Reason::Interrupt) {
            tracing::warn!("no checkpoint at interrupt: {}", e.message);
        }
    }
}

fn phase(steps: u64) -> String {
    format!("while writing the checkpoint after {steps} steps")
}

/// One answer from each participant. Unlike a step's wait this does not end at the first
/// Failed: both answers are taken, so that none is left to be mistaken for the answer to the
/// next command (a refusal from one and Done from the other, say).
fn wait_for_each(
    coord: &mut Coordinator,
    procs: &mut Procs,
    timeout: Duration,
    phase: &str,
) -> Result<Vec<Received>, RunError> {
    let start = Instant::now();
    let mut got: Vec<Received> = Vec::with_capacity(2);
    while got.len() < Role::ALL.len() {
        let missing: Vec<Role> = Role::ALL
            .into_iter()
            .filter(|r| !got.iter().any(|g| g.role == *r))
            .collect();
        let left = timeout.saturating_sub(start.elapsed());
        got.extend(wait_for(coord, procs, &missing, left, phase)?);
    }
    Ok(got)
}

/// Removes all but the `keep` newest complete checkpoints (`step-N`, by N; 0 keeps all), and the
/// partial folders a killed run left. Called only after a newer checkpoint is complete.
fn prune(dir: &Path, keep: usize) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut complete: Vec<(u64, PathBuf)> = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(n) = name.strip_prefix("step-").and_then(|n| n.parse().ok()) {
            complete.push((n, e.path()));
        } else if name.starts_with(".step-") && name.ends_with(".partial") {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
    if keep == 0 || complete.len() <= keep {
        return;
    }
    complete.sort_by_key(|c| std::cmp::Reverse(c.0));
    for (n, path) in &complete[keep..] {
        match std::fs::remove_dir_all(path) {
            Ok(()) => tracing::debug!(steps = n, "removed an older checkpoint"),
            Err(e) => tracing::warn!("cannot remove the older checkpoint {}: {e}", path.display()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pruning_keeps_the_newest_by_step_and_drops_partials() {
        let d = tempfile::tempdir().unwrap();
        for name in [
            "step-90",
            "step-100",
            "step-1000",
            ".step-1100.partial",
            "other",
        ] {
            std::fs::create_dir_all(d.path().join(name)).unwrap();
        }
        prune(d.path(), 2);
        let mut left: Vec<String> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        // By step number, not by name: step-90 is the oldest although it sorts last as text.
        assert_eq!(left, ["other", "step-100", "step-1000"]);
        prune(d.path(), 0);
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 3);
    }
}
