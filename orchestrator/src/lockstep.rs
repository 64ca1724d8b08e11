//! One coupled run: start the participants, set them up, drive the scheme step by step, stop.
//! Any fault stops everything: the other participant is told to stop, stragglers are killed,
//! dead nodes' shared memory is cleaned up, and the outputs written so far stay as they are.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use cosim_io::csv::CsvSeries;
use protocol::coordinator::{Coordinator, Received, WaitError};
use protocol::{
    Command, CommandKind, FLAG_OUTPUT, FailCode, PROTOCOL_VERSION, Role, RunId, Scheme, StatusKind,
};

use crate::exit::{Exit, RunError};
use crate::launch::{self, Participant};
use crate::plots::PlotData;
use crate::resume::{self, CheckpointMeta, Resume};
use crate::scenario::{Length, Scenario};
use crate::signals;

/// Where and how to run.
pub struct RunOptions {
    /// The run folder (created for a new run; the existing one when resuming).
    pub out: PathBuf,
    pub run_id: RunId,
    pub quiet: bool,
    /// Continue from this checkpoint instead of starting at step 0.
    pub resume: Option<Resume>,
}

/// What a finished run reports.
#[derive(Debug)]
pub struct Summary {
    pub steps: u64,
    pub dt: f64,
    pub simulated: f64,
    pub wall: Duration,
    /// Lines of the derived report (cycles), as added to summary.txt.
    pub report: Vec<String>,
}

/// The participant processes, indexed by [`Role::index`].
struct Procs {
    p: Vec<Participant>,
    interrupted: bool,
    /// Once Stop is sent, a further Ctrl-C no longer cuts the orderly shutdown short.
    stopping: bool,
    /// Each participant's log file.
    logs: [PathBuf; 2],
}

impl Procs {
    /// The watch callback for [`Coordinator::wait`]: an exited process, or a user interrupt.
    fn watch(&mut self, role: Role) -> Option<String> {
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
    let io = |what: &str, e: std::io::Error| RunError::new(Exit::Internal, format!("{what}: {e}"));
    for d in ["logs", "dem", "fem"] {
        std::fs::create_dir_all(out.join(d))
            .map_err(|e| io(&format!("cannot create {}", out.join(d).display()), e))?;
    }
    if opts.resume.is_none() {
        std::fs::write(out.join("scenario.toml"), &sc.text)
            .map_err(|e| io("cannot copy the scenario", e))?;
        let record = toml::to_string(&resume::RunRecord {
            scenario: sc.path.clone(),
        })
        .map_err(|e| RunError::new(Exit::Internal, e.to_string()))?;
        std::fs::write(out.join("run.toml"), record).map_err(|e| io("cannot write run.toml", e))?;
    }
    std::fs::write(out.join("run-id"), opts.run_id.as_str())
        .map_err(|e| io("cannot write run-id", e))?;

    let mut cmdlines = Vec::new();
    for role in Role::ALL {
        let c = launch::command_line(role, &sc.commands[role.index()], sc.dir())
            .map_err(|m| RunError::new(Exit::BadScenario, format!("{}: {m}", sc.path.display())))?;
        cmdlines.push(c);
    }

    let mut coord = Coordinator::create(&opts.run_id).map_err(|e| {
        RunError::new(
            Exit::Internal,
            format!("cannot create the run's shared memory: {e}"),
        )
    })?;
    let mut procs = Procs {
        p: Vec::new(),
        interrupted: false,
        stopping: false,
        logs: Role::ALL.map(|r| launch::log_path(out, r)),
    };
    let mut result = (|| {
        for role in Role::ALL {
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
                },
            )
            .map_err(|m| RunError::new(Exit::BadScenario, m))?;
            tracing::info!(%role, pid = p.pid(), program = %p.program, "started participant");
            procs.p.push(p);
        }
        // Only now: the participants inherit the affinity of the thread that starts them.
        if sc.pin_threads
            && let Some(p) = protocol::threads::placement()
        {
            protocol::threads::pin_protocol_thread(&p);
        }
        drive(sc, opts, &mut coord, &mut procs)
    })();

    if result.is_err() {
        // Tell whoever is still alive to stop, give them a moment, then kill the rest.
        for role in Role::ALL {
            let _ = coord.send(role, cmd(CommandKind::Stop));
        }
        let grace = Instant::now() + Duration::from_secs(3);
        for p in &mut procs.p {
            p.finish(grace.saturating_duration_since(Instant::now()));
        }
    }
    for p in &mut procs.p {
        if p.finish(Duration::from_secs(10)).is_none() {
            tracing::warn!(role = %p.role, "participant did not exit after Stop; killed it");
        }
    }
    if result.is_ok()
        && let Some(p) = procs
            .p
            .iter_mut()
            .find_map(|p| (!p.succeeded()).then_some(p))
    {
        let reason = p.exit_reason().unwrap_or_default();
        result = Err(RunError::new(
            Exit::ParticipantDied,
            format!("{} participant {reason} after it acknowledged Stop", p.role),
        ));
    }
    drop(procs);
    coord.cleanup_dead_nodes();
    drop(coord);
    // Derived outputs of whatever was computed, also after a failure: the cycle report, then the plots.
    let csv = out.join("monitors.csv");
    if let (true, Some((spec, _))) = (csv.exists(), &sc.cycles) {
        match crate::cycles::write_cycles(&csv, spec, out) {
            Ok(rows) => {
                let lines = crate::cycles::summary_lines(spec, &rows);
                if let Ok(s) = &mut result {
                    let path = out.join("summary.txt");
                    let mut text = std::fs::read_to_string(&path).unwrap_or_default();
                    for l in &lines {
                        text.push_str(l);
                        text.push('\n');
                    }
                    if let Err(e) = cosim_io::write_atomic(&path, text.as_bytes()) {
                        tracing::warn!("cannot add the cycle report to summary.txt: {e}");
                    }
                    s.report = lines;
                }
            }
            Err(m) => tracing::warn!("cycle report not written: {m}"),
        }
    }
    for (data, file) in [
        (PlotData::Monitors, csv),
        (PlotData::Cycles, out.join(crate::cycles::FILE)),
    ] {
        let specs: Vec<_> = sc
            .plots
            .iter()
            .filter(|(p, _)| p.data == data)
            .map(|(p, _)| p.clone())
            .collect();
        if specs.is_empty() || !file.exists() {
            continue;
        }
        match crate::plots::write_plots(&file, &specs, out) {
            Ok(files) => tracing::info!(count = files.len(), "plots written"),
            Err(m) => tracing::warn!("plots not written: {m}"),
        }
    }
    result
}

