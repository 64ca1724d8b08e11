//! The orchestrator's side: creates every service of a run (with the protocol's QoS), sends
//! commands to each participant, and gathers their statuses while watching that they live.

use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use crate::transport::{self, DataService, EventService, IpcNode, Mode, PubSub};
use crate::{Command, Error, Kinematics, Role, RunId, Status, StatusKind, Triangle, Vec3};

/// How often a waiting orchestrator checks its participants' liveness.
pub const WATCH_SLICE: Duration = Duration::from_millis(100);

struct Port {
    control: Publisher<ipc::Service, Command, ()>,
    notifier: Notifier<ipc::Service>,
    status: Subscriber<ipc::Service, Status, ()>,
    /// The participant's node, learnt from its status publisher once it exists.
    node: Option<UniqueNodeId>,
    status_service: PubSub<Status>,
    _control_service: PubSub<Command>,
    _control_event: EventService,
}

/// Why [`Coordinator::wait`] gave up.
#[derive(Debug, thiserror::Error)]
pub enum WaitError {
    /// No status within the timeout, while the participant is still alive (a hang).
    #[error("{role} sent no status within {waited:?}")]
    Timeout { role: Role, waited: Duration },
    /// The participant is gone: the watch callback's reason, or its iceoryx2 node died.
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
    node: IpcNode,
    ports: [Port; 2],
    listener: Listener<ipc::Service>,
    _status_event: EventService,
    _data: (
        DataService<Vec3>,
        DataService<Triangle>,
        DataService<Vec3>,
        DataService<Kinematics>,
    ),
}

impl Coordinator {
    /// Creates all services of `run`. Fails if any already exists (a run id must be fresh).
    pub fn create(run: &RunId) -> Result<Coordinator, Error> {
        let node = transport::create_node(&format!("orchestrator-{run}"))?;
        // Clean up what crashed participants of earlier runs left behind.
        let _ = node.try_cleanup_dead_nodes();
        let status_event = transport::event_service(&node, &run.status_event(), Mode::Create)?;
        let listener = status_event
            .listener_builder()
            .create()
            .map_err(|e| Error::ipc("creating status listener", e))?;
        let port = |role: Role| -> Result<Port, Error> {
            let control_service =
                transport::control_service(&node, &run.control(role), Mode::Create)?;
            let control_event = transport::event_service(&node, &run.control(role), Mode::Create)?;
            let status_service = transport::status_service(&node, &run.status(role), Mode::Create)?;
            Ok(Port {
                control: control_service
                    .publisher_builder()
                    .max_loaned_samples(1)
                    .create()
                    .map_err(|e| Error::ipc("creating control publisher", e))?,
                notifier: control_event
                    .notifier_builder()
                    .create()
                    .map_err(|e| Error::ipc("creating control notifier", e))?,
                status: status_service
                    .subscriber_builder()
                    .create()
                    .map_err(|e| Error::ipc("creating status subscriber", e))?,
                node: None,
                status_service,
                _control_service: control_service,
                _control_event: control_event,
            })
        };
        let ports = [port(Role::Dem)?, port(Role::Fem)?];
        let data = (
            transport::data_service(&node, &run.interface_nodes(), Mode::Create)?,
            transport::data_service(&node, &run.interface_triangles(), Mode::Create)?,
            transport::data_service(&node, &run.forces(), Mode::Create)?,
            transport::data_service(&node, &run.kinematics(), Mode::Create)?,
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
    pub fn send(&self, role: Role, mut cmd: Command) -> Result<(), Error> {
        cmd.run_tag = self.run.tag();
        let p = &self.ports[role.index()];
        p.control
            .send_copy(cmd)
            .map_err(|e| Error::ipc(format!("sending command to {role}"), e))?;
        p.notifier
            .notify()
            .map_err(|e| Error::ipc(format!("notifying {role}"), e))?;
        Ok(())
    }

    /// Waits until each role in `roles` has sent one status, or any of them sends `Failed`
    /// (returned at once). Every [`WATCH_SLICE`] without news, `watch(role)` is asked whether the
    /// participant is gone (e.g. its process exited; `Some(reason)`), and its iceoryx2 node state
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
                if let Some(s) = self.ports[role.index()]
                    .status
                    .receive()
                    .map_err(|e| Error::ipc(format!("receiving status of {role}"), e))?
                {
                    let status = *s.payload();
                    if status.role != role as u32 {
                        return Err(Error::Protocol(format!(
                            "status on the {role} topic claims role code {}",
                            status.role
                        ))
                        .into());
                    }
                    let failed = status.kind == StatusKind::Failed as u32;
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
            transport::wait_event(&self.listener, left.min(WATCH_SLICE), "waiting for status")?;
            if last_watch.elapsed() >= WATCH_SLICE {
                last_watch = Instant::now();
                for &role in roles {
                    if !got.iter().any(|g| g.role == role) {
                        self.check(role, watch)?;
                    }
                }
            }
        }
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
            p.status_service.dynamic_config().list_publishers(|d| {
                p.node = Some(d.node_id);
                CallbackProgression::Stop
            });
        }
        if let Some(id) = &p.node
            && !transport::node_alive(&self.node, id)
        {
            return Err(WaitError::Died {
                role,
                reason: "its iceoryx2 node is dead".into(),
            });
        }
        Ok(())
    }

    /// Removes the resources of dead nodes (crashed participants) from shared memory.
    pub fn cleanup_dead_nodes(&self) {
        let s = self.node.try_cleanup_dead_nodes();
        if s.cleanups > 0 || s.failed_cleanups > 0 {
            tracing::debug!(
                cleanups = s.cleanups,
                failed = s.failed_cleanups,
                "cleaned up dead iceoryx2 nodes"
            );
        }
    }
}

/// Names of all iceoryx2 services that exist for `run` (for leak checks after a run).
pub fn services_of_run(run: &RunId) -> Result<Vec<String>, Error> {
    transport::init_logging();
    let prefix = run.prefix();
    let mut names = Vec::new();
    ipc::Service::list(Config::global_config(), |s| {
        let n = s.static_details.name().to_string();
        if n.starts_with(&prefix) {
            names.push(n);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| Error::ipc("listing services", e))?;
    Ok(names)
}

/// Process ids of all iceoryx2 nodes (alive or dead) whose name contains `run`.
pub fn nodes_of_run(run: &RunId) -> Result<Vec<(u32, bool)>, Error> {
    use iceoryx2::node::NodeView;
    transport::init_logging();
    let mut out = Vec::new();
    IpcNode::list(Config::global_config(), |state| {
        match &state {
            NodeState::Alive(v) => {
                if let Some(d) = v.details()
                    && d.name().as_str().contains(run.as_str())
                {
                    out.push((d.process_id().value() as u32, true));
                }
            }
            NodeState::Dead(v) => {
                if let Some(d) = v.details()
                    && d.name().as_str().contains(run.as_str())
                {
                    out.push((d.process_id().value() as u32, false));
                }
            }
            _ => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| Error::ipc("listing nodes", e))?;
    Ok(out)
}
