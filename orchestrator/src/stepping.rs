//! The coupled steps and the checks on every answer (PROTOCOL.md §4). A serial step n is the
//! DEM's step n, then the FEM's; a parallel step n sends Step to both at once and waits for both.
//! Every wait watches the participant processes and Ctrl-C; every status is checked for its kind
//! and step, and a Failed status, a death or a hang becomes the run's error with its exit code.

use std::ops::Range;
use std::path::Path;
use std::time::Duration;

use protocol::coordinator::{Coordinator, Received, WaitError};
use protocol::{
    Command, CommandKind, FLAG_AHEAD, FLAG_OUTPUT, FLAG_REPORT, FailCode, Role, Scheme, StatusKind,
    scheme,
};

use crate::checkpoints::CheckpointPlan;
use crate::exit::{Exit, RunError};
use crate::monitors::MonitorLog;
use crate::session::Procs;
use crate::signals;

/// A command of `kind` with every other field zero.
pub(crate) fn cmd(kind: CommandKind) -> Command {
    Command {
        kind: kind as u32,
        ..Command::default()
    }
}

/// The last `n` lines of a participant's log, as a suffix for an error message (what a crashed
/// participant printed is usually the explanation).
pub(crate) fn log_tail(log: &Path, n: usize) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    if lines.is_empty() {
        return String::new();
    }
    let tail = lines[lines.len().saturating_sub(n)..].join("\n  ");
    format!("; last lines of {}:\n  {tail}", log.display())
}

/// Maps a wait failure to the user's message and exit code; a wait that a Ctrl-C cut short is
/// the interrupt.
fn wait_error(e: WaitError, procs: &Procs, phase: &str) -> RunError {
    if procs.interrupted {
        return RunError::new(Exit::Interrupted, format!("interrupted {phase}"));
    }
    fault_error(e, procs, phase)
}

/// Maps a wait failure (a hang, a death, a transport error) to the user's message and exit code.
fn fault_error(e: WaitError, procs: &Procs, phase: &str) -> RunError {
    match e {
        WaitError::Timeout { role, waited } => RunError::new(
            Exit::Hung,
            format!(
                "{role} participant hung {phase}: no answer within {:.1} s",
                waited.as_secs_f64()
            ),
        )
        .about(role, None),
        WaitError::Died { role, reason } => RunError::new(
            Exit::ParticipantDied,
            format!(
                "{role} participant {reason} {phase}{}",
                log_tail(&procs.logs[role.index()], 6)
            ),
        )
        .about(role, None),
        WaitError::Transport(e) => {
            RunError::new(Exit::Internal, format!("shared memory error {phase}: {e}"))
        }
    }
}

/// Waits for one status from each of `roles`, watching the processes and Ctrl-C.
pub(crate) fn wait_for(
    coord: &mut Coordinator,
    procs: &mut Procs,
    roles: &[Role],
    timeout: Duration,
    phase: &str,
) -> Result<Vec<Received>, RunError> {
    let r = coord.wait(roles, timeout, &mut |role| procs.watch(role));
    r.map_err(|e| wait_error(e, procs, phase))
}

/// The orchestrator's exit code for a participant's Failed with `code` (PROTOCOL.md §4).
pub(crate) fn exit_for(code: FailCode) -> Exit {
    match code {
        FailCode::WrongStep | FailCode::VersionMismatch | FailCode::Protocol => Exit::Protocol,
        FailCode::Config => Exit::BadScenario,
        _ => Exit::ParticipantFailed,
    }
}

/// Checks that a status is of the expected kind (and step); a Failed becomes the run's error.
pub(crate) fn expect(
    r: &Received,
    kind: StatusKind,
    step: Option<u64>,
    phase: &str,
) -> Result<(), RunError> {
    let s = &r.status;
    if s.kind == StatusKind::Failed as u32 {
        let code = FailCode::from_u32(s.code);
        let exit = exit_for(code);
        return Err(RunError::new(
            exit,
            format!(
                "{} participant failed {phase} ({}): {}",
                r.role,
                code.as_str(),
                s.message()
            ),
        )
        .about(r.role, Some(code)));
    }
    if s.kind != kind as u32 || step.is_some_and(|n| s.step != n) {
        return Err(RunError::new(
            Exit::Protocol,
            format!(
                "{} participant sent status kind {} for step {} {phase}; expected {kind:?}{}",
                r.role,
                s.kind,
                s.step,
                step.map(|n| format!(" for step {n}")).unwrap_or_default()
            ),
        ));
    }
    Ok(())
}

/// What the step loop runs: steps `range` of a run of `range.end` steps.
pub(crate) struct Schedule {
    pub scheme: Scheme,
    /// The time step, the coupling window (s).
    pub dt: f64,
    /// Each participant's sub-steps per window, by [`Role::index`].
    pub substeps: [u32; 2],
    pub range: Range<u64>,
    /// Steps between output files (0: only the last step's).
    pub output_interval: u64,
    /// Longest wait for a step's statuses.
    pub timeout: Duration,
    /// Warn with the projected wall time whatever it is (a needlessly small dt), not only when
    /// it exceeds [`LONG_RUN`].
    pub warn_projection: bool,
    /// Both participants take windows granted ahead ([`protocol::CAP_AHEAD`]): the run is
    /// driven by [`run_ahead`].
    pub ahead: bool,
}

