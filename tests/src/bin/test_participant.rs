//! TEST-ONLY participant. It speaks the real protocol but computes no physics: it exchanges
//! arrays with known content (see `e2e_tests::test_kinematics` / `test_force`), checks every
//! value it receives, logs the begin and end of each step with a monotonic clock (so tests can
//! prove the order of the schemes), and can inject faults on request from its scenario table:
//!
//! ```toml
//! [dem]   # or [fem]
//! command = ["path/to/test-participant"]
//! nodes = 10          # interface nodes (FEM side; the DEM gets them from the FEM)
//! work_us = 0         # pretend to compute for this long per step
//! crash_at = 5        # abort() at this step (SIGABRT)
//! exit_at = 5         # exit(0) at this step, without telling anybody
//! hang_at = 5         # sleep forever at this step
//! fail_at = 5         # report Failed at this step
//! wrong_tag_at = 5    # publish this step's data tagged with step + 1
//! nan_at = 5          # publish a NaN at this step
//! announce_version = 999  # announce another protocol version in Hello
//! refuse_checkpoint = true  # answer every Checkpoint with Failed{Unsupported} and go on
//! exit_after_refusing = true  # with refuse_checkpoint: exit 1 at the next Stop, unanswered
//! cannot_checkpoint = true  # announce in Ready that it cannot checkpoint (and refuse if asked)
//! fail_after_ready = true   # FEM: send Ready, then at once Failed{Internal}, and exit 1 (as an
//!                           # outside developer's participant did), without publishing kinematics
//! critical_dt = 1e-3  # reported critical step (default: unlimited)
//! verify = true       # fill and check array contents, log the order (false: bare handshake, for benchmarks)
//! constant_force = [0.0, 0.0, -10.0]  # DEM: push every FEM node with this force, log kinematics.csv
//! ramp_steps = 100    # DEM: ramp that force from zero at step 0 to full at step 100
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Parser;
use e2e_tests::{monotonic_ns, reference_node, test_force, test_kinematics};
use protocol::participant::Announce;
use protocol::participant::cli::{Mode, ParticipantArgs};
use protocol::participant::driver::{
    self, DemRunning, DemSetup, DemSolver, FemRunning, FemSetup, FemSolver, Running, SetupInfo,
    SolverError, StepInfo,
};
use protocol::{FailCode, Role, RunId, Scheme, Transport};

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    p: ParticipantArgs,
}

#[derive(Debug, Default, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    #[allow(dead_code)]
    command: Option<Vec<String>>,
    nodes: Option<usize>,
    work_us: Option<u64>,
    crash_at: Option<u64>,
    exit_at: Option<u64>,
    hang_at: Option<u64>,
    fail_at: Option<u64>,
    wrong_tag_at: Option<u64>,
    nan_at: Option<u64>,
    announce_version: Option<u32>,
    /// Answer every Checkpoint with Failed{Unsupported} (and go on), as a participant that cannot
    /// checkpoint does.
    refuse_checkpoint: Option<bool>,
    /// Announce in Ready that it cannot checkpoint (PROTOCOL.md capability bit 1), and refuse
    /// any Checkpoint that comes all the same as `refuse_checkpoint` does.
    cannot_checkpoint: Option<bool>,
    /// With `refuse_checkpoint`: after a refusal, exit 1 at Stop without answering it (as a
    /// participant that exits after any Failed would be gone by then).
    exit_after_refusing: Option<bool>,
    /// FEM: Ready, then at once Failed{Internal} and exit 1, without any kinematics.
    fail_after_ready: Option<bool>,
    critical_dt: Option<f64>,
    /// Fill and check the arrays (default true); false measures the bare handshake.
    verify: Option<bool>,
    /// DEM only: instead of the test pattern, apply this force (N) to every interface node at
    /// every step, and record the received kinematics in `kinematics.csv` (a load source for
    /// testing real FEM participants).
    constant_force: Option<[f64; 3]>,
    /// DEM with `constant_force`: ramp the force linearly from zero at step 0 to its full value at
    /// this step (a load history that starts from zero, so that FEM codes with different
    /// conventions for the first step from rest can be compared).
    ramp_steps: Option<u64>,
}

/// The scenario as this participant sees it: only its own table is typed.
#[derive(serde::Deserialize)]
struct File {
    dem: Option<toml::Value>,
    fem: Option<toml::Value>,
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("test-participant: {e:#}");
        std::process::exit(1);
    }
}

