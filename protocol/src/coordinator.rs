//! The orchestrator's side: creates every service of a run (with the protocol's QoS), sends
//! commands to each participant, and gathers their statuses while watching that they live.

use std::time::{Duration, Instant};

use crate::transport::{
    self, DataService, EventService, Listener, MessageReader, MessageService, MessageWriter, Mode,
    Node, Notifier, PeerId, Transport,
};
use crate::{Command, Error, Kinematics, Role, RunId, Status, StatusKind, Triangle, Vec3};

/// How often a waiting orchestrator checks its participants' liveness.
pub const WATCH_SLICE: Duration = Duration::from_millis(100);

struct Port {
    control: MessageWriter<Command>,
    notifier: Notifier,
    status: MessageReader<Status>,
    /// The participant's node, learnt from its status publisher once it exists.
    node: Option<PeerId>,
    status_service: MessageService<Status>,
    _control_service: MessageService<Command>,
    _control_event: EventService,
}

/// Why [`Coordinator::wait`] gave up.
#[derive(Debug, thiserror::Error)]
pub enum WaitError {
    /// No status within the timeout, while the participant is still alive (a hang).
    #[error("{role} sent no status within {waited:?}")]
    Timeout { role: Role, waited: Duration },
    /// The participant is gone: the watch callback's reason, or its transport node died.
    #[error("{role} died: {reason}")]
    Died { role: Role, reason: String },
    #[error(transparent)]
    Transport(#[from] Error),
}

/// A status received from a participant.
#[derive(Debug, Clone, Copy)]
pub struct Received {
    pub role: Role,
    pub status: Status,
}

/// The orchestrator's end of a run.
pub struct Coordinator {
    run: RunId,
    node: Node,
    ports: [Port; 2],
    listener: Listener,
    _status_event: EventService,
    _data: (
        DataService<Vec3>,
        DataService<Triangle>,
        DataService<Vec3>,
        DataService<Kinematics>,
    ),
}

impl Coordinator {
    /// Creates all services of `run` on iceoryx2. Fails if any already exists (a run id must be
    /// fresh).
    pub fn create(run: &RunId) -> Result<Coordinator, Error> {
        Self::create_on(run, &Transport::Iceoryx2)
    }

    /// Creates all services of `run` on `transport` (for zenoh: opens the run's listening
    /// session, which the participants connect to).
    pub fn create_on(run: &RunId, transport: &Transport) -> Result<Coordinator, Error> {
        let node = Node::create(transport, &format!("orchestrator-{run}"), &run.prefix())?;
        // Creating the node removed what crashed processes of earlier runs left (and said so).
        let status_event = node.event_service(&run.status_event(), Mode::Create)?;
        let listener = status_event
            .listener()
            .map_err(|e| e.context("creating status listener"))?;
        let port = |role: Role| -> Result<Port, Error> {
            let control_service = node.control_service(&run.control(role), Mode::Create)?;
            let control_event = node.event_service(&run.control(role), Mode::Create)?;
            let status_service = node.status_service(&run.status(role), Mode::Create)?;
            Ok(Port {
                control: control_service
                    .writer()
                    .map_err(|e| e.context("creating control publisher"))?,
                notifier: control_event
                    .notifier()
                    .map_err(|e| e.context("creating control notifier"))?,
                status: status_service
                    .reader()
                    .map_err(|e| e.context("creating status subscriber"))?,
                node: None,
                status_service,
                _control_service: control_service,
                _control_event: control_event,
            })
        };
        let ports = [port(Role::Dem)?, port(Role::Fem)?];
        let data = (
            node.data_service(&run.interface_nodes(), Mode::Create)?,
            node.data_service(&run.interface_triangles(), Mode::Create)?,
            node.data_service(&run.forces(), Mode::Create)?,
            node.data_service(&run.kinematics(), Mode::Create)?,
        );
        Ok(Coordinator {
            run: run.clone(),
            node,
            ports,
            listener,
            _status_event: status_event,
            _data: data,
        })
    }

    /// The run id.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// Sends a command to one participant (the run tag is filled in).
    pub fn send(&self, role: Role, cmd: Command) -> Result<(), Error> {
        self.send_all(role, &[cmd])
    }

    /// Sends several commands to one participant (run tags filled in) and notifies it once (the
    /// Steps of windows granted ahead).
    pub fn send_all(&self, role: Role, cmds: &[Command]) -> Result<(), Error> {
        let p = &self.ports[role.index()];
        for &c in cmds {
            let mut c = c;
            c.run_tag = self.run.tag();
            p.control
                .send(c)
                .map_err(|e| e.context(format!("sending command to {role}")))?;
        }
        p.notifier
            .notify()
            .map_err(|e| e.context(format!("notifying {role}")))?;
        Ok(())
    }