/// The last `n` lines of a participant's log, as a suffix for an error message (what a crashed
/// participant printed is usually the explanation).
fn log_tail(log: &Path, n: usize) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    if lines.is_empty() {
        return String::new();
    }
    let tail = lines[lines.len().saturating_sub(n)..].join("\n  ");
    format!("; last lines of {}:\n  {tail}", log.display())
}

fn cmd(kind: CommandKind) -> Command {
    Command {
        kind: kind as u32,
        ..Command::default()
    }
}

/// Maps a wait failure to the user's message and exit code.
fn wait_error(e: WaitError, procs: &Procs, phase: &str) -> RunError {
    if procs.interrupted {
        return RunError::new(Exit::Interrupted, format!("interrupted {phase}"));
    }
    match e {
        WaitError::Timeout { role, waited } => RunError::new(
            Exit::Hung,
            format!(
                "{role} participant hung {phase}: no answer within {:.1} s",
                waited.as_secs_f64()
            ),
        ),
        WaitError::Died { role, reason } => RunError::new(
            Exit::ParticipantDied,
            format!(
                "{role} participant {reason} {phase}{}",
                log_tail(&procs.logs[role.index()], 6)
            ),
        ),
        WaitError::Transport(e) => {
            RunError::new(Exit::Internal, format!("shared memory error {phase}: {e}"))
        }
    }
}

/// Waits for one status from each of `roles`, watching the processes and Ctrl-C.
fn wait_for(
    coord: &mut Coordinator,
    procs: &mut Procs,
    roles: &[Role],
    timeout: Duration,
    phase: &str,
) -> Result<Vec<Received>, RunError> {
    let r = coord.wait(roles, timeout, &mut |role| procs.watch(role));
    r.map_err(|e| wait_error(e, procs, phase))
}