/// Wall time over which the first steps are timed for the projection of the run's wall time.
const PROJECTION_WINDOW: Duration = Duration::from_secs(2);

/// A run projected to take longer than this is told so (how long, and how to stop and resume).
const LONG_RUN: Duration = Duration::from_secs(3600);

/// The projected wall time of the steps after `done`, once [`PROJECTION_WINDOW`] of stepping
/// from `start` (at step `first`) is timed: logged as a warning when long (or always, with
/// `warn_projection`). Returns whether the projection was made.
fn project(s: &Schedule, first: u64, done: u64, start: std::time::Instant) -> bool {
    let elapsed = start.elapsed();
    if elapsed < PROJECTION_WINDOW || done <= first {
        return false;
    }
    let rate = (done - first) as f64 / elapsed.as_secs_f64();
    let left = (s.range.end - done) as f64 / rate;
    if s.warn_projection || left > LONG_RUN.as_secs_f64() {
        let (v, unit) = match left {
            l if l >= 86400.0 => (l / 86400.0, "days"),
            l if l >= 3600.0 => (l / 3600.0, "h"),
            l => (l / 60.0, "min"),
        };
        tracing::warn!(
            "projected wall time of the remaining {} steps: {v:.1} {unit} at {rate:.0} steps/s (dt = {:e} s); Ctrl-C stops the run with a checkpoint, `orchestrator resume RUN_DIR` continues it",
            s.range.end - done,
            s.dt
        );
    }
    true
}

impl Schedule {
    /// The Step command of step `n`, at time n·dt, flagged for output at every
    /// `output_interval`-th step and at the last one.
    fn command(&self, n: u64) -> Command {
        let mut step = cmd(CommandKind::Step);
        step.step = n;
        step.time = n as f64 * self.dt;
        step.dt = self.dt;
        if self.is_last(n)
            || (self.output_interval > 0 && (n + 1).is_multiple_of(self.output_interval))
        {
            step.flags |= FLAG_OUTPUT;
        }
        if self.ahead {
            step.flags |= FLAG_AHEAD;
        }
        step
    }

    /// The Step command of window `n` for `role`: [`Schedule::command`] with that role's
    /// sub-steps.
    fn command_for(&self, n: u64, role: Role) -> Command {
        let mut step = self.command(n);
        step.substeps = self.substeps[role.index()];
        step
    }

    /// Sends the Step command of window `n` to `role`.
    fn send(&self, n: u64, role: Role, coord: &Coordinator) -> Result<(), RunError> {
        coord.send(role, self.command_for(n, role)).map_err(|e| {
            RunError::new(
                Exit::Internal,
                format!("cannot send step {n} to {role}: {e}"),
            )
        })
    }

    fn is_last(&self, n: u64) -> bool {
        n + 1 == self.range.end
    }
}

/// A progress bar over the run's `steps`, starting at `first` (hidden when `quiet`).
pub(crate) fn progress_bar(quiet: bool, steps: u64, first: u64) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(steps);
    b.set_position(first);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} steps, {per_sec}, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

/// Runs the scheduled steps, one monitors row each and a checkpoint where `plan` has one due,
/// until the last or a Ctrl-C (which sets `procs.interrupted` and ends the loop before the next
/// step). Returns the number of completed steps, counted from 0.
pub(crate) fn run_steps(
    s: &Schedule,
    coord: &mut Coordinator,
    procs: &mut Procs,
    monitors: &mut MonitorLog,
    plan: &mut CheckpointPlan,
    bar: &indicatif::ProgressBar,
) -> Result<u64, RunError> {
    if s.ahead {
        return run_ahead(s, coord, procs, monitors, plan, bar);
    }
    let mut done_steps = s.range.start;
    let start = std::time::Instant::now();
    let mut projected = false;
    for n in s.range.clone() {
        if signals::interrupted() {
            procs.interrupted = true;
            break;
        }
        let statuses = step(s, n, coord, procs)?;
        monitors.row(n, s.dt, &statuses)?;
        done_steps = n + 1;
        bar.set_position(done_steps);
        if !projected {
            projected = project(s, s.range.start, done_steps, start);
        }
        if let Some(reason) = plan.due(done_steps)
            && !s.is_last(n)
        {
            plan.write_due(coord, procs, done_steps, reason)?;
        }
    }
    bar.finish_and_clear();
    Ok(done_steps)
}

