//! The complete participant loop, one for both roles: the solver implements [`FemSolver`] or
//! [`DemSolver`] (its configuration), whose setup returns the running solver ([`FemRunning`],
//! [`DemRunning`]); [`run_fem`] / [`run_dem`] do the handshake, the data exchange in the order of
//! [`crate::scheme`], checkpoints, stop, and failure reporting.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::participant::connection::{Announce, Awaited, Participant};
use crate::participant::links::{DemLink, FemLink, Interface};
use crate::scheme;
use crate::transport::Transport;
use crate::{
    CAP_AHEAD, CAP_NO_CHECKPOINT, Command, CommandKind, Error, FLAG_AHEAD, FLAG_OUTPUT,
    FLAG_REPORT, FailCode, Kinematics, PROTOCOL_VERSION, Role, RunId, Scheme, Vec3,
};

/// What Setup tells a participant.
#[derive(Debug, Clone)]
pub struct SetupInfo {
    pub run: RunId,
    pub scheme: Scheme,
    /// Index of the first step of this run (0, or the checkpoint's step when resuming).
    pub first_step: u64,
    /// Simulated time of the first step (s).
    pub start_time: f64,
    /// Checkpoint folder to restore from, if resuming.
    pub restore_from: Option<PathBuf>,
}

/// One step a solver takes: a sub-step of the coupling window of a Step command (the whole
/// window when it has one sub-step, as by default).
#[derive(Debug, Clone, Copy)]
pub struct StepInfo {
    /// n: the window advances from t_n to t_{n+1}.
    pub step: u64,
    /// Start of this (sub-)step (s): t_n for the first.
    pub time: f64,
    /// Length of this (sub-)step (s): the window's length over `substeps`.
    pub dt: f64,
    /// Write output files for the state after this step (only ever on the window's last
    /// sub-step).
    pub output: bool,
    /// Which sub-step of the window this is, from 0.
    pub substep: u32,
    /// How many equal sub-steps the window has (1 without sub-cycling).
    pub substeps: u32,
}

impl StepInfo {
    /// Whether this step ends the window (its last sub-step): the state after it is the one
    /// the window's Done, monitors and outputs report.
    pub fn ends_window(&self) -> bool {
        self.substep + 1 >= self.substeps
    }
}

/// A Step command's window, split into the sub-steps the solver takes.
#[derive(Debug, Clone, Copy)]
struct Window {
    step: u64,
    time: f64,
    length: f64,
    output: bool,
    substeps: u32,
    /// Granted ahead ([`FLAG_AHEAD`]): wait for the peer's data, and wake the peer after
    /// publishing.
    ahead: bool,
    /// Notify the orchestrator after the Done ([`FLAG_REPORT`]; always when not granted ahead).
    report: bool,
}

impl Window {
    /// Sub-step `i` (by [`scheme::substep`]).
    fn substep(&self, i: u32) -> StepInfo {
        let (time, dt) = scheme::substep(self.time, self.length, self.substeps, i);
        StepInfo {
            step: self.step,
            time,
            dt,
            output: self.output && i + 1 == self.substeps,
            substep: i,
            substeps: self.substeps,
        }
    }
}

/// A solver-side failure, reported to the orchestrator as `Failed{code, message}`.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{message}")]
pub struct SolverError {
    pub code: FailCode,
    pub message: String,
}

impl SolverError {
    /// A failure with a code and a message.
    pub fn new(code: FailCode, message: impl Into<String>) -> SolverError {
        SolverError {
            code,
            message: message.into(),
        }
    }
}

/// Writes a participant's part `dir/name` of a coupled checkpoint atomically (a crash while writing
/// leaves any earlier file whole); a failure is an I/O failure that names the path.
pub fn write_checkpoint(
    dir: &std::path::Path,
    name: &str,
    bytes: &[u8],
) -> Result<(), SolverError> {
    let path = dir.join(name);
    cosim_io::write_atomic(&path, bytes).map_err(|e| {
        SolverError::new(
            FailCode::Io,
            format!("cannot write {}: {e}", path.display()),
        )
    })
}

