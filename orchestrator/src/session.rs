//! One coupled run as a whole: the run folder, the participants' start, the protocol from hello
//! to stop ([`drive`]), and what follows in any case. Any fault stops everything: the other
//! participant is told to stop, stragglers are killed, dead nodes' shared memory is cleaned up,
//! and the outputs written so far stay as they are; the reports are derived from them.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use protocol::coordinator::Coordinator;
use protocol::{CommandKind, Role, RunId};

use crate::checkpoints::CheckpointPlan;
use crate::exit::{Exit, RunError};
use crate::launch::{self, Participant};
use crate::monitors::{self, MonitorLog};
use crate::reports::{self, summary::Totals};
use crate::resume::Resume;
use crate::scenario::Scenario;
use crate::stepping::{self, Schedule, cmd};
use crate::{handshake, run_folder, signals, timestep};

/// Where and how to run.
pub struct RunOptions {
    /// The run folder (created for a new run; the existing one when resuming).
    pub out: PathBuf,
    pub run_id: RunId,
    pub quiet: bool,
    /// Continue from this checkpoint instead of starting at step 0.
    pub resume: Option<Resume>,
    /// Wall time between checkpoints instead of the scenario's `checkpoint_period` (zero: none).
    pub checkpoint_period: Option<Duration>,
}

/// What a finished run reports.
#[derive(Debug)]
pub struct Summary {
    pub steps: u64,
    pub dt: f64,
    pub simulated: f64,
    pub wall: Duration,
    /// Steps per wall-clock second of this session ([`Totals::steps_per_second`]).
    pub steps_per_second: f64,
    /// Lines of the derived report (cycles), as added to summary.txt.
    pub report: Vec<String>,
}

/// The participant processes, indexed by [`Role::index`].
pub(crate) struct Procs {
    pub p: Vec<Participant>,
    pub interrupted: bool,
    /// Once Stop is sent, a further Ctrl-C no longer cuts the orderly shutdown short.
    pub stopping: bool,
    /// Participants that refused the checkpoint after an interrupt, by [`Role::index`]: they may
    /// exit before Stop (the protocol lets a participant exit after any Failed), and the run
    /// still ends as interrupted.
    pub excused: [bool; 2],
    /// Each participant's log file.
    pub logs: [PathBuf; 2],
}

impl Procs {
    /// The watch callback for [`Coordinator::wait`]: an exited process, or a user interrupt.
    pub(crate) fn watch(&mut self, role: Role) -> Option<String> {
        if !self.stopping && signals::interrupted() {
            self.interrupted = true;
            return Some("the run was interrupted".into());
        }
        self.p[role.index()].exit_reason()
    }
}

/// Runs the scenario to the end. The run folder gets `scenario.toml`, `run-id`, `logs/`,
/// `dem/`, `fem/`, `monitors.csv` and `summary.txt`.
pub fn run(sc: &Scenario, opts: &RunOptions) -> Result<Summary, RunError> {
    let out = &opts.out;
    run_folder::prepare(sc, out, &opts.run_id, opts.resume.is_some())?;
    let cmdlines = command_lines(sc)?;
    let mut coord = Coordinator::create_on(&opts.run_id, &sc.transport.own).map_err(|e| {
        RunError::new(
            Exit::Internal,
            format!(
                "cannot create the run's {} services: {e}",
                sc.transport.own.name()
            ),
        )
    })?;
    let mut procs = Procs {
        p: Vec::new(),
        interrupted: false,
        stopping: false,
        excused: [false; 2],
        logs: Role::ALL.map(|r| launch::log_path(out, r)),
    };
    let driven = start_participants(sc, opts, &cmdlines, &mut procs)
        .and_then(|()| drive(sc, opts, &mut coord, &mut procs))
        .map_err(|e| match procs.interrupted || procs.p.is_empty() {
            true => e,
            false => crate::diagnosis::diagnose(&mut coord, &mut procs, e),
        });
    // A run cut short by Ctrl-C still has its totals for summary.txt.
    let totals = driven.as_ref().ok().copied();
    let mut result = driven.and_then(|t| match t.interrupted {
        false => Ok(t),
        true => Err(RunError::new(
            Exit::Interrupted,
            format!(
                "interrupted after {} steps; outputs are complete up to there",
                t.steps
            ),
        )),
    });

    end_participants(&coord, &mut procs.p, result.is_err());
    if result.is_ok()
        && let Err(e) = check_exits(&mut procs.p, procs.excused)
    {
        result = Err(e);
    }
    drop(procs);
    coord.cleanup_dead_nodes();
    drop(coord);
    write_reports(sc, out, result, totals)
}

