//! A solver's side of the handshake: connect to a run, announce itself, wait for commands and
//! report statuses. While it waits it watches the orchestrator's transport node, so a
//! participant whose orchestrator died exits instead of waiting forever.

use std::time::{Duration, Instant};

use crate::transport::{
    self, EventService, Listener, MessageReader, MessageService, MessageWriter, Mode, Node,
    Notifier, PeerId,
};
use crate::{
    Command, Error, FailCode, MAX_MONITORS, PROTOCOL_VERSION, Role, RunId, Status, StatusKind,
};

/// How often a waiting participant checks that the orchestrator is still alive.
const LIVENESS_SLICE: Duration = Duration::from_millis(250);

/// What a participant announces in its Hello.
#[derive(Debug, Clone)]
pub struct Announce {
    /// Solver name, e.g. "fem-server".
    pub solver: String,
    /// Solver version.
    pub version: String,
    /// Protocol version to announce; [`PROTOCOL_VERSION`] except in tests of the version check.
    pub protocol_version: u32,
}

impl Announce {
    /// An announcement of this crate's protocol version.
    pub fn new(solver: &str, version: &str) -> Announce {
        Announce {
            solver: solver.into(),
            version: version.into(),
            protocol_version: PROTOCOL_VERSION,
        }
    }
}

/// A connected participant.
pub struct Participant {
    run: RunId,
    role: Role,
    node: Node,
    control: MessageReader<Command>,
    control_listener: Listener,
    status: MessageWriter<Status>,
    status_notifier: Notifier,
    orchestrator: Option<PeerId>,
    _services: (
        MessageService<Command>,
        EventService,
        MessageService<Status>,
        EventService,
    ),
}

impl Participant {
    /// Opens the run's control and status services for `role`. Does not announce yet: create the
    /// data link ([`crate::participant::links::FemLink::new`] / [`crate::participant::links::DemLink::new`]) first, then
    /// call [`Participant::hello`], so that every subscriber exists before any peer publishes.
    pub fn connect(run: &RunId, role: Role) -> Result<Participant, Error> {
        let node = Node::create(&format!("{role}-{}", run))?;
        let control_svc = node.control_service(&run.control(role), Mode::Open)?;
        let control_ev = node.event_service(&run.control(role), Mode::Open)?;
        let status_svc = node.status_service(&run.status(role), Mode::Open)?;
        let status_ev = node.event_service(&run.status_event(), Mode::Open)?;
        let control = control_svc
            .reader()
            .map_err(|e| e.context("creating control subscriber"))?;
        let control_listener = control_ev
            .listener()
            .map_err(|e| e.context("creating control listener"))?;
        let status = status_svc
            .writer()
            .map_err(|e| e.context("creating status publisher"))?;
        let status_notifier = status_ev
            .notifier()
            .map_err(|e| e.context("creating status notifier"))?;
        let orchestrator = control_svc.publisher_peer();
        Ok(Participant {
            run: run.clone(),
            role,
            node,
            control,
            control_listener,
            status,
            status_notifier,
            orchestrator,
            _services: (control_svc, control_ev, status_svc, status_ev),
        })
    }

    /// The run id.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// The run tag expected in every header.
    pub fn run_tag(&self) -> u64 {
        self.run.tag()
    }

    /// This participant's role.
    pub fn role(&self) -> Role {
        self.role
    }

    pub(crate) fn node(&self) -> &Node {
        &self.node
    }

    /// Announces role, protocol version, solver name and version, and the process id.
    pub fn hello(&self, a: &Announce) -> Result<(), Error> {
        let mut s = self.status_template(StatusKind::Hello);
        s.protocol_version = a.protocol_version;
        s.pid = std::process::id();
        s.set_solver(&a.solver, &a.version);
        self.send(s)
    }

    /// Setup done: the critical time step (s; `f64::INFINITY` if unlimited) and the names of the
    /// monitors that each Done will carry (at most [`MAX_MONITORS`]).
    pub fn ready(&self, critical_dt: f64, monitor_names: &[String]) -> Result<(), Error> {
        let mut s = self.status_template(StatusKind::Ready);
        s.critical_dt = critical_dt;
        s.n_monitors = monitor_names.len().min(MAX_MONITORS) as u32;
        s.set_message(&monitor_names[..s.n_monitors as usize].join(","));
        self.send(s)
    }

    /// Step (or checkpoint) `step` finished, with monitor values (at most [`MAX_MONITORS`]).
    pub fn done(&self, step: u64, monitors: &[f64]) -> Result<(), Error> {
        let mut s = self.status_template(StatusKind::Done);
        s.step = step;
        let n = monitors.len().min(MAX_MONITORS);
        s.monitors[..n].copy_from_slice(&monitors[..n]);
        s.n_monitors = n as u32;
        self.send(s)
    }

    /// The participant failed at `step`; it should exit after this.
    pub fn failed(&self, step: u64, code: FailCode, message: &str) -> Result<(), Error> {
        let mut s = self.status_template(StatusKind::Failed);
        s.step = step;
        s.code = code as u32;
        s.set_message(message);
        self.send(s)
    }

    /// Stop acknowledged; the participant exits after this.
    pub fn stopped(&self, step: u64) -> Result<(), Error> {
        let mut s = self.status_template(StatusKind::Stopped);
        s.step = step;
        self.send(s)
    }

    fn status_template(&self, kind: StatusKind) -> Status {
        Status {
            kind: kind as u32,
            role: self.role as u32,
            ..Status::default()
        }
    }

    fn send(&self, s: Status) -> Result<(), Error> {
        self.status
            .send(s)
            .map_err(|e| e.context("sending status"))?;
        self.status_notifier
            .notify_with(self.role as usize)
            .map_err(|e| e.context("notifying status"))?;
        Ok(())
    }

    /// Blocks until the next command arrives. Fails if the orchestrator's node dies or
    /// disappears, or if a command has an unknown kind or another run's tag.
    pub fn next_command(&mut self) -> Result<Command, Error> {
        let mut last_check = Instant::now();
        loop {
            if let Some(c) = self
                .control
                .receive()
                .map_err(|e| e.context("receiving command"))?
            {
                crate::receipt::check_command(self.run.tag(), &c)?;
                return Ok(c);
            }
            self.control_listener
                .wait(LIVENESS_SLICE)
                .map_err(|e| e.context("waiting for a command"))?;
            if last_check.elapsed() >= LIVENESS_SLICE {
                last_check = Instant::now();
                self.check_orchestrator()?;
            }
        }
    }

    fn check_orchestrator(&mut self) -> Result<(), Error> {
        if self.orchestrator.is_none() {
            self.orchestrator = self._services.0.publisher_peer();
        }
        match self.orchestrator {
            Some(peer) if self.node.is_alive(peer) => Ok(()),
            Some(_) => Err(Error::OrchestratorGone(transport::DEAD_PEER.into())),
            None => Err(Error::OrchestratorGone("no control publisher".into())),
        }
    }
}