/// Reads a participant's part `dir/name` of a coupled checkpoint (to restore from); a missing or
/// unreadable file is a setup failure that names the path.
pub fn read_checkpoint(dir: &std::path::Path, name: &str) -> Result<Vec<u8>, SolverError> {
    let path = dir.join(name);
    std::fs::read(&path).map_err(|e| {
        SolverError::new(
            FailCode::Setup,
            format!("cannot read {}: {e}", path.display()),
        )
    })
}

impl From<Error> for SolverError {
    fn from(e: Error) -> SolverError {
        SolverError::new(e.fail_code(), e.to_string())
    }
}

/// The FEM interface and limits a FEM solver reports at setup.
#[derive(Debug, Clone)]
pub struct FemSetup {
    /// Reference coordinates of the interface nodes (m).
    pub nodes: Vec<[f64; 3]>,
    /// Interface triangles, indices into `nodes`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Largest stable step (s), own safety included.
    pub critical_dt: f64,
    /// Names of the monitor values [`Running::monitors`] returns.
    pub monitor_names: Vec<String>,
    /// Whether [`Running::checkpoint`] can write checkpoints. False is announced in Ready
    /// ([`crate::CAP_NO_CHECKPOINT`]): the orchestrator then never asks, refuses a scenario that
    /// requires checkpoints, and runs without the periodic ones.
    pub can_checkpoint: bool,
}

/// The limits a DEM solver reports at setup.
#[derive(Debug, Clone)]
pub struct DemSetup {
    /// Largest stable step (s), own safety included.
    pub critical_dt: f64,
    /// Names of the monitor values [`Running::monitors`] returns.
    pub monitor_names: Vec<String>,
    /// Whether [`Running::checkpoint`] can write checkpoints (see [`FemSetup::can_checkpoint`]).
    pub can_checkpoint: bool,
}

/// What a participant reports in Ready.
struct ReadyInfo {
    critical_dt: f64,
    monitor_names: Vec<String>,
    can_checkpoint: bool,
}

/// A FEM solver before Setup: its configuration. Setup builds (or restores) the model and
/// returns the running solver, so that no step can meet an unbuilt model.
pub trait FemSolver {
    type Running: FemRunning;
    /// Builds (or restores) the model; returns its interface and the running solver.
    fn setup(&mut self, info: &SetupInfo) -> Result<(FemSetup, Self::Running), SolverError>;
}

/// A DEM solver before Setup: its configuration.
pub trait DemSolver {
    type Running: DemRunning;
    /// Builds (or restores) the scene with the FEM interface as FEM particles; returns the
    /// running solver.
    fn setup(
        &mut self,
        info: &SetupInfo,
        interface: &Interface,
    ) -> Result<(DemSetup, Self::Running), SolverError>;
}

/// What a running solver of either role does besides its step.
pub trait Running {
    /// Monitor values after the last step.
    fn monitors(&self) -> Vec<f64>;
    /// Writes the complete state after `step` completed steps into `dir`.
    fn checkpoint(&mut self, step: u64, dir: &std::path::Path) -> Result<(), SolverError>;
    /// Called on Stop: finish outputs.
    fn finish(&mut self) -> Result<(), SolverError>;
}

/// A running FEM solver.
pub trait FemRunning: Running {
    /// Interface kinematics `[position (m), velocity (m/s)]` at the current time level, one
    /// entry per interface node, global frame. Writes straight into shared memory: every entry
    /// must be written.
    fn kinematics(&self, out: &mut [[[f64; 3]; 2]]);
    /// Advances one (sub-)step. `forces` (N, on each interface node, global frame) replaces
    /// the held coupling load; `None` (a window's later sub-steps, or the first step of a
    /// parallel run) keeps the held one.
    fn step(&mut self, step: &StepInfo, forces: Option<&[[f64; 3]]>) -> Result<(), SolverError>;
    /// Replaces the held coupling load by `forces` without stepping: in the parallel scheme the
    /// load of the next step is taken in before a checkpoint, so that the checkpoint holds it
    /// ([`crate::scheme::fem_forces_at_checkpoint`]); that step then gets `None`.
    fn hold_forces(&mut self, forces: &[[f64; 3]]) -> Result<(), SolverError>;
}

