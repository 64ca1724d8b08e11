//! Coupled checkpoints during a run (PROTOCOL.md §4, Checkpoint): both participants write their
//! state into one fresh folder, which becomes `checkpoints/step-<n>` only when both are done and
//! the orchestrator's metadata is in it. Reading them back to resume is [`crate::resume`].

use std::path::Path;
use std::time::Duration;

use protocol::coordinator::Coordinator;
use protocol::{CommandKind, Role, Scheme, StatusKind};

use crate::exit::{Exit, RunError};
use crate::resume::{self, CheckpointMeta};
use crate::session::Procs;
use crate::stepping::{cmd, expect, wait_for};

/// Where, how and how often coupled checkpoints are written.
pub(crate) struct CheckpointPlan<'a> {
    /// The run folder.
    pub out: &'a Path,
    /// The run's time step (s).
    pub dt: f64,
    pub scheme: Scheme,
    /// Longest wait for both participants' answers.
    pub timeout: Duration,
    /// Steps between checkpoints (0: none, except at an interrupt).
    pub every: u64,
}

impl CheckpointPlan<'_> {
    /// Whether a checkpoint is due after `steps` completed steps.
    pub(crate) fn due(&self, steps: u64) -> bool {
        self.every > 0 && steps.is_multiple_of(self.every)
    }

    /// Asks both participants for a checkpoint of `steps` completed steps, in
    /// `checkpoints/step-<steps>`; the folder is renamed into place only when both are done and
    /// the metadata is written.
    pub(crate) fn write(
        &self,
        coord: &mut Coordinator,
        procs: &mut Procs,
        steps: u64,
    ) -> Result<(), RunError> {
        let (out, dt, scheme, timeout) = (self.out, self.dt, self.scheme, self.timeout);
        let fin = out.join("checkpoints").join(format!("step-{steps}"));
        let tmp = out
            .join("checkpoints")
            .join(format!(".step-{steps}.partial"));
        std::fs::create_dir_all(&tmp).map_err(|e| {
            RunError::new(
                Exit::Internal,
                format!("cannot create {}: {e}", tmp.display()),
            )
        })?;
        let mut c = cmd(CommandKind::Checkpoint);
        c.step = steps;
        c.set_path(&tmp.to_string_lossy())
            .map_err(|e| RunError::new(Exit::Internal, e.to_string()))?;
        let phase = format!("while writing the checkpoint after {steps} steps");
        for role in Role::ALL {
            coord.send(role, c).map_err(|e| {
                RunError::new(
                    Exit::Internal,
                    format!("cannot send Checkpoint to {role}: {e}"),
                )
            })?;
        }
        let r = wait_for(coord, procs, &Role::ALL, timeout, &phase)?;
        for s in &r {
            expect(s, StatusKind::Done, Some(steps), &phase)?;
        }
        let meta = CheckpointMeta {
            format: "cosim-checkpoint".into(),
            version: resume::CHECKPOINT_FORMAT_VERSION,
            step: steps,
            time: steps as f64 * dt,
            dt,
            scheme: resume::scheme_name(scheme).into(),
        };
        resume::write_meta(&tmp, &meta).map_err(|m| RunError::new(Exit::Internal, m))?;
        if fin.exists() {
            // A resumed run passes the step of an earlier run's checkpoint again: replace it.
            let _ = std::fs::remove_dir_all(&fin);
        }
        std::fs::rename(&tmp, &fin).map_err(|e| {
            RunError::new(
                Exit::Internal,
                format!("cannot finish checkpoint {}: {e}", fin.display()),
            )
        })?;
        tracing::info!(steps, dir = %fin.display(), "checkpoint written");
        Ok(())
    }

    /// After a Ctrl-C ended the steps with `steps` completed: a checkpoint, so the work done so
    /// far can be resumed. From here on a further Ctrl-C no longer cuts the orderly stop short,
    /// and a participant that cannot checkpoint (e.g. answers Unsupported) does not spoil it:
    /// a failure is a warning.
    pub(crate) fn write_at_interrupt(
        &self,
        coord: &mut Coordinator,
        procs: &mut Procs,
        steps: u64,
    ) {
        procs.stopping = true;
        if let Err(e) = self.write(coord, procs, steps) {
            tracing::warn!("no checkpoint at interrupt: {}", e.message);
        }
    }
}
