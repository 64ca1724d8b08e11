//! A solver's side of the handshake: connect to a run, announce itself, wait for commands and
//! report statuses. While it waits it watches the orchestrator's transport node, so a
//! participant whose orchestrator died exits instead of waiting forever.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crate::transport::{
    EventService, Listener, MessageReader, MessageService, MessageWriter, Mode, Node, Notifier,
    PeerId, Transport,
};
use crate::{
    Command, Error, FailCode, MAX_MONITORS, PROTOCOL_VERSION, Role, RunId, Status, StatusKind,
};

/// How often a waiting participant checks that the orchestrator is still alive.
const LIVENESS_SLICE: Duration = Duration::from_millis(250);

/// How long a participant polls (yielding the core every [`YIELD_EVERY`]) for the peer's data of a
/// window granted ahead before it blocks on its listener, when the previous wait was this short
/// too. A blocked process is woken by the peer's notification; on a virtual machine that wake-up
/// alone costs tens of µs, more than a short window's work. Polling is bounded, and skipped once
/// a wait took longer (a peer whose step takes milliseconds is not polled for), so a participant
/// never polls through the peer's step.
const SPIN: Duration = Duration::from_micros(50);

/// While polling, how often the core is yielded to another thread that may be placed on it.
const YIELD_EVERY: Duration = Duration::from_micros(5);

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
    /// Wakes the other participant: a notifier on its control event, whose listener it waits on
    /// for commands and for this participant's data alike (windows granted ahead).
    peer_notifier: Notifier,
    orchestrator: Option<PeerId>,
    /// Commands taken while waiting for the peer's data, in order; [`Participant::next_command`]
    /// returns them first.
    pending: VecDeque<Command>,
    /// How long the last [`Participant::wait_for_peer`] blocked.
    last_wait: Duration,
    _services: (
        MessageService<Command>,
        EventService,
        MessageService<Status>,
        EventService,
        EventService,
    ),
}

/// What [`Participant::wait_for_peer`] ended with.
pub enum Awaited<T> {
    /// The peer's data, after blocking for the given time.
    Data(T, Duration),
    /// A Stop came first (it is queued for [`Participant::next_command`]; Steps granted before
    /// it are dropped).
    Stopped,
}

impl Participant {
    /// Opens the run's control and status services for `role`. Does not announce yet: create the
    /// data link ([`crate::participant::links::FemLink::new`] / [`crate::participant::links::DemLink::new`]) first, then
    /// call [`Participant::hello`], so that every subscriber exists before any peer publishes.
    /// On iceoryx2; [`Participant::connect_on`] chooses the transport.
    pub fn connect(run: &RunId, role: Role) -> Result<Participant, Error> {
        Self::connect_on(run, role, &Transport::Iceoryx2)
    }