/// A running DEM solver.
pub trait DemRunning: Running {
    /// Advances one (sub-)step with the FEM particles placed at `kinematics` (`[x, v]` per
    /// interface node, m and m/s, global frame): the received x_n, v_n at a window's first
    /// sub-step, moved on into the window by [`scheme::surface_at`] at the others. Monitors and
    /// output rows belong to the window's last sub-step ([`StepInfo::ends_window`]).
    fn step(&mut self, step: &StepInfo, kinematics: &[[[f64; 3]; 2]]) -> Result<(), SolverError>;
    /// Forces (N, global frame) the stones exerted on each interface node during the last
    /// (sub-)step. Without sub-steps this writes straight into shared memory: every entry must
    /// be written.
    fn forces(&self, out: &mut [[f64; 3]]) -> Result<(), SolverError>;
}

/// Why a participant loop ended without a clean Stop.
#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    /// Reported to the orchestrator as Failed; the participant should exit non-zero.
    #[error("failed at step {step}: {error}")]
    Failed { step: u64, error: SolverError },
    /// The transport itself broke (orchestrator gone, shared memory error); nothing could be reported.
    #[error(transparent)]
    Transport(#[from] Error),
}

/// Runs a FEM participant until Stop: connect, Hello, Setup, the steps, checkpoints.
pub fn run_fem<S: FemSolver>(
    run: &RunId,
    transport: &Transport,
    announce: &Announce,
    solver: &mut S,
) -> Result<(), DriverError> {
    let mut p = Participant::connect_on(run, Role::Fem, transport)?;
    let link = FemLink::new(&p)?;
    p.hello(announce)?;
    run_seat(
        &mut p,
        &mut FemSeat {
            link,
            solver,
            held: None,
        },
    )
}

/// Runs a DEM participant until Stop.
pub fn run_dem<S: DemSolver>(
    run: &RunId,
    transport: &Transport,
    announce: &Announce,
    solver: &mut S,
) -> Result<(), DriverError> {
    let mut p = Participant::connect_on(run, Role::Dem, transport)?;
    let link = DemLink::new(&p)?;
    p.hello(announce)?;
    run_seat(
        &mut p,
        &mut DemSeat {
            link,
            solver,
            moved: Vec::new(),
            sub_forces: Vec::new(),
            sum: Vec::new(),
        },
    )
}

/// The role-specific half of the participant loop: what a role exchanges at Setup and in a step
/// (PROTOCOL.md §4). Everything else — the order of commands, checkpoints, Stop, failures and
/// timing — is [`participant_loop`]'s, the same for both roles.
trait Seat {
    type Running: Running;
    /// The Setup exchange around the solver's setup; returns the running solver and what Ready
    /// reports (critical step, monitor names, whether it can checkpoint).
    fn setup(&mut self, info: &SetupInfo) -> Result<(Self::Running, ReadyInfo), LoopError>;
    /// One window: take the peer's data, step the solver through the window's sub-steps,
    /// publish this role's data. Returns when the solver started and ended (for the timing), or
    /// `None` if a Stop came while waiting for the peer's data (a window granted ahead).
    fn step(
        &mut self,
        p: &mut Participant,
        running: &mut Self::Running,
        info: &SetupInfo,
        w: &Window,
    ) -> Result<Option<Stepped>, LoopError>;
    /// What the role takes in before it writes a checkpoint after `step` completed steps.
    fn before_checkpoint(
        &mut self,
        _running: &mut Self::Running,
        _info: &SetupInfo,
        _step: u64,
    ) -> Result<(), LoopError> {
        Ok(())
    }
}

