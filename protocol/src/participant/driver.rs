//! The complete participant loop, one for both roles: the solver implements [`FemSolver`] or
//! [`DemSolver`] (its configuration), whose setup returns the running solver ([`FemRunning`],
//! [`DemRunning`]); [`run_fem`] / [`run_dem`] do the handshake, the data exchange in the order of
//! [`crate::scheme`], checkpoints, stop, and failure reporting.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::participant::connection::{Announce, Participant};
use crate::participant::links::{DemLink, FemLink, Interface};
use crate::scheme;
use crate::{
    Command, CommandKind, Error, FLAG_OUTPUT, FailCode, Kinematics, PROTOCOL_VERSION, Role, RunId,
    Scheme, Vec3,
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

/// One Step command.
#[derive(Debug, Clone, Copy)]
pub struct StepInfo {
    /// n: the step advances from t_n to t_{n+1}.
    pub step: u64,
    /// t_n (s).
    pub time: f64,
    /// t_{n+1} - t_n (s).
    pub dt: f64,
    /// Write output files for the state after this step.
    pub output: bool,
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
}

/// The limits a DEM solver reports at setup.
#[derive(Debug, Clone)]
pub struct DemSetup {
    /// Largest stable step (s), own safety included.
    pub critical_dt: f64,
    /// Names of the monitor values [`Running::monitors`] returns.
    pub monitor_names: Vec<String>,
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
    /// Advances from t_n to t_{n+1}. `forces` (N, on each interface node, global frame) replaces
    /// the held coupling load; `None` (first step of a parallel run) keeps the held one.
    fn step(&mut self, step: &StepInfo, forces: Option<&[[f64; 3]]>) -> Result<(), SolverError>;
    /// Replaces the held coupling load by `forces` without stepping: in the parallel scheme the
    /// load of the next step is taken in before a checkpoint, so that the checkpoint holds it
    /// ([`crate::scheme::fem_forces_at_checkpoint`]); that step then gets `None`.
    fn hold_forces(&mut self, forces: &[[f64; 3]]) -> Result<(), SolverError>;
}

/// A running DEM solver.
pub trait DemRunning: Running {
    /// Advances one step with the FEM particles placed at `kinematics` (`[x_n, v_n]` per
    /// interface node, m and m/s, global frame).
    fn step(&mut self, step: &StepInfo, kinematics: &[[[f64; 3]; 2]]) -> Result<(), SolverError>;
    /// Forces (N, global frame) the stones exerted on each interface node during the last step.
    /// Writes straight into shared memory: every entry must be written.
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
    announce: &Announce,
    solver: &mut S,
) -> Result<(), DriverError> {
    let mut p = Participant::connect(run, Role::Fem)?;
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
    announce: &Announce,
    solver: &mut S,
) -> Result<(), DriverError> {
    let mut p = Participant::connect(run, Role::Dem)?;
    let link = DemLink::new(&p)?;
    p.hello(announce)?;
    run_seat(&mut p, &mut DemSeat { link, solver })
}

/// The role-specific half of the participant loop: what a role exchanges at Setup and in a step
/// (PROTOCOL.md §4). Everything else — the order of commands, checkpoints, Stop, failures and
/// timing — is [`participant_loop`]'s, the same for both roles.
trait Seat {
    type Running: Running;
    /// The Setup exchange around the solver's setup; returns the running solver and what Ready
    /// reports (critical step, monitor names).
    fn setup(&mut self, info: &SetupInfo) -> Result<(Self::Running, f64, Vec<String>), LoopError>;
    /// One step: take the peer's data, step the solver, publish this role's data. Returns when
    /// the solver started and ended (for the timing).
    fn step(
        &mut self,
        running: &mut Self::Running,
        info: &SetupInfo,
        s: &StepInfo,
    ) -> Result<(Instant, Instant), LoopError>;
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

    fn setup(&mut self, info: &SetupInfo) -> Result<(S::Running, f64, Vec<String>), LoopError> {
        let (setup, running) = self.solver.setup(info)?;
        self.link
            .publish_interface(&setup.nodes, &setup.triangles)?;
        self.link
            .publish_kinematics(info.first_step, info.start_time, |o| {
                running.kinematics(Kinematics::as_pairs_mut(o))
            })?;
        Ok((running, setup.critical_dt, setup.monitor_names))
    }

    fn step(
        &mut self,
        running: &mut S::Running,
        info: &SetupInfo,
        s: &StepInfo,
    ) -> Result<(Instant, Instant), LoopError> {
        let forces = match scheme::fem_forces_step(info.scheme, s.step, info.first_step) {
            Some(n) if self.held == Some(n) => None,
            Some(n) => Some(self.link.receive_forces(n)?),
            None => None,
        };
        let t1 = Instant::now();
        running.step(s, forces.as_ref().map(|f| Vec3::as_arrays(f.data())))?;
        let t2 = Instant::now();
        drop(forces);
        // The solver writes the kinematics straight into shared memory.
        self.link
            .publish_kinematics(s.step + 1, s.time + s.dt, |o| {
                running.kinematics(Kinematics::as_pairs_mut(o))
            })?;
        Ok((t1, t2))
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
}

impl<S: DemSolver> Seat for DemSeat<'_, S> {
    type Running = S::Running;

    fn setup(&mut self, info: &SetupInfo) -> Result<(S::Running, f64, Vec<String>), LoopError> {
        let interface = self.link.receive_interface()?;
        let (setup, running) = self.solver.setup(info, &interface)?;
        Ok((running, setup.critical_dt, setup.monitor_names))
    }

    fn step(
        &mut self,
        running: &mut S::Running,
        _info: &SetupInfo,
        s: &StepInfo,
    ) -> Result<(Instant, Instant), LoopError> {
        let (t1, t2) = {
            let kin = self
                .link
                .receive_kinematics(scheme::dem_kinematics_step(s.step))?;
            let t1 = Instant::now();
            running.step(s, Kinematics::as_pairs(kin.data()))?;
            (t1, Instant::now())
        };
        // The solver writes the forces straight into shared memory.
        let mut filled = Ok(());
        self.link.publish_forces(s.step, s.time, |o| {
            filled = running.forces(Vec3::as_arrays_mut(o))
        })?;
        filled?;
        Ok((t1, t2))
    }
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
            let (running, critical_dt, monitor_names) = seat.setup(&info)?;
            p.ready(critical_dt, &monitor_names)?;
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
            Next::Step(s) => {
                st.step = s.step;
                let (t1, t2) = seat.step(&mut running, &info, &s)?;
                p.done(s.step, &running.monitors())?;
                st.timing.add(t0, t1, t2);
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
    /// Blocked waiting for the Step commands after the first (the other participant and the
    /// orchestrator).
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

    /// Adds one step: the command arrived at `t0`, the solver ran from `t1` to `t2`, the rest
    /// until now was the exchange.
    fn add(&mut self, t0: Instant, t1: Instant, t2: Instant) {
        self.solve += t2 - t1;
        self.exchange += (t1 - t0) + t2.elapsed();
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

fn step_info(c: &Command) -> StepInfo {
    StepInfo {
        step: c.step,
        time: c.time,
        dt: c.dt,
        output: c.flags & FLAG_OUTPUT != 0,
    }
}

/// A decoded command.
enum Next {
    Setup(Box<Command>),
    Step(StepInfo),
    Checkpoint(u64, PathBuf),
    Stop,
}

fn next(p: &mut Participant) -> Result<Next, LoopError> {
    let c = p.next_command()?;
    Ok(match CommandKind::from_u32(c.kind) {
        Some(CommandKind::Setup) => Next::Setup(Box::new(c)),
        Some(CommandKind::Step) => Next::Step(step_info(&c)),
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