    /// [`Participant::connect`] on `transport` (the one the orchestrator's command line names).
    pub fn connect_on(
        run: &RunId,
        role: Role,
        transport: &Transport,
    ) -> Result<Participant, Error> {
        let node = Node::create(transport, &format!("{role}-{}", run), &run.prefix())?;
        let control_svc = node.control_service(&run.control(role), Mode::Open)?;
        let control_ev = node.event_service(&run.control(role), Mode::Open)?;
        let status_svc = node.status_service(&run.status(role), Mode::Open)?;
        let status_ev = node.event_service(&run.status_event(), Mode::Open)?;
        let peer_ev = node.event_service(&run.control(role.other()), Mode::Open)?;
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
        let peer_notifier = peer_ev
            .notifier()
            .map_err(|e| e.context("creating the peer's notifier"))?;
        let orchestrator = control_svc.publisher_peer();
        Ok(Participant {
            run: run.clone(),
            role,
            node,
            control,
            control_listener,
            status,
            status_notifier,
            peer_notifier,
            orchestrator,
            pending: VecDeque::new(),
            last_wait: Duration::ZERO,
            _services: (control_svc, control_ev, status_svc, status_ev, peer_ev),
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

    /// Setup done: the critical time step (s; `f64::INFINITY` if unlimited), the names of the
    /// monitors that each Done will carry (at most [`MAX_MONITORS`]) and the participant's
    /// capabilities ([`crate::CAP_AHEAD`], or 0).
    pub fn ready(
        &self,
        critical_dt: f64,
        monitor_names: &[String],
        capabilities: u32,
    ) -> Result<(), Error> {
        let mut s = self.status_template(StatusKind::Ready);
        s.critical_dt = critical_dt;
        s.capabilities = capabilities;
        s.n_monitors = monitor_names.len().min(MAX_MONITORS) as u32;
        s.set_message(&monitor_names[..s.n_monitors as usize].join(","));
        self.send(s)
    }

    /// Step (or checkpoint) `step` finished, with monitor values (at most [`MAX_MONITORS`]).
    pub fn done(&self, step: u64, monitors: &[f64]) -> Result<(), Error> {
        self.publish(Self::done_status(self.role, step, monitors), true)
    }

    /// [`Participant::done`] without notifying the orchestrator: the Done of a window granted
    /// ahead that the orchestrator did not ask to hear of ([`crate::FLAG_REPORT`]).
    pub fn done_quietly(&self, step: u64, monitors: &[f64]) -> Result<(), Error> {
        self.publish(Self::done_status(self.role, step, monitors), false)
    }

    fn done_status(role: Role, step: u64, monitors: &[f64]) -> Status {
        let mut s = Status {
            kind: StatusKind::Done as u32,
            role: role as u32,
            step,
            ..Status::default()
        };
        let n = monitors.len().min(MAX_MONITORS);
        s.monitors[..n].copy_from_slice(&monitors[..n]);
        s.n_monitors = n as u32;
        s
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
        self.publish(s, true)
    }

    fn publish(&self, s: Status, notify: bool) -> Result<(), Error> {
        self.status
            .send(s)
            .map_err(|e| e.context("sending status"))?;
        if notify {
            self.status_notifier
                .notify_with(self.role as usize)
                .map_err(|e| e.context("notifying status"))?;
        }
        Ok(())
    }

    /// Blocks until the next command arrives. Fails if the orchestrator's node dies or
    /// disappears, or if a command has an unknown kind or another run's tag.
    pub fn next_command(&mut self) -> Result<Command, Error> {
        if let Some(c) = self.pending.pop_front() {
            return Ok(c);
        }
        let mut last_check = Instant::now();
        loop {
            if let Some(c) = self.take_command()? {
                return Ok(c);
            }
            self.wait_slice(&mut last_check, "waiting for a command")?;
        }
    }

    /// Sleeps on the control listener for at most one [`LIVENESS_SLICE`] (a command or the
    /// peer's data wakes it), and checks the orchestrator's liveness once a slice has passed
    /// since `last_check`.
    fn wait_slice(&mut self, last_check: &mut Instant, what: &str) -> Result<(), Error> {
        self.control_listener
            .wait(LIVENESS_SLICE)
            .map_err(|e| e.context(what))?;
        if last_check.elapsed() >= LIVENESS_SLICE {
            *last_check = Instant::now();
            self.check_orchestrator()?;
        }
        Ok(())
    }

    /// Blocks until `take` yields the peer's data (a window granted ahead: the peer wakes this
    /// participant's control listener once it has published), or a Stop arrives. Commands that
    /// arrive meanwhile are kept for [`Participant::next_command`]. There is no timeout of its
    /// own: the orchestrator watches the peer and sends Stop if it fails, dies or hangs; a dead
    /// orchestrator ends the wait as in [`Participant::next_command`].
    pub fn wait_for_peer<T>(
        &mut self,
        mut take: impl FnMut() -> Result<Option<T>, Error>,
    ) -> Result<Awaited<T>, Error> {
        let start = Instant::now();
        let mut last_check = start;
        let spin = self.last_wait < SPIN;
        let mut yielded = Duration::ZERO;
        loop {
            // The data first: once it is there, a command that arrived meanwhile can wait.
            if let Some(x) = take()? {
                self.last_wait = start.elapsed();
                return Ok(Awaited::Data(x, self.last_wait));
            }
            let waited = start.elapsed();
            if spin && waited < SPIN {
                // Every few µs the core is yielded, so that a thread placed on the same core
                // (`pin_threads`) runs meanwhile; on an idle core that returns at once.
                if waited >= yielded + YIELD_EVERY {
                    yielded = waited;
                    std::thread::yield_now();
                } else {
                    std::hint::spin_loop();
                }
                continue;
            }
            while let Some(c) = self.take_command()? {
                if c.kind == crate::CommandKind::Stop as u32 {
                    self.pending.clear();
                    self.pending.push_back(c);
                    return Ok(Awaited::Stopped);
                }
                self.pending.push_back(c);
            }
            self.wait_slice(&mut last_check, "waiting for the peer's data")?;
        }
    }

    /// Wakes the peer participant waiting in [`Participant::wait_for_peer`] (after this one
    /// published its data of a window granted ahead).
    pub fn wake_peer(&self) -> Result<(), Error> {
        self.peer_notifier
            .notify_with(self.role as usize)
            .map_err(|e| e.context("waking the peer"))
    }

    /// The next command in the control topic, checked, without waiting.
    fn take_command(&mut self) -> Result<Option<Command>, Error> {
        match self
            .control
            .receive()
            .map_err(|e| e.context("receiving command"))?
        {
            Some(c) => {
                crate::receipt::check_command(self.run.tag(), &c)?;
                Ok(Some(c))
            }
            None => Ok(None),
        }
    }

    fn check_orchestrator(&mut self) -> Result<(), Error> {
        if self.orchestrator.is_none() {
            self.orchestrator = self._services.0.publisher_peer();
        }
        match &self.orchestrator {
            Some(peer) if self.node.is_alive(peer) => Ok(()),
            Some(_) => Err(Error::OrchestratorGone(self.node.dead_peer().into())),
            None => Err(Error::OrchestratorGone("no control publisher".into())),
        }
    }
}