struct FemSeat<'a, S> {
    link: FemLink,
    solver: &'a mut S,
    /// The step whose forces the solver already holds, taken in at a checkpoint
    /// ([`scheme::fem_forces_at_checkpoint`]).
    held: Option<u64>,
}

impl<S: FemSolver> Seat for FemSeat<'_, S> {
    type Running = S::Running;

    fn setup(&mut self, info: &SetupInfo) -> Result<(S::Running, ReadyInfo), LoopError> {
        let (setup, running) = self.solver.setup(info)?;
        self.link
            .publish_interface(&setup.nodes, &setup.triangles)?;
        self.link
            .publish_kinematics(info.first_step, info.start_time, |o| {
                running.kinematics(Kinematics::as_pairs_mut(o))
            })?;
        let ready = ReadyInfo {
            critical_dt: setup.critical_dt,
            monitor_names: setup.monitor_names,
            can_checkpoint: setup.can_checkpoint,
        };
        Ok((running, ready))
    }

    fn step(
        &mut self,
        p: &mut Participant,
        running: &mut S::Running,
        info: &SetupInfo,
        w: &Window,
    ) -> Result<Option<Stepped>, LoopError> {
        let link = &self.link;
        let mut waited = Duration::ZERO;
        let forces = match scheme::fem_forces_step(info.scheme, w.step, info.first_step) {
            Some(n) if self.held == Some(n) => None,
            Some(n) => match peer_data(
                p,
                w.ahead,
                || link.receive_forces(n),
                || link.try_receive_forces(n),
            )? {
                Some((f, blocked)) => {
                    waited = blocked;
                    Some(f)
                }
                None => return Ok(None),
            },
            None => None,
        };
        let t1 = Instant::now();
        // The window's forces (the DEM's mean over its sub-steps) act unchanged through every
        // sub-step: the first replaces the held load, the others keep it.
        let mut forces_now = forces.as_ref().map(|f| Vec3::as_arrays(f.data()));
        for i in 0..w.substeps {
            running.step(&w.substep(i), forces_now.take())?;
        }
        let t2 = Instant::now();
        drop(forces);
        // The solver writes the kinematics straight into shared memory.
        self.link
            .publish_kinematics(w.step + 1, w.time + w.length, |o| {
                running.kinematics(Kinematics::as_pairs_mut(o))
            })?;
        if w.ahead {
            p.wake_peer()?;
        }
        Ok(Some(Stepped { waited, t1, t2 }))
    }

    fn before_checkpoint(
        &mut self,
        running: &mut S::Running,
        info: &SetupInfo,
        step: u64,
    ) -> Result<(), LoopError> {
        if let Some(n) = scheme::fem_forces_at_checkpoint(info.scheme, step, info.first_step)
            && self.held != Some(n)
        {
            let forces = self.link.receive_forces(n)?;
            running.hold_forces(Vec3::as_arrays(forces.data()))?;
            self.held = Some(n);
        }
        Ok(())
    }
}

struct DemSeat<'a, S> {
    link: DemLink,
    solver: &'a mut S,
    /// With sub-steps: the FEM surface moved into the window, the forces of one sub-step and
    /// their sum over the window.
    moved: Vec<[[f64; 3]; 2]>,
    sub_forces: Vec<[f64; 3]>,
    sum: Vec<[f64; 3]>,
}