    /// Waits until each role in `roles` has sent one status, or any of them sends `Failed`
    /// (returned at once). Every [`WATCH_SLICE`] without news, `watch(role)` is asked whether the
    /// participant is gone (e.g. its process exited; `Some(reason)`), and its transport node state
    /// is checked. `timeout` bounds the whole wait.
    pub fn wait(
        &mut self,
        roles: &[Role],
        timeout: Duration,
        watch: &mut dyn FnMut(Role) -> Option<String>,
    ) -> Result<Vec<Received>, WaitError> {
        let start = Instant::now();
        let mut got: Vec<Received> = Vec::with_capacity(roles.len());
        let mut last_watch = Instant::now();
        loop {
            for &role in roles {
                if got.iter().any(|r| r.role == role) {
                    continue;
                }
                if let Some(status) = self.ports[role.index()]
                    .status
                    .receive()
                    .map_err(|e| e.context(format!("receiving status of {role}")))?
                {
                    let failed =
                        crate::receipt::check_status(role, &status)? == Some(StatusKind::Failed);
                    got.push(Received { role, status });
                    if failed {
                        return Ok(got);
                    }
                }
            }
            if got.len() == roles.len() {
                return Ok(got);
            }
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                let role = roles
                    .iter()
                    .copied()
                    .find(|r| !got.iter().any(|g| g.role == *r))
                    .unwrap_or(roles[0]);
                // A peer that died counts as died, not as hung.
                self.check(role, watch)?;
                return Err(WaitError::Timeout {
                    role,
                    waited: start.elapsed(),
                });
            }
            // Liveness only right after a pass over the buffers: a participant that sent its
            // statuses and then exited is judged by them first (the Dones of windows granted
            // ahead come without a notification, so they may have arrived during the last wait).
            if last_watch.elapsed() >= WATCH_SLICE {
                last_watch = Instant::now();
                for &role in roles {
                    if !got.iter().any(|g| g.role == role) {
                        self.check(role, watch)?;
                    }
                }
            }
            self.listener
                .wait(left.min(WATCH_SLICE))
                .map_err(|e| e.context("waiting for status"))?;
        }
    }

    /// Every status `role` has sent that no wait has taken yet (without waiting), oldest first:
    /// after a fault, what the other participant said meanwhile (its own failure, say).
    pub fn pending(&mut self, role: Role) -> Result<Vec<Status>, Error> {
        let mut v = Vec::new();
        while let Some(s) = self.ports[role.index()]
            .status
            .receive()
            .map_err(|e| e.context(format!("receiving status of {role}")))?
        {
            v.push(s);
        }
        Ok(v)
    }

    fn check(
        &mut self,
        role: Role,
        watch: &mut dyn FnMut(Role) -> Option<String>,
    ) -> Result<(), WaitError> {
        // A status already in the buffer wins over a death noticed afterwards.
        if let Some(reason) = watch(role) {
            return Err(WaitError::Died { role, reason });
        }
        let p = &mut self.ports[role.index()];
        if p.node.is_none() {
            p.node = p.status_service.publisher_peer();
        }
        if let Some(peer) = &p.node
            && !self.node.is_alive(peer)
        {
            return Err(WaitError::Died {
                role,
                reason: self.node.dead_peer().into(),
            });
        }
        Ok(())
    }

    /// Removes the resources of dead nodes (crashed participants) from shared memory.
    pub fn cleanup_dead_nodes(&self) {
        let (cleanups, failed) = self.node.cleanup_dead_nodes();
        if cleanups > 0 || failed > 0 {
            tracing::debug!(
                cleanups,
                failed,
                "cleaned up dead {} nodes",
                self.node.name()
            );
        }
    }
}

/// Names of all transport services that exist for `run` (for leak checks after a run).
pub fn services_of_run(run: &RunId) -> Result<Vec<String>, Error> {
    transport::services_with_prefix(&run.prefix()).map_err(|e| e.context("listing services"))
}

/// Process ids of all transport nodes (alive: `true`, or dead) whose name contains `run`.
pub fn nodes_of_run(run: &RunId) -> Result<Vec<(u32, bool)>, Error> {
    transport::nodes_named(run.as_str()).map_err(|e| e.context("listing nodes"))
}