fn real_main() -> anyhow::Result<()> {
    let args = Args::parse().p;
    let role = args.role.context("--role is required")?;
    let mode = args.mode(role).map_err(anyhow::Error::msg)?;
    let config = match &mode {
        Mode::Check { config } | Mode::Run { config, .. } => config.clone(),
    };
    let text = std::fs::read_to_string(&config)
        .with_context(|| format!("reading {}", config.display()))?;
    let file: File =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", config.display()))?;
    let own = match role {
        Role::Dem => file.dem,
        Role::Fem => file.fem,
    };
    let table: Table = match own {
        Some(v) => v
            .try_into()
            .map_err(|e| anyhow::anyhow!("{}: [{role}]: {e}", config.display()))?,
        None => Table::default(),
    };
    if table.nodes == Some(0) {
        bail!("{}: [{role}] nodes must be at least 1", config.display());
    }
    let Mode::Run {
        run,
        out,
        transport,
        ..
    } = mode
    else {
        return Ok(());
    };
    std::fs::create_dir_all(&out)?;
    std::fs::write(out.join("pid"), std::process::id().to_string())?;
    let mut announce = Announce::new("test-participant", env!("CARGO_PKG_VERSION"));
    if let Some(v) = table.announce_version {
        announce.protocol_version = v;
    }
    let log = std::fs::File::create(out.join("order.log"))?;
    let mut t = Test {
        role,
        table,
        log,
        out,
        step: 0,
        nodes: 0,
        checksum: 0.0,
        scheme: Scheme::Serial,
        first: 0,
        level: 0,
        held: None,
    };
    let r = match role {
        Role::Dem if t.table.wrong_tag_at.is_some() => {
            return dem_with_wrong_tag(&run, &transport, &announce, &mut t);
        }
        Role::Fem if t.table.fail_after_ready == Some(true) => {
            return fem_failing_after_ready(&run, &transport, &announce, &t);
        }
        Role::Dem => driver::run_dem(&run, &transport, &announce, &mut Unset(Some(t))),
        Role::Fem => driver::run_fem(&run, &transport, &announce, &mut Unset(Some(t))),
    };
    r.map_err(|e| anyhow::anyhow!("{e}"))
}

/// The test interface's triangles over `n` nodes: a strip (i, i + 1, i + 2).
fn test_triangles(n: usize) -> Vec<[u32; 3]> {
    (0..n.saturating_sub(2))
        .map(|i| [i as u32, i as u32 + 1, i as u32 + 2])
        .collect()
}

/// A FEM that drives the low-level API itself: at Setup it publishes the interface and answers
/// Ready, then reports Failed{Internal} unasked and exits 1 without publishing the kinematics the
/// DEM's first step needs. The orchestrator first hears of the DEM's missing data; its report
/// must still name this failure first.
fn fem_failing_after_ready(
    run: &RunId,
    transport: &Transport,
    announce: &Announce,
    t: &Test,
) -> anyhow::Result<()> {
    use protocol::CommandKind;
    use protocol::participant::Participant;
    let mut p = Participant::connect_on(run, Role::Fem, transport)?;
    let mut link = protocol::participant::links::FemLink::new(&p)?;
    p.hello(announce)?;
    let c = p.next_command()?;
    if CommandKind::from_u32(c.kind) != Some(CommandKind::Setup) {
        bail!("expected Setup, got command kind {}", c.kind);
    }
    let n = t.table.nodes.unwrap_or(10);
    let nodes: Vec<[f64; 3]> = (0..n).map(reference_node).collect();
    link.publish_interface(&nodes, &test_triangles(n))?;
    p.ready(f64::INFINITY, &["checksum".to_string()], 0)?;
    p.failed(
        c.step,
        FailCode::Internal,
        "injected internal failure right after Ready",
    )?;
    std::process::exit(1);
}