/// Checks that a status is of the expected kind (and step); a Failed becomes the run's error.
fn expect(r: &Received, kind: StatusKind, step: Option<u64>, phase: &str) -> Result<(), RunError> {
    let s = &r.status;
    if s.kind == StatusKind::Failed as u32 {
        let code = FailCode::from_u32(s.code);
        let exit = match code {
            FailCode::WrongStep | FailCode::VersionMismatch | FailCode::Protocol => Exit::Protocol,
            FailCode::Config => Exit::BadScenario,
            _ => Exit::ParticipantFailed,
        };
        return Err(RunError::new(
            exit,
            format!(
                "{} participant failed {phase} ({}): {}",
                r.role,
                code.as_str(),
                s.message()
            ),
        ));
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

fn drive(
    sc: &Scenario,
    opts: &RunOptions,
    coord: &mut Coordinator,
    procs: &mut Procs,
) -> Result<Summary, RunError> {
    let setup_timeout = Duration::from_secs_f64(sc.setup_timeout);
    let step_timeout = Duration::from_secs_f64(sc.step_timeout);

    // Hello from both: versions must match.
    let phase = "while starting";
    let hellos = wait_for(coord, procs, &Role::ALL, setup_timeout, phase)?;
    for h in &hellos {
        expect(h, StatusKind::Hello, None, phase)?;
        if h.status.protocol_version != PROTOCOL_VERSION {
            return Err(RunError::new(
                Exit::Protocol,
                format!(
                    "{} participant ({} {}) speaks protocol version {}, this orchestrator speaks version {PROTOCOL_VERSION}",
                    h.role,
                    h.status.name(),
                    h.status.version(),
                    h.status.protocol_version
                ),
            ));
        }
        tracing::info!(role = %h.role, solver = %h.status.name(), version = %h.status.version(), pid = h.status.pid, "participant connected");
    }

    // Setup: FEM first (it publishes the interface), then DEM (which reads it).
    let mut setup = cmd(CommandKind::Setup);
    setup.protocol_version = PROTOCOL_VERSION;
    setup.scheme = sc.scheme as u32;
    if let Some(r) = &opts.resume {
        setup.step = r.step;
        setup.time = r.time;
        setup
            .set_path(&r.dir.to_string_lossy())
            .map_err(|e| RunError::new(Exit::Internal, e.to_string()))?;
    }
    let first = opts.resume.as_ref().map_or(0, |r| r.step);
    let mut critical = [f64::INFINITY; 2];
    let mut monitor_names: [Vec<String>; 2] = Default::default();
    for role in [Role::Fem, Role::Dem] {
        let phase = "during setup";
        coord.send(role, setup).map_err(|e| {
            RunError::new(Exit::Internal, format!("cannot send Setup to {role}: {e}"))
        })?;
        // Setup can take minutes (a DEM depositing its ballast bed): say where its progress shows.
        tracing::info!(%role, log = %procs.logs[role.index()].display(), "participant setting up (progress in its log)");
        let r = wait_for(coord, procs, &[role], setup_timeout, phase)?;
        expect(&r[0], StatusKind::Ready, None, phase)?;
        critical[role.index()] = r[0].status.critical_dt;
        let names = r[0].status.message();
        monitor_names[role.index()] = names
            .split(',')
            .filter(|s| !s.is_empty())
            .map(|s| format!("{role}.{s}"))
            .collect();
        tracing::info!(%role, critical_dt = r[0].status.critical_dt, "participant ready");
    }

    let dt = choose_dt(sc, opts.resume.as_ref().map(|r| r.dt), critical)?;
    let steps = match sc.length {
        Length::Steps(n) => n,
        Length::Duration(d) => (d / dt).ceil().max(1.0) as u64,
    };
    tracing::info!(dt, steps, scheme = ?sc.scheme, "running");

    let mut header: Vec<&str> = vec!["step", "time"];
    header.extend(monitor_names.iter().flatten().map(String::as_str));
    let columns: Vec<String> = header.iter().map(|h| h.to_string()).collect();
    let bad = |line: usize, m: String| {
        RunError::new(
            Exit::BadScenario,
            format!("{}:{line}: {m}", sc.path.display()),
        )
    };
    if let Some((c, line)) = &sc.cycles {
        c.check(&columns).map_err(|m| bad(*line, m))?;
    }
    for (plot, line) in &sc.plots {
        let available = match (plot.data, &sc.cycles) {
            (PlotData::Monitors, _) => columns.clone(),
            (PlotData::Cycles, Some((c, _))) => c.header(),
            (PlotData::Cycles, None) => {
                return Err(bad(
                    *line,
                    format!(
                        "plot '{}': data = \"cycles\" needs a [cycles] table",
                        plot.file
                    ),
                ));
            }
        };
        plot.check(&available).map_err(|m| {
            RunError::new(
                Exit::BadScenario,
                format!("{}:{line}: {m}", sc.path.display()),
            )
        })?;
    }
    let csv_path = opts.out.join("monitors.csv");
    let mut csv = match first {
        0 => CsvSeries::create(&csv_path, &header),
        // Drop the rows the interrupted run wrote after its checkpoint, then append.
        _ => CsvSeries::resume(&csv_path, &header, 0, |n| n < first as f64),
    }
    .map_err(|e| RunError::new(Exit::Internal, e.to_string()))?;

    let bar = if opts.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(steps);
        b.set_position(first);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} steps, {per_sec}, ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };

    let start = Instant::now();
    let mut row = Vec::with_capacity(header.len());
    let plan = CheckpointPlan {
        out: &opts.out,
        dt,
        scheme: sc.scheme,
        timeout: step_timeout,
    };
    let mut done_steps = first;
    for n in first..steps {
        if signals::interrupted() {
            procs.interrupted = true;
            break;
        }
        let mut step = cmd(CommandKind::Step);
        step.step = n;
        step.time = n as f64 * dt;
        step.dt = dt;
        let last = n + 1 == steps;
        if last || (sc.output_interval > 0 && (n + 1) % sc.output_interval == 0) {
            step.flags |= FLAG_OUTPUT;
        }
        let phase = format!("at step {n}");
        let send = |coord: &Coordinator, role: Role| {
            coord.send(role, step).map_err(|e| {
                RunError::new(
                    Exit::Internal,
                    format!("cannot send step {n} to {role}: {e}"),
                )
            })
        };
        let mut statuses = Vec::with_capacity(2);
        match sc.scheme {
            Scheme::Serial => {
                for role in Role::ALL {
                    send(coord, role)?;
                    let r = wait_for(coord, procs, &[role], step_timeout, &phase)?;
                    expect(&r[0], StatusKind::Done, Some(n), &phase)?;
                    statuses.extend(r);
                }
            }
            Scheme::Parallel => {
                send(coord, Role::Dem)?;
                send(coord, Role::Fem)?;
                let r = wait_for(coord, procs, &Role::ALL, step_timeout, &phase)?;
                for s in &r {
                    expect(s, StatusKind::Done, Some(n), &phase)?;
                }
                statuses.extend(r);
            }
        }
        statuses.sort_by_key(|r| r.role);
        row.clear();
        row.push(n as f64);
        row.push((n + 1) as f64 * dt);
        for (r, names) in statuses.iter().zip(&monitor_names) {
            let m = r.status.monitors();
            row.extend((0..names.len()).map(|i| m.get(i).copied().unwrap_or(f64::NAN)));
        }
        csv.row(&row)
            .map_err(|e| RunError::new(Exit::Internal, e.to_string()))?;
        done_steps = n + 1;
        bar.set_position(done_steps);

        if sc.checkpoint_interval > 0 && done_steps.is_multiple_of(sc.checkpoint_interval) && !last
        {
            plan.write(coord, procs, done_steps)?;
        }
    }
    bar.finish_and_clear();
    if procs.interrupted && done_steps > first {
        // Ctrl-C: keep the work done so far resumable. A participant that cannot checkpoint
        // (e.g. reports Unsupported) does not spoil the orderly stop.
        procs.stopping = true;
        if let Err(e) = plan.write(coord, procs, done_steps) {
            tracing::warn!("no checkpoint at interrupt: {}", e.message);
        }
    }

    // Stop: both finish their outputs and acknowledge.
    let phase = "while stopping";
    for role in Role::ALL {
        coord.send(role, cmd(CommandKind::Stop)).map_err(|e| {
            RunError::new(Exit::Internal, format!("cannot send Stop to {role}: {e}"))
        })?;
    }
    let interrupted = procs.interrupted;
    procs.interrupted = false;
    procs.stopping = true;
    let r = wait_for(coord, procs, &Role::ALL, setup_timeout, phase)?;
    for s in &r {
        expect(s, StatusKind::Stopped, None, phase)?;
    }
    let summary = Summary {
        steps: done_steps,
        dt,
        simulated: done_steps as f64 * dt,
        wall: start.elapsed(),
        report: Vec::new(),
    };
    let text = format!(
        "steps = {}\ndt = {:e}\nsimulated_time = {:e}\nwall_time_s = {:.3}\nsteps_per_second = {:.1}\ninterrupted = {interrupted}\n",
        summary.steps,
        summary.dt,
        summary.simulated,
        summary.wall.as_secs_f64(),
        summary.steps as f64 / summary.wall.as_secs_f64().max(1e-9),
    );
    cosim_io::write_atomic(&opts.out.join("summary.txt"), text.as_bytes())
        .map_err(|e| RunError::new(Exit::Internal, format!("cannot write summary.txt: {e}")))?;
    if interrupted {
        return Err(RunError::new(
            Exit::Interrupted,
            format!("interrupted after {done_steps} steps; outputs are complete up to there"),
        ));
    }
    Ok(summary)
}

/// Where and how coupled checkpoints are written.
struct CheckpointPlan<'a> {
    out: &'a Path,
    dt: f64,
    scheme: Scheme,
    timeout: Duration,
}

impl CheckpointPlan<'_> {
    /// Asks both participants for a checkpoint of `steps` completed steps, in
    /// `checkpoints/step-<steps>`; the folder is renamed into place only when both are done and
    /// the metadata is written.
    fn write(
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
}

/// The scenario's dt (refused if above a participant's critical step), or the automatic one.
fn choose_dt(sc: &Scenario, resumed: Option<f64>, critical: [f64; 2]) -> Result<f64, RunError> {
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