impl<S: DemSolver> Seat for DemSeat<'_, S> {
    type Running = S::Running;

    fn setup(&mut self, info: &SetupInfo) -> Result<(S::Running, ReadyInfo), LoopError> {
        let interface = self.link.receive_interface()?;
        let (setup, running) = self.solver.setup(info, &interface)?;
        let ready = ReadyInfo {
            critical_dt: setup.critical_dt,
            monitor_names: setup.monitor_names,
            can_checkpoint: setup.can_checkpoint,
        };
        Ok((running, ready))
    }

    fn step(
        &mut self,
        p: &mut Participant,
        running: &mut S::Running,
        _info: &SetupInfo,
        w: &Window,
    ) -> Result<Option<Stepped>, LoopError> {
        let link = &self.link;
        let k = scheme::dem_kinematics_step(w.step);
        let Some((kin, waited)) = peer_data(
            p,
            w.ahead,
            || link.receive_kinematics(k),
            || link.try_receive_kinematics(k),
        )?
        else {
            return Ok(None);
        };
        let received = Kinematics::as_pairs(kin.data());
        let t1 = Instant::now();
        if w.substeps == 1 {
            running.step(&w.substep(0), received)?;
            let t2 = Instant::now();
            drop(kin);
            // The solver writes the forces straight into shared memory.
            let mut filled = Ok(());
            self.link.publish_forces(w.step, w.time, |o| {
                filled = running.forces(Vec3::as_arrays_mut(o))
            })?;
            filled?;
            if w.ahead {
                p.wake_peer()?;
            }
            return Ok(Some(Stepped { waited, t1, t2 }));
        }
        // Sub-cycling: the surface moves on through the window (scheme::surface_at), and the
        // FEM gets the mean of the sub-steps' forces, so that the impulse it receives over the
        // window is the one the stones gave, Σ F_i·h = mean·window.
        let n = received.len();
        self.sub_forces.resize(n, [0.0; 3]);
        self.sum.clear();
        self.sum.resize(n, [0.0; 3]);
        for i in 0..w.substeps {
            let sub = w.substep(i);
            if i == 0 {
                running.step(&sub, received)?;
            } else {
                let elapsed = sub.time - w.time;
                self.moved.clear();
                self.moved
                    .extend(received.iter().map(|k| scheme::surface_at(k, elapsed)));
                running.step(&sub, &self.moved)?;
            }
            running.forces(&mut self.sub_forces)?;
            for (s, f) in self.sum.iter_mut().zip(&self.sub_forces) {
                for c in 0..3 {
                    s[c] += f[c];
                }
            }
        }
        let t2 = Instant::now();
        drop(kin);
        let k = w.substeps as f64;
        let sum = &self.sum;
        self.link.publish_forces(w.step, w.time, |o| {
            for (o, s) in Vec3::as_arrays_mut(o).iter_mut().zip(sum) {
                *o = s.map(|x| x / k);
            }
        })?;
        if w.ahead {
            p.wake_peer()?;
        }
        Ok(Some(Stepped { waited, t1, t2 }))
    }
}

/// How a window went, for the timing: how long the participant blocked for the peer's data
/// (windows granted ahead), and when the solver started and ended.
struct Stepped {
    waited: Duration,
    t1: Instant,
    t2: Instant,
}

/// The peer's data of a window, with the time blocked for it. A window granted in turn comes
/// after the peer's Done, so the data must be there (`now`, which names what is missing);
/// one granted ahead waits for it (`when_there`) until it is, or until a Stop (`None`).
fn peer_data<T>(
    p: &mut Participant,
    ahead: bool,
    now: impl FnOnce() -> Result<T, Error>,
    when_there: impl FnMut() -> Result<Option<T>, Error>,
) -> Result<Option<(T, Duration)>, LoopError> {
    if !ahead {
        return Ok(Some((now()?, Duration::ZERO)));
    }
    Ok(match p.wait_for_peer(when_there)? {
        Awaited::Data(x, waited) => Some((x, waited)),
        Awaited::Stopped => None,
    })
}

/// Connect-to-Stop for one role: the loop of PROTOCOL.md §4, then the final status.
fn run_seat<S: Seat>(p: &mut Participant, seat: &mut S) -> Result<(), DriverError> {
    let mut st = Loop::default();
    let result = participant_loop(p, seat, &mut st);
    report(p, st.step, result)
}