/// A DEM that drives the low-level API itself (as a foreign participant would) so that it can
/// tag its forces of step `wrong_tag_at` with the next step; content matches the wrong tag,
/// so only the receiver's header check can catch it.
fn dem_with_wrong_tag(
    run: &RunId,
    transport: &Transport,
    announce: &Announce,
    t: &mut Test,
) -> anyhow::Result<()> {
    use protocol::participant::Participant;
    use protocol::{CommandKind, FLAG_OUTPUT};
    let mut p = Participant::connect_on(run, Role::Dem, transport)?;
    let mut link = protocol::participant::links::DemLink::new(&p)?;
    p.hello(announce)?;
    loop {
        let c = p.next_command()?;
        match CommandKind::from_u32(c.kind) {
            Some(CommandKind::Setup) => {
                let iface = link.receive_interface()?;
                t.nodes = iface.nodes.len();
                p.ready(f64::INFINITY, &["checksum".to_string()], 0)?;
            }
            Some(CommandKind::Step) => {
                let s = StepInfo {
                    step: c.step,
                    time: c.time,
                    dt: c.dt,
                    output: c.flags & FLAG_OUTPUT != 0,
                    substep: 0,
                    substeps: c.substeps,
                };
                drop(link.receive_kinematics(s.step)?);
                let tag = if t.table.wrong_tag_at == Some(s.step) {
                    s.step + 1
                } else {
                    s.step
                };
                link.publish_forces(tag, s.time, |o| {
                    for (i, v) in o.iter_mut().enumerate() {
                        v.v = test_force(tag, i);
                    }
                })?;
                p.done(s.step, &[0.0])?;
            }
            Some(CommandKind::Checkpoint) => p.done(c.step, &[])?,
            _ => {
                p.stopped(c.step)?;
                return Ok(());
            }
        }
    }
}

/// The participant before Setup; Setup hands its [`Test`] over as the running solver.
struct Unset(Option<Test>);

impl Unset {
    fn take(&mut self) -> Result<Test, SolverError> {
        self.0
            .take()
            .ok_or_else(|| SolverError::new(FailCode::Protocol, "second Setup"))
    }
}

struct Test {
    role: Role,
    table: Table,
    log: std::fs::File,
    out: PathBuf,
    step: u64,
    nodes: usize,
    checksum: f64,
    scheme: Scheme,
    first: u64,
    /// Time level of the FEM state: the first step at setup, n + 1 after step n.
    level: u64,
    /// FEM: the step whose forces were taken in before a checkpoint (parallel scheme).
    held: Option<u64>,
}

impl Test {
    fn begin(&mut self, s: &StepInfo) -> Result<(), SolverError> {
        self.step = s.step;
        // The order log is for the tests of the handshake's order; a bare benchmark
        // participant (verify = false) writes nothing per step.
        if self.verify() {
            let _ = writeln!(self.log, "begin {} {}", s.step, monotonic_ns());
        }
        let at = |x: Option<u64>| x == Some(s.step);
        if at(self.table.crash_at) {
            std::process::abort();
        }
        if at(self.table.exit_at) {
            std::process::exit(0);
        }
        if at(self.table.hang_at) {
            loop {
                std::thread::sleep(std::time::Duration::from_secs(3600));
            }
        }
        if at(self.table.fail_at) {
            return Err(SolverError::new(
                FailCode::Solver,
                format!("injected failure at step {}", s.step),
            ));
        }
        if let Some(us) = self.table.work_us {
            std::thread::sleep(std::time::Duration::from_micros(us));
        }
        Ok(())
    }

    fn end(&mut self, s: &StepInfo) {
        if self.verify() {
            let _ = writeln!(self.log, "end {} {}", s.step, monotonic_ns());
        }
    }

    fn verify(&self) -> bool {
        self.table.verify.unwrap_or(true)
    }

    fn poison(&self) -> bool {
        self.table.nan_at == Some(self.step)
    }

    fn mismatch(
        what: &str,
        step: u64,
        i: usize,
        got: impl std::fmt::Debug,
        want: impl std::fmt::Debug,
    ) -> SolverError {
        SolverError::new(
            FailCode::Solver,
            format!(
                "{what} content mismatch at step {step}, node {i}: got {got:?}, expected {want:?}"
            ),
        )
    }

    /// Restores the checksum written by [`Test::checkpoint_file`], so that a resumed run's
    /// monitors continue exactly.
    fn restore(&mut self, info: &SetupInfo, role: &str) -> Result<(), SolverError> {
        let Some(dir) = &info.restore_from else {
            return Ok(());
        };
        let path = dir.join(format!("{role}.ckpt"));
        let text = std::fs::read_to_string(&path)
            .map_err(|e| SolverError::new(FailCode::Setup, format!("{}: {e}", path.display())))?;
        let mut it = text.split_whitespace();
        let step: u64 = it.next().and_then(|v| v.parse().ok()).unwrap_or(u64::MAX);
        if step != info.first_step {
            return Err(SolverError::new(
                FailCode::Setup,
                format!(
                    "{} holds step {step}, resuming at {}",
                    path.display(),
                    info.first_step
                ),
            ));
        }
        self.checksum = it.next().and_then(|v| v.parse().ok()).unwrap_or(f64::NAN);
        Ok(())
    }