/// One coupled step `n` in the schedule's scheme; returns both Done statuses, in role order.
fn step(
    s: &Schedule,
    n: u64,
    coord: &mut Coordinator,
    procs: &mut Procs,
) -> Result<Vec<Received>, RunError> {
    let phase = format!("at step {n}");
    let send = |coord: &Coordinator, role: Role| s.send(n, role, coord);
    let mut statuses = Vec::with_capacity(2);
    // The scheme's order of grants (protocol::scheme): serial DEM then FEM, parallel both at once.
    if scheme::grants_in_turn(s.scheme) {
        for role in Role::ALL {
            send(coord, role)?;
            let r = wait_for(coord, procs, &[role], s.timeout, &phase)?;
            expect(&r[0], StatusKind::Done, Some(n), &phase)?;
            statuses.extend(r);
        }
    } else {
        send(coord, Role::Dem)?;
        send(coord, Role::Fem)?;
        let r = wait_for(coord, procs, &Role::ALL, s.timeout, &phase)?;
        for s in &r {
            expect(s, StatusKind::Done, Some(n), &phase)?;
        }
        statuses.extend(r);
    }
    statuses.sort_by_key(|r| r.role);
    Ok(statuses)
}

/// [`run_steps`] with windows granted ahead (PROTOCOL.md §4, "Windows granted ahead"): both
/// participants get the Steps of up to [`scheme::AHEAD`] windows beyond the last one both
/// finished, wait for each other's data and wake each other, so that a serial window costs two
/// wake-ups and none of them is the orchestrator's. The orchestrator asks to be woken
/// ([`FLAG_REPORT`]) by the Done of every [`scheme::REPORT_EVERY`]-th window and of the last one
/// of each grant; it then takes every Done there is, in window order, checks them and writes the
/// monitors rows, and grants more as [`scheme::ahead_grant`] says. A checkpoint
/// falls due at a window boundary: nothing beyond it is granted until both finished the windows
/// before it and the checkpoint is written. A Ctrl-C stops the grants; the windows already
/// granted are finished first.
fn run_ahead(
    s: &Schedule,
    coord: &mut Coordinator,
    procs: &mut Procs,
    monitors: &mut MonitorLog,
    plan: &mut CheckpointPlan,
    bar: &indicatif::ProgressBar,
) -> Result<u64, RunError> {
    let start = std::time::Instant::now();
    let mut projected = false;
    // Windows both finished, the next to grant, and the last boundary asked for a checkpoint.
    let mut done_steps = s.range.start;
    let mut granted = s.range.start;
    let mut checked = s.range.start;
    let mut held: Option<crate::checkpoints::Reason> = None;
    loop {
        if signals::interrupted() && !procs.interrupted {
            procs.interrupted = true;
        }
        if held.is_none() && !procs.interrupted {
            let limit = scheme::ahead_grant(done_steps, granted, s.range.end).end;
            let mut upto = granted;
            while upto < limit {
                if upto > checked {
                    checked = upto;
                    held = plan.due(upto);
                    if held.is_some() {
                        break;
                    }
                }
                upto += 1;
            }
            grant(s, granted..upto, coord)?;
            granted = upto;
        }
        if done_steps == granted {
            match held.take() {
                // The interrupt's own checkpoint comes at this boundary.
                Some(_) if procs.interrupted => break,
                Some(reason) => {
                    plan.write_due(coord, procs, done_steps, reason)?;
                    continue;
                }
                None => break,
            }
        }
        let n = done_steps;
        let phase = format!("at step {n}");
        // A Ctrl-C during the wait only stops the grants: the windows in flight finish, and a
        // failure meanwhile is reported as what it is.
        let mut watch = |role: Role| {
            if signals::interrupted() {
                procs.interrupted = true;
            }
            procs.p[role.index()].exit_reason()
        };
        let mut statuses = coord
            .wait(&Role::ALL, s.timeout, &mut watch)
            .map_err(|e| fault_error(e, procs, &phase))?;
        for r in &statuses {
            expect(r, StatusKind::Done, Some(n), &phase)?;
        }
        statuses.sort_by_key(|r| r.role);
        monitors.row(n, s.dt, &statuses)?;
        done_steps = n + 1;
        bar.set_position(done_steps);
        if !projected {
            projected = project(s, s.range.start, done_steps, start);
        }
    }
    // The interrupt's checkpoint and Stop follow; a further Ctrl-C no longer cuts them short.
    procs.stopping |= procs.interrupted;
    bar.finish_and_clear();
    Ok(done_steps)
}

/// Sends both participants the Steps of `windows` (granted ahead), each notified once, with
/// [`FLAG_REPORT`] on those whose Done should wake the orchestrator ([`scheme::ahead_reports`]).
fn grant(s: &Schedule, windows: Range<u64>, coord: &Coordinator) -> Result<(), RunError> {
    if windows.is_empty() {
        return Ok(());
    }
    let last = windows.end - 1;
    for role in Role::ALL {
        let cmds: Vec<Command> = windows
            .clone()
            .map(|n| {
                let mut c = s.command_for(n, role);
                if scheme::ahead_reports(n, last) {
                    c.flags |= FLAG_REPORT;
                }
                c
            })
            .collect();
        coord.send_all(role, &cmds).map_err(|e| {
            RunError::new(
                Exit::Internal,
                format!("cannot send steps {windows:?} to {role}: {e}"),
            )
        })?;
    }
    Ok(())
}