/// The outputs derived from whatever was computed, also after a failure: the cycle report, the
/// summary (when the steps ended in order; with the cycle report's lines only after a complete
/// run), then the plots. A summary that cannot be written fails the run.
fn write_reports(
    sc: &Scenario,
    out: &Path,
    mut result: Result<Totals, RunError>,
    totals: Option<Totals>,
) -> Result<Summary, RunError> {
    let cycle_lines = reports::write_derived_reports(sc, out);
    let report = match (&result, cycle_lines) {
        (Ok(_), Some(lines)) => lines,
        _ => Vec::new(),
    };
    if let Some(t) = &totals
        && let Err(e) = reports::summary::write(out, t, &report)
    {
        result = Err(e);
    }
    reports::write_plots(sc, out);
    result.map(|t| Summary {
        steps: t.steps,
        dt: t.dt,
        simulated: t.simulated(),
        wall: t.wall,
        steps_per_second: t.steps_per_second(),
        report,
    })
}

/// The participants' command lines, by [`Role::index`].
fn command_lines(sc: &Scenario) -> Result<Vec<Vec<String>>, RunError> {
    let mut cmdlines = Vec::new();
    for role in Role::ALL {
        let c = launch::command_line(role, &sc.commands[role.index()], sc.dir())
            .map_err(|m| RunError::new(Exit::BadScenario, format!("{}: {m}", sc.path.display())))?;
        cmdlines.push(c);
    }
    Ok(cmdlines)
}

/// Starts both participants, then (with `pin_threads`) places this thread, which drives the
/// protocol.
fn start_participants(
    sc: &Scenario,
    opts: &RunOptions,
    cmdlines: &[Vec<String>],
    procs: &mut Procs,
) -> Result<(), RunError> {
    let out = &opts.out;
    for role in Role::ALL {
        if sc.transport.attach[role.index()] {
            let mut line = cmdlines[role.index()].clone();
            line.extend(
                launch::participant_args(
                    role,
                    &opts.run_id,
                    &sc.path,
                    &out.join(role.as_str()),
                    &sc.transport.participant_args,
                )
                .iter()
                .map(|a| a.to_string_lossy().into_owned()),
            );
            // The command line ends the line (no fields after it), so that it can be copied.
            tracing::info!(
                "waiting for the {role} participant to attach; start it on its host with: {}",
                line.join(" ")
            );
            procs.p.push(Participant::attached(role, &line[0]));
            continue;
        }
        let p = Participant::spawn(
            role,
            &cmdlines[role.index()],
            &opts.run_id,
            &sc.path,
            &out.join(role.as_str()),
            &launch::log_path(out, role),
            launch::SpawnOptions {
                append_log: opts.resume.is_some(),
                pin_threads: sc.pin_threads,
                extra_args: &sc.transport.participant_args,
            },
        )
        .map_err(|m| RunError::new(Exit::BadScenario, m))?;
        tracing::info!(%role, pid = p.pid(), program = %p.program, "started participant");
        procs.p.push(p);
    }
    // Only now: the participants inherit the affinity of the thread that starts them.
    if sc.pin_threads
        && let Some(p) = cosim_util::threads::placement()
    {
        cosim_util::threads::pin_protocol_thread(&p);
    }
    Ok(())
}