    fn checkpoint_file(&self, dir: &Path, role: &str, step: u64) -> Result<(), SolverError> {
        std::fs::write(
            dir.join(format!("{role}.ckpt")),
            format!("{step} {:?}", self.checksum),
        )
        .map_err(|e| {
            SolverError::new(
                FailCode::Io,
                format!("cannot write checkpoint in {}: {e}", dir.display()),
            )
        })
    }
}

impl Running for Test {
    fn monitors(&self) -> Vec<f64> {
        match self.role {
            Role::Fem => vec![self.checksum, self.step as f64],
            Role::Dem => vec![self.checksum],
        }
    }

    fn checkpoint(&mut self, step: u64, dir: &Path) -> Result<(), SolverError> {
        if self.table.refuse_checkpoint == Some(true) || self.table.cannot_checkpoint == Some(true)
        {
            // One line per refusal, so that tests can count the Checkpoint commands.
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(self.out.join("refused.log"))
                .map_err(|e| SolverError::new(FailCode::Io, e.to_string()))?;
            let _ = writeln!(f, "{step}");
            return Err(SolverError::new(
                FailCode::Unsupported,
                format!("this test participant cannot checkpoint (asked for {step} steps)"),
            ));
        }
        self.checkpoint_file(dir, self.role.as_str(), step)
    }

    fn finish(&mut self) -> Result<(), SolverError> {
        if self.table.exit_after_refusing == Some(true) && self.out.join("refused.log").exists() {
            // Gone after its refusal: it answers no Stop (the driver cannot exit between its
            // Failed and the next command, so the exit comes with that command).
            std::process::exit(1);
        }
        std::fs::write(self.out.join("finished"), "ok")
            .map_err(|e| SolverError::new(FailCode::Io, e.to_string()))
    }
}

impl FemSolver for Unset {
    type Running = Test;

    fn setup(&mut self, info: &SetupInfo) -> Result<(FemSetup, Test), SolverError> {
        let mut t = self.take()?;
        t.nodes = t.table.nodes.unwrap_or(10);
        t.step = info.first_step;
        t.scheme = info.scheme;
        t.first = info.first_step;
        t.level = info.first_step;
        t.restore(info, "fem")?;
        let nodes: Vec<[f64; 3]> = (0..t.nodes).map(reference_node).collect();
        let triangles = test_triangles(t.nodes);
        let setup = FemSetup {
            nodes,
            triangles,
            critical_dt: t.table.critical_dt.unwrap_or(f64::INFINITY),
            monitor_names: vec!["checksum".into(), "step".into()],
            can_checkpoint: t.table.cannot_checkpoint != Some(true),
        };
        Ok((setup, t))
    }
}

impl Test {
    /// Checks the forces of DEM step `n` (received for FEM step `step`) and adds them to the
    /// checksum, in node order.
    fn take_forces(&mut self, n: u64, step: u64, f: &[[f64; 3]]) -> Result<(), SolverError> {
        if !self.verify() {
            return Ok(());
        }
        for (i, v) in f.iter().enumerate() {
            let want = test_force(n, i);
            if *v != want {
                return Err(Self::mismatch("forces", step, i, v, want));
            }
            // Not the plain sum: the test forces' components cancel (n + i - n - i), and a
            // checksum blind to the forces could not tell whether a step's load was applied.
            self.checksum += v[0] - v[2];
        }
        Ok(())
    }
}

impl FemRunning for Test {
    fn hold_forces(&mut self, forces: &[[f64; 3]]) -> Result<(), SolverError> {
        // Taken in before the checkpoint after `level` steps: those of DEM step level - 1.
        let n = self.level.checked_sub(1).ok_or_else(|| {
            SolverError::new(FailCode::Protocol, "forces held before the first step")
        })?;
        self.take_forces(n, self.level, forces)?;
        self.held = Some(n);
        Ok(())
    }