/// The participant's state diagram: before Setup only Setup (or Stop) is accepted; after it,
/// Steps, Checkpoints and finally Stop.
fn participant_loop<S: Seat>(
    p: &mut Participant,
    seat: &mut S,
    st: &mut Loop,
) -> Result<(), LoopError> {
    let protocol = |m: &str| LoopError::Solver(SolverError::new(FailCode::Protocol, m));
    let (info, mut running) = match timed_next(p, st)?.0 {
        Next::Setup(c) => {
            let info = setup_info(p, &c)?;
            st.step = info.first_step;
            let (running, ready) = seat.setup(&info)?;
            let capabilities = match ready.can_checkpoint {
                true => CAP_AHEAD,
                false => CAP_AHEAD | CAP_NO_CHECKPOINT,
            };
            p.ready(ready.critical_dt, &ready.monitor_names, capabilities)?;
            (info, running)
        }
        Next::Stop => {
            p.stopped(st.step)?;
            return Ok(());
        }
        Next::Step(_) => return Err(protocol("Step before Setup")),
        Next::Checkpoint(..) => return Err(protocol("Checkpoint before Setup")),
    };
    loop {
        let (command, t0) = timed_next(p, st)?;
        match command {
            Next::Setup(_) => return Err(protocol("second Setup")),
            Next::Step(w) => {
                let before = std::mem::replace(&mut st.step, w.step);
                match seat.step(p, &mut running, &info, &w)? {
                    Some(stepped) => {
                        match w.report {
                            true => p.done(w.step, &running.monitors())?,
                            false => p.done_quietly(w.step, &running.monitors())?,
                        }
                        st.timing.add(t0, &stepped);
                    }
                    // Stopped while waiting for the peer: the window was not taken, and the
                    // queued Stop comes next.
                    None => st.step = before,
                }
            }
            Next::Checkpoint(step, dir) => {
                seat.before_checkpoint(&mut running, &info, step)?;
                match running.checkpoint(step, &dir) {
                    Ok(()) => p.done(step, &[])?,
                    // A solver that cannot checkpoint says so and goes on: the orchestrator
                    // decides whether the run can do without (PROTOCOL.md §4, Checkpoint).
                    Err(e) if e.code == FailCode::Unsupported => {
                        tracing::warn!(step, "checkpoint refused: {}", e.message);
                        p.failed(step, e.code, &e.message)?;
                    }
                    Err(e) => return Err(e.into()),
                }
            }
            Next::Stop => {
                st.timing.log(p.role());
                running.finish()?;
                p.stopped(st.step)?;
                return Ok(());
            }
        }
    }
}

#[derive(Default)]
struct Loop {
    step: u64,
    timing: Timing,
}

/// Where a participant's wall time went over its steps; logged at Stop, so that a user sees
/// whether a run is bound by a solver or by the coupling.
#[derive(Default)]
struct Timing {
    steps: u64,
    /// Blocked waiting for the Step commands after the first, or for the peer's data of a
    /// window granted ahead (the other participant and the orchestrator).
    wait: Duration,
    /// In the solver's step.
    solve: Duration,
    /// Taking and publishing the interface data and the Done status.
    exchange: Duration,
}

impl Timing {
    fn log(&self, role: Role) {
        if self.steps == 0 {
            return;
        }
        let per_step = |d: Duration| d.as_secs_f64() * 1e6 / self.steps as f64;
        tracing::info!(
            %role,
            steps = self.steps,
            solve_us = per_step(self.solve),
            exchange_us = per_step(self.exchange),
            wait_us = per_step(self.wait),
            "mean wall time per step"
        );
    }

    /// Adds one step: the command arrived at `t0`, the participant then blocked for the peer's
    /// data for `s.waited`, the solver ran from `s.t1` to `s.t2`, the rest until now was the
    /// exchange.
    fn add(&mut self, t0: Instant, s: &Stepped) {
        self.wait += s.waited;
        self.solve += s.t2 - s.t1;
        self.exchange += (s.t1 - t0).saturating_sub(s.waited) + s.t2.elapsed();
    }
}

/// The next command, with the time waited for it counted when it is a Step other than the first
/// (before the first, a participant waits for the other's setup, e.g. a ballast deposition).
fn timed_next(p: &mut Participant, st: &mut Loop) -> Result<(Next, Instant), LoopError> {
    let t = Instant::now();
    let n = next(p)?;
    let now = Instant::now();
    if matches!(n, Next::Step(_)) {
        if st.timing.steps > 0 {
            st.timing.wait += now - t;
        }
        st.timing.steps += 1;
    }
    Ok((n, now))
}

