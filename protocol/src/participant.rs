//! A solver's side of the handshake: connect to a run, announce itself, wait for commands and
//! report statuses. While it waits it watches the orchestrator's iceoryx2 node, so a participant
//! whose orchestrator died exits instead of waiting forever.

use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use crate::transport::{self, IpcNode, Mode};
use crate::{
    Command, CommandKind, Error, FailCode, MAX_MONITORS, PROTOCOL_VERSION, Role, RunId, Status,
    StatusKind,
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
    node: IpcNode,
    control: Subscriber<ipc::Service, Command, ()>,
    control_listener: Listener<ipc::Service>,
    status: Publisher<ipc::Service, Status, ()>,
    status_notifier: Notifier<ipc::Service>,
    orchestrator: Option<UniqueNodeId>,
    _services: (
        transport::PubSub<Command>,
        transport::EventService,
        transport::PubSub<Status>,
        transport::EventService,
    ),
}

impl Participant {
    /// Opens the run's control and status services for `role`. Does not announce yet: create the
    /// data link ([`crate::data::FemLink::new`] / [`crate::data::DemLink::new`]) first, then
    /// call [`Participant::hello`], so that every subscriber exists before any peer publishes.
    pub fn connect(run: &RunId, role: Role) -> Result<Participant, Error> {
        let node = transport::create_node(&format!("{role}-{}", run))?;
        let control_svc = transport::control_service(&node, &run.control(role), Mode::Open)?;
        let control_ev = transport::event_service(&node, &run.control(role), Mode::Open)?;
        let status_svc = transport::status_service(&node, &run.status(role), Mode::Open)?;
        let status_ev = transport::event_service(&node, &run.status_event(), Mode::Open)?;
        let control = control_svc
            .subscriber_builder()
            .create()
            .map_err(|e| Error::ipc("creating control subscriber", e))?;
        let control_listener = control_ev
            .listener_builder()
            .create()
            .map_err(|e| Error::ipc("creating control listener", e))?;
        let status = status_svc
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(|e| Error::ipc("creating status publisher", e))?;
        let status_notifier = status_ev
            .notifier_builder()
            .create()
            .map_err(|e| Error::ipc("creating status notifier", e))?;
        let mut orchestrator = None;
        control_svc.dynamic_config().list_publishers(|d| {
            orchestrator = Some(d.node_id);
            CallbackProgression::Stop
        });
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

    pub(crate) fn node(&self) -> &IpcNode {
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
            .send_copy(s)
            .map_err(|e| Error::ipc("sending status", e))?;
        self.status_notifier
            .notify_with_custom_event_id(EventId::new(self.role as usize))
            .map_err(|e| Error::ipc("notifying status", e))?;
        Ok(())
    }

    /// Blocks until the next command arrives. Fails if the orchestrator's node dies or
    /// disappears, or if a command has an unknown kind or another run's tag.
    pub fn next_command(&mut self) -> Result<Command, Error> {
        let mut last_check = Instant::now();
        loop {
            if let Some(sample) = self
                .control
                .receive()
                .map_err(|e| Error::ipc("receiving command", e))?
            {
                let c = *sample.payload();
                if CommandKind::from_u32(c.kind).is_none() {
                    return Err(Error::Protocol(format!("unknown command kind {}", c.kind)));
                }
                if c.run_tag != self.run.tag() {
                    return Err(Error::Protocol(format!(
                        "command for another run (tag {:#x}, expected {:#x})",
                        c.run_tag,
                        self.run.tag()
                    )));
                }
                return Ok(c);
            }
            transport::wait_event(
                &self.control_listener,
                LIVENESS_SLICE,
                "waiting for a command",
            )?;
            if last_check.elapsed() >= LIVENESS_SLICE {
                last_check = Instant::now();
                self.check_orchestrator()?;
            }
        }
    }

    fn check_orchestrator(&mut self) -> Result<(), Error> {
        if self.orchestrator.is_none() {
            let svc = &self._services.0;
            svc.dynamic_config().list_publishers(|d| {
                self.orchestrator = Some(d.node_id);
                CallbackProgression::Stop
            });
        }
        match &self.orchestrator {
            Some(id) if transport::node_alive(&self.node, id) => Ok(()),
            Some(_) => Err(Error::OrchestratorGone("its iceoryx2 node is dead".into())),
            None => Err(Error::OrchestratorGone("no control publisher".into())),
        }
    }
}