/// The protocol from the orchestrator's side, as in its state diagram: hello, setup until both
/// are ready, the time step and the outputs, the steps (with checkpoints), stop. Returns the
/// totals for the summary; a Ctrl-C ends the steps early and shows in them.
fn drive(
    sc: &Scenario,
    opts: &RunOptions,
    coord: &mut Coordinator,
    procs: &mut Procs,
) -> Result<Totals, RunError> {
    let setup_timeout = Duration::from_secs_f64(sc.setup_timeout);
    let step_timeout = Duration::from_secs_f64(sc.step_timeout);
    let first = opts.resume.as_ref().map_or(0, |r| r.step);

    handshake::hello(coord, procs, setup_timeout)?;
    let ready = handshake::setup(sc, opts.resume.as_ref(), coord, procs, setup_timeout)?;

    let resumed = opts.resume.as_ref().map(|r| timestep::Window {
        length: r.dt,
        substeps: r.substeps,
    });
    let window = timestep::choose_window(sc, resumed, ready.critical)?;
    let dt = window.length;
    let steps = timestep::step_count(sc.length, dt);
    let wasteful = timestep::check_length(sc, dt, steps, ready.critical)?;
    if window.sub_cycles() {
        tracing::info!(
            window = dt,
            steps,
            dem_substeps = window.substeps[Role::Dem.index()],
            fem_substeps = window.substeps[Role::Fem.index()],
            scheme = ?sc.scheme,
            "running with coupling windows"
        );
    } else {
        tracing::info!(dt, steps, scheme = ?sc.scheme, "running");
    }
    let (mut monitors, bar) = open_outputs(sc, opts, &ready, steps)?;
    match (sc.grant_ahead, ready.ahead()) {
        (true, true) => tracing::info!("windows granted ahead"),
        (false, _) => tracing::info!("windows granted in turn (simulation.grant_ahead = false)"),
        (true, false) => tracing::info!(
            "windows granted in turn: a participant does not announce that it takes them ahead"
        ),
    }

    let start = Instant::now();
    let mut plan = CheckpointPlan {
        out: &opts.out,
        window,
        scheme: sc.scheme,
        timeout: step_timeout,
        every: sc.checkpoint_interval,
        period: opts
            .checkpoint_period
            .or(sc.checkpoint_period)
            .filter(|p| !p.is_zero()),
        keep: sc.checkpoint_keep,
        last: Instant::now(),
        unable: ready.cannot_checkpoint(),
    };
    if let Some(role) = plan.unable {
        if sc.checkpoint_interval > 0 {
            return Err(RunError::new(
                Exit::BadScenario,
                format!(
                    "{}: simulation.checkpoint_interval = {}: the {role} participant cannot checkpoint (it says so in Ready); remove the key to run this scenario",
                    sc.path.display(),
                    sc.checkpoint_interval
                ),
            ));
        }
        if plan.period.take().is_some() {
            tracing::warn!(
                "no periodic checkpoints in this run: the {role} participant cannot checkpoint (it says so in Ready); a crash or an interrupt cannot be resumed from"
            );
        }
    }
    let schedule = Schedule {
        scheme: sc.scheme,
        dt,
        substeps: window.substeps,
        range: first..steps,
        output_interval: sc.output_interval,
        timeout: step_timeout,
        warn_projection: wasteful,
        ahead: sc.grant_ahead && ready.ahead(),
    };
    let done = stepping::run_steps(&schedule, coord, procs, &mut monitors, &mut plan, &bar)?;
    let interrupted = procs.interrupted;
    if interrupted && done > first {
        plan.write_at_interrupt(coord, procs, done);
    }

    handshake::stop(coord, procs, setup_timeout)?;
    Ok(Totals {
        steps: done,
        first,
        dt,
        substeps: window.substeps,
        wall: start.elapsed(),
        interrupted,
    })
}

/// Opens the outputs of the step loop once the columns are known: checks the reports' columns
/// against them, opens `monitors.csv` and the progress bar over the run's `steps`.
fn open_outputs(
    sc: &Scenario,
    opts: &RunOptions,
    ready: &handshake::Ready,
    steps: u64,
) -> Result<(MonitorLog, indicatif::ProgressBar), RunError> {
    let first = opts.resume.as_ref().map_or(0, |r| r.step);
    let columns = monitors::columns(&ready.monitor_names);
    reports::check_columns(sc, &columns)?;
    let counts = ready.monitor_names.each_ref().map(Vec::len);
    let monitors = MonitorLog::open(&opts.out, &columns, counts, first)?;
    Ok((monitors, stepping::progress_bar(opts.quiet, steps, first)))
}

/// Ends the participant processes: after a failure, whoever is still alive is told to stop and
/// gets 3 s; then each gets 10 s to exit before it is killed. Always reaps them.
fn end_participants(coord: &Coordinator, procs: &mut [Participant], failed: bool) {
    if failed {
        for role in Role::ALL {
            let _ = coord.send(role, cmd(CommandKind::Stop));
        }
        let grace = Instant::now() + Duration::from_secs(3);
        for p in procs.iter_mut() {
            p.finish(grace.saturating_duration_since(Instant::now()));
        }
    }
    for p in procs.iter_mut() {
        if p.finish(Duration::from_secs(10)).is_none() {
            tracing::warn!(role = %p.role, "participant did not exit after Stop; killed it");
        }
    }
}

/// After an orderly stop, a participant that did not exit with status 0 fails the run (unless it
/// was excused from Stop).
fn check_exits(procs: &mut [Participant], excused: [bool; 2]) -> Result<(), RunError> {
    match procs
        .iter_mut()
        .find_map(|p| (!excused[p.role.index()] && !p.succeeded()).then_some(p))
    {
        Some(p) => {
            let reason = p.exit_reason().unwrap_or_default();
            Err(RunError::new(
                Exit::ParticipantDied,
                format!("{} participant {reason} after it acknowledged Stop", p.role),
            ))
        }
        None => Ok(()),
    }
}