/// Turns the loop's outcome into the final status: Stopped was already sent on success;
/// a solver error is reported as Failed.
fn report(p: &Participant, step: u64, r: Result<(), LoopError>) -> Result<(), DriverError> {
    match r {
        Ok(()) => Ok(()),
        Err(LoopError::Solver(error)) => {
            tracing::error!(step, code = ?error.code, "{}", error.message);
            p.failed(step, error.code, &error.message)?;
            Err(DriverError::Failed { step, error })
        }
        Err(LoopError::Transport(e)) => {
            // Still try to tell the orchestrator, unless it is the orchestrator that is gone.
            if !matches!(e, Error::OrchestratorGone(_)) {
                let _ = p.failed(step, e.fail_code(), &e.to_string());
            }
            Err(DriverError::Transport(e))
        }
    }
}

enum LoopError {
    Solver(SolverError),
    Transport(Error),
}

impl From<SolverError> for LoopError {
    fn from(e: SolverError) -> Self {
        LoopError::Solver(e)
    }
}

impl From<Error> for LoopError {
    fn from(e: Error) -> Self {
        match e {
            // Data errors are the peer's or our fault in the run, not a broken transport.
            Error::Ipc { .. } | Error::OrchestratorGone(_) => LoopError::Transport(e),
            other => LoopError::Solver(other.into()),
        }
    }
}

/// Decodes a Setup command, checking the protocol version.
fn setup_info(p: &Participant, c: &Command) -> Result<SetupInfo, SolverError> {
    if c.protocol_version != PROTOCOL_VERSION {
        return Err(SolverError::new(
            FailCode::VersionMismatch,
            format!(
                "the orchestrator speaks protocol version {}, this {} participant speaks version {}",
                c.protocol_version,
                p.role(),
                PROTOCOL_VERSION
            ),
        ));
    }
    let scheme = crate::Scheme::from_u32(c.scheme).ok_or_else(|| {
        SolverError::new(
            FailCode::Protocol,
            format!("unknown scheme code {}", c.scheme),
        )
    })?;
    let path = c.path();
    Ok(SetupInfo {
        run: p.run().clone(),
        scheme,
        first_step: c.step,
        start_time: c.time,
        restore_from: (!path.is_empty()).then(|| PathBuf::from(path)),
    })
}

/// The window of a Step command; it must have at least one sub-step.
fn window(c: &Command) -> Result<Window, LoopError> {
    if c.substeps == 0 {
        return Err(LoopError::Solver(SolverError::new(
            FailCode::Protocol,
            format!("Step {} has 0 sub-steps (at least 1)", c.step),
        )));
    }
    Ok(Window {
        step: c.step,
        time: c.time,
        length: c.dt,
        output: c.flags & FLAG_OUTPUT != 0,
        substeps: c.substeps,
        ahead: c.flags & FLAG_AHEAD != 0,
        report: c.flags & FLAG_AHEAD == 0 || c.flags & FLAG_REPORT != 0,
    })
}

/// A decoded command.
enum Next {
    Setup(Box<Command>),
    Step(Window),
    Checkpoint(u64, PathBuf),
    Stop,
}

fn next(p: &mut Participant) -> Result<Next, LoopError> {
    let c = p.next_command()?;
    Ok(match CommandKind::from_u32(c.kind) {
        Some(CommandKind::Setup) => Next::Setup(Box::new(c)),
        Some(CommandKind::Step) => Next::Step(window(&c)?),
        Some(CommandKind::Checkpoint) => Next::Checkpoint(c.step, PathBuf::from(c.path())),
        Some(CommandKind::Stop) => Next::Stop,
        // next_command() has already refused unknown kinds.
        None => {
            return Err(LoopError::Solver(SolverError::new(
                FailCode::Protocol,
                "unknown command",
            )));
        }
    })
}