    fn kinematics(&self, out: &mut [[[f64; 3]; 2]]) {
        // After step n the FEM is at time level n + 1 (at setup: first).
        let k = self.level;
        if !self.verify() {
            return;
        }
        for (i, o) in out.iter_mut().enumerate() {
            let (x, v) = test_kinematics(k, i);
            *o = [x, v];
        }
        if self.poison() {
            out[0][0][0] = f64::NAN;
        }
    }

    fn step(&mut self, s: &StepInfo, forces: Option<&[[f64; 3]]>) -> Result<(), SolverError> {
        self.begin(s)?;
        let expect_from = match self.scheme {
            Scheme::Serial => Some(s.step),
            Scheme::Parallel if s.step > self.first => Some(s.step - 1),
            Scheme::Parallel => None,
        };
        match (forces, expect_from) {
            (Some(_), Some(_)) if !self.verify() => {}
            (Some(f), Some(n)) => self.take_forces(n, s.step, f)?,
            (None, Some(n)) if self.held == Some(n) => {}
            (None, None) => {}
            (got, want) => {
                return Err(SolverError::new(
                    FailCode::Protocol,
                    format!(
                        "step {}: forces present = {}, expected from step {want:?}",
                        s.step,
                        got.is_some()
                    ),
                ));
            }
        }
        self.checksum += 1.0;
        self.level = s.step + 1;
        self.end(s);
        Ok(())
    }
}

impl DemSolver for Unset {
    type Running = Test;

    fn setup(
        &mut self,
        info: &SetupInfo,
        interface: &protocol::participant::Interface,
    ) -> Result<(DemSetup, Test), SolverError> {
        let mut t = self.take()?;
        t.nodes = interface.nodes.len();
        t.step = info.first_step;
        t.restore(info, "dem")?;
        let pattern = t.verify() && t.table.constant_force.is_none();
        for (i, n) in interface
            .nodes
            .iter()
            .enumerate()
            .take(if pattern { usize::MAX } else { 0 })
        {
            if *n != reference_node(i) {
                return Err(Test::mismatch("interface", 0, i, n, reference_node(i)));
            }
        }
        if pattern && interface.triangles != test_triangles(t.nodes) {
            return Err(SolverError::new(
                FailCode::Setup,
                "interface triangles differ from the test pattern",
            ));
        }
        let setup = DemSetup {
            critical_dt: t.table.critical_dt.unwrap_or(f64::INFINITY),
            monitor_names: vec!["checksum".into()],
            can_checkpoint: t.table.cannot_checkpoint != Some(true),
        };
        Ok((setup, t))
    }
}

impl DemRunning for Test {
    fn step(&mut self, s: &StepInfo, kinematics: &[[[f64; 3]; 2]]) -> Result<(), SolverError> {
        self.begin(s)?;
        if self.table.constant_force.is_some() {
            // A load source for a real FEM: record what it does, check nothing but the protocol's checks.
            let mut line = format!("{},{}", s.step, s.time);
            for [x, v] in kinematics {
                for v in x.iter().chain(v) {
                    line.push_str(&format!(",{v:?}"));
                }
            }
            let path = self.out.join("kinematics.csv");
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .map_err(|e| SolverError::new(FailCode::Io, format!("{}: {e}", path.display())))?;
            let _ = writeln!(f, "{line}");
            self.end(s);
            return Ok(());
        }
        for (i, k) in kinematics
            .iter()
            .enumerate()
            .take(if self.verify() { usize::MAX } else { 0 })
        {
            let (x, v) = test_kinematics(s.step, i);
            if k[0] != x || k[1] != v {
                return Err(Self::mismatch(
                    "kinematics",
                    s.step,
                    i,
                    (k[0], k[1]),
                    (x, v),
                ));
            }
            self.checksum += x[0] + v[2];
        }
        self.end(s);
        Ok(())
    }

    fn forces(&self, out: &mut [[f64; 3]]) -> Result<(), SolverError> {
        if let Some(f) = self.table.constant_force {
            let s = match self.table.ramp_steps {
                Some(r) if r > 0 => (self.step as f64 / r as f64).min(1.0),
                _ => 1.0,
            };
            out.iter_mut().for_each(|o| *o = f.map(|c| c * s));
            return Ok(());
        }
        if !self.verify() {
            return Ok(());
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o = test_force(self.step, i);
        }
        if self.poison() {
            out[0][1] = f64::NAN;
        }
        Ok(())
    }
}
