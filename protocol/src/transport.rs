//! Service creation and opening with the protocol's fixed quality-of-service settings. The
//! orchestrator creates every service of a run before it starts the participants; the
//! participants open them. One function per service kind keeps both sides' settings identical.

use std::fmt::Debug;
use std::time::Duration;

use iceoryx2::port::{BackpressureAction, BackpressureInfo};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::{Command, DataHeader, Error, Status};

pub(crate) type IpcNode = Node<ipc::Service>;
pub(crate) type PubSub<P> = publish_subscribe::PortFactory<ipc::Service, P, ()>;
pub(crate) type DataService<T> = publish_subscribe::PortFactory<ipc::Service, [T], DataHeader>;
pub(crate) type EventService = event::PortFactory<ipc::Service>;

/// Event id that iceoryx2 sends to listeners when it cleans up a dead node of the service.
pub const DEAD_NODE_EVENT: usize = 200;

/// How long a data publisher keeps retrying into a full receive buffer before giving up. In
/// lockstep the buffer never fills unless the receiver stopped consuming (hung or dead).
pub(crate) const BACKPRESSURE_LIMIT: Duration = Duration::from_secs(2);

#[derive(Clone, Copy)]
pub(crate) enum Mode {
    Create,
    Open,
}

/// Silences iceoryx2's own logging (its "no config file" warning on every start) unless
/// `IOX2_LOG_LEVEL` asks for more.
pub(crate) fn init_logging() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| set_log_level_from_env_or(LogLevel::Error));
}

pub(crate) fn create_node(label: &str) -> Result<IpcNode, Error> {
    init_logging();
    let name = NodeName::new(label).map_err(|e| Error::ipc(format!("node name '{label}'"), e))?;
    NodeBuilder::new()
        .name(&name)
        // The participants never get SIGINT from the terminal (own process group) and the
        // orchestrator handles it itself; iceoryx2 must not swallow it.
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| Error::ipc("creating node", e))
}

fn service_name(name: &str) -> Result<ServiceName, Error> {
    ServiceName::new(name).map_err(|e| Error::ipc(format!("service name '{name}'"), e))
}

/// A per-step array topic: one publisher, one subscriber, a receive buffer of two samples (so a
/// Jacobi step that finishes before its peer took the previous sample need not wait), no history,
/// no overflow (data is never silently replaced).
pub(crate) fn data_service<T: ZeroCopySend + Debug + 'static>(
    node: &IpcNode,
    name: &str,
    mode: Mode,
) -> Result<DataService<T>, Error> {
    let b = node
        .service_builder(&service_name(name)?)
        .publish_subscribe::<[T]>()
        .user_header::<DataHeader>()
        .max_publishers(1)
        .max_subscribers(1)
        .subscriber_max_buffer_size(2)
        .subscriber_max_borrowed_samples(1)
        .history_size(0)
        .enable_safe_overflow(false);
    match mode {
        Mode::Create => b
            .create()
            .map_err(|e| Error::ipc(format!("creating {name}"), e)),
        Mode::Open => b
            .open()
            .map_err(|e| Error::ipc(format!("opening {name}"), e)),
    }
}

/// A command or status topic: small fixed-size samples, one publisher, one subscriber. Safe
/// overflow is on: in lockstep at most one sample is in flight, so the buffer can only fill when
/// the peer stopped reading, and then the sender must not block.
fn small_service<P: ZeroCopySend + Debug + 'static>(
    node: &IpcNode,
    name: &str,
    mode: Mode,
) -> Result<PubSub<P>, Error> {
    let b = node
        .service_builder(&service_name(name)?)
        .publish_subscribe::<P>()
        .max_publishers(1)
        .max_subscribers(1)
        .subscriber_max_buffer_size(4)
        .subscriber_max_borrowed_samples(1)
        .history_size(0)
        .enable_safe_overflow(true);
    match mode {
        Mode::Create => b
            .create()
            .map_err(|e| Error::ipc(format!("creating {name}"), e)),
        Mode::Open => b
            .open()
            .map_err(|e| Error::ipc(format!("opening {name}"), e)),
    }
}

pub(crate) fn control_service(
    node: &IpcNode,
    name: &str,
    mode: Mode,
) -> Result<PubSub<Command>, Error> {
    small_service(node, name, mode)
}

pub(crate) fn status_service(
    node: &IpcNode,
    name: &str,
    mode: Mode,
) -> Result<PubSub<Status>, Error> {
    small_service(node, name, mode)
}

pub(crate) fn event_service(node: &IpcNode, name: &str, mode: Mode) -> Result<EventService, Error> {
    let b = node
        .service_builder(&service_name(name)?)
        .event()
        .max_listeners(2)
        .max_notifiers(4)
        .notifier_dead_event(EventId::new(DEAD_NODE_EVENT));
    match mode {
        Mode::Create => b
            .create()
            .map_err(|e| Error::ipc(format!("creating event {name}"), e)),
        Mode::Open => b
            .open()
            .map_err(|e| Error::ipc(format!("opening event {name}"), e)),
    }
}

/// Backpressure policy of data publishers: retry, and give up (send fails) after
/// [`BACKPRESSURE_LIMIT`].
pub(crate) fn backpressure(info: &BackpressureInfo) -> BackpressureAction {
    if info.elapsed_time > BACKPRESSURE_LIMIT {
        BackpressureAction::DiscardDataAndFail
    } else {
        std::thread::sleep(Duration::from_micros(200));
        BackpressureAction::Retry
    }
}

/// Whether the node with this id is alive (`None` from iceoryx2 means it is gone: cleaned up).
pub(crate) fn node_alive(node: &IpcNode, id: &iceoryx2::identifiers::UniqueNodeId) -> bool {
    matches!(
        IpcNode::state_of(node.config(), *id),
        Ok(Some(NodeState::Alive(_)))
    )
}

/// Sleeps on `listener` until a notification or `timeout`. A signal that interrupts the wait
/// (e.g. Ctrl-C, handled by the caller's own flag) counts as an ordinary wake-up.
pub(crate) fn wait_event(
    listener: &iceoryx2::port::listener::Listener<ipc::Service>,
    timeout: Duration,
    what: &str,
) -> Result<(), Error> {
    use iceoryx2::port::listener::ListenerWaitError;
    match listener.timed_wait(|_| {}, timeout) {
        Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
        Err(e) => Err(Error::ipc(what, e)),
    }
}
