//! The protocol's typed channels, and the one module that knows how they are carried.
//!
//! The rest of the crate (participant, coordinator, data links) sees only what is listed here.
//! Two implementations carry them, chosen per run by [`Transport`]: iceoryx2 shared memory on
//! one host ([`ipc`], the default) and zenoh over TCP or TLS across hosts ([`zenoh`]). Both
//! provide the same surface, and this module forwards each call to the one in use:
//!
//! - [`Node`]: this process's endpoint, with a label (`dem-<run>`, `orchestrator-<run>`, ...);
//!   it tells whether a peer ([`PeerId`]) is alive and removes what dead peers left behind.
//! - Services, with the protocol's fixed quality of service (PROTOCOL.md §2), created by the
//!   orchestrator ([`Mode::Create`]) and opened by the participants ([`Mode::Open`]):
//!   [`DataService`] for the per-step arrays (a [`crate::DataHeader`] and a slice of a
//!   [`Payload`] type), [`MessageService`] for the fixed-size [`crate::Command`] and
//!   [`crate::Status`], [`EventService`] for the wake-ups. A message service names the node
//!   of its publisher ([`MessageService::publisher_peer`]) for liveness checks.
//! - Ports: [`ArrayWriter`] (loan a sample, fill it in place, send it), [`ArrayReader`]
//!   (an [`ArraySample`] stays in the transport's memory until dropped), [`MessageWriter`],
//!   [`MessageReader`], [`Notifier`] and [`Listener`] (a blocking wait with a timeout).
//! - Listing, for leak checks after a run: [`services_with_prefix`], [`nodes_named`].
//!
//! Every fallible call returns a [`Failure`] that the caller turns into an [`Error`] with the
//! context it knows ([`Failure::context`]).

mod ipc;
mod zenoh;

use std::fmt::Debug;
use std::time::Duration;

use crate::Error;

pub use ipc::Payload;
pub(crate) use ipc::{MESSAGES_IN_FLIGHT, nodes_named, services_with_prefix};
pub use zenoh::settings::{LEASE_MS, TlsFiles, ZenohSettings};

/// The transports' names as command lines and scenarios spell them: the default first.
pub(crate) const TRANSPORTS: [&str; 2] = [ipc::NAME, zenoh::NAME];

/// Which transport carries a run (PROTOCOL.md §2). Every process of a run must use the same.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Transport {
    /// iceoryx2 shared memory: every process on one host, zero-copy.
    #[default]
    Iceoryx2,
    /// zenoh: the orchestrator listens, the participants connect, on any hosts.
    Zenoh(ZenohSettings),
}

impl Transport {
    /// The transport's name, as scenarios and error texts spell it.
    pub fn name(&self) -> &'static str {
        match self {
            Transport::Iceoryx2 => ipc::NAME,
            Transport::Zenoh(_) => zenoh::NAME,
        }
    }
}

/// Whether a service is created (the orchestrator, once per run) or opened (the participants).
#[derive(Clone, Copy)]
pub(crate) enum Mode {
    Create,
    Open,
}

/// A transport operation failed; holds the transport's own description of why.
#[derive(Debug)]
pub(crate) struct Failure {
    transport: &'static str,
    detail: String,
}

impl Failure {
    /// Records the transport's error value (its debug text becomes the detail).
    pub(crate) fn new(e: impl Debug) -> Failure {
        Failure {
            transport: ipc::NAME,
            detail: format!("{e:?}"),
        }
    }

    /// A failure of the zenoh transport, with its message.
    pub(crate) fn zenoh(detail: String) -> Failure {
        Failure {
            transport: zenoh::NAME,
            detail,
        }
    }

    /// The protocol error for this failure while `context` (e.g. "sending status").
    pub(crate) fn context(self, context: impl Into<String>) -> Error {
        Error::Ipc {
            transport: self.transport,
            context: context.into(),
            detail: self.detail,
        }
    }
}

/// Forwards a call to the implementation in use; both arms have the same shape.
macro_rules! forward {
    ($self:expr, $x:ident => $call:expr) => {
        match $self {
            Self::Ipc($x) => $call,
            Self::Zenoh($x) => $call,
        }
    };
}

/// Forwards a call and wraps the implementation's value (inside the `Result` or `Option` it
/// returns) in the variant of `$ty` that matches `$self`.
macro_rules! wrap {
    ($self:expr, $ty:ident, $x:ident => $call:expr) => {
        match $self {
            Self::Ipc($x) => $call.map($ty::Ipc),
            Self::Zenoh($x) => $call.map($ty::Zenoh),
        }
    };
}

/// Declares an enum over the two implementations' types of one name.
macro_rules! either {
    ($(#[$m:meta])* $name:ident $(<$t:ident: $b:path>)?) => {
        $(#[$m])*
        // The shared-memory ports are large (iceoryx2 keeps its state inline), the zenoh ones
        // small. Each is made once per run and stays put; boxing the shared-memory variant
        // would add a pointer chase to every zero-copy call of the default transport.
        #[allow(clippy::large_enum_variant)]
        pub(crate) enum $name$(<$t: $b>)? {
            Ipc(ipc::$name$(<$t>)?),
            Zenoh(zenoh::$name$(<$t>)?),
        }
    };
}

either!(
    /// This process's endpoint of a run.
    Node
);
either!(
    /// A peer (the publisher of a service), for liveness checks.
    #[derive(Debug, Clone)]
    PeerId
);
either!(
    /// A per-step array topic: a [`crate::DataHeader`] and a slice of `T`.
    DataService<T: Payload>
);
either!(
    /// A topic of fixed-size messages ([`crate::Command`] or [`crate::Status`]).
    MessageService<M: Payload>
);
either!(
    /// An event service: wake-ups with an event id.
    EventService
);
either!(
    /// Publisher of an array topic.
    ArrayWriter<T: Payload>
);
either!(
    /// A sample being written.
    Loan<T: Payload>
);
either!(
    /// Subscriber of an array topic.
    ArrayReader<T: Payload>
);
either!(
    /// A received array sample.
    ArraySample<T: Payload>
);
either!(
    /// Publisher of a message topic.
    MessageWriter<M: Payload>
);
either!(
    /// Subscriber of a message topic.
    MessageReader<M: Payload>
);
either!(
    /// Notifier of an event service.
    Notifier
);
either!(
    /// Listener of an event service.
    Listener
);

impl Node {
    /// Creates this process's endpoint of the run whose services start with `prefix`;
    /// `label` names it in listings.
    pub(crate) fn create(transport: &Transport, label: &str, prefix: &str) -> Result<Node, Error> {
        match transport {
            Transport::Iceoryx2 => ipc::Node::create(label).map(Node::Ipc),
            Transport::Zenoh(s) => zenoh::Node::create(s, prefix).map(Node::Zenoh),
        }
    }

    /// The transport's name.
    pub(crate) fn name(&self) -> &'static str {
        match self {
            Node::Ipc(_) => ipc::NAME,
            Node::Zenoh(_) => zenoh::NAME,
        }
    }

    /// Why a peer that is not alive counts as died.
    pub(crate) fn dead_peer(&self) -> &'static str {
        match self {
            Node::Ipc(_) => ipc::DEAD_PEER,
            Node::Zenoh(_) => zenoh::DEAD_PEER,
        }
    }

    /// Whether the peer is alive.
    pub(crate) fn is_alive(&self, peer: &PeerId) -> bool {
        match (self, peer) {
            (Node::Ipc(n), PeerId::Ipc(p)) => n.is_alive(*p),
            (Node::Zenoh(n), PeerId::Zenoh(p)) => n.is_alive(p),
            _ => false,
        }
    }

    /// Removes the resources of dead nodes (shared memory only; zenoh leaves none); returns the
    /// number cleaned up and the number that could not be.
    pub(crate) fn cleanup_dead_nodes(&self) -> (u64, u64) {
        match self {
            Node::Ipc(n) => n.cleanup_dead_nodes(),
            Node::Zenoh(_) => (0, 0),
        }
    }

    /// A per-step array topic (QoS in PROTOCOL.md §2).
    pub(crate) fn data_service<T: Payload>(
        &self,
        name: &str,
        mode: Mode,
    ) -> Result<DataService<T>, Error> {
        wrap!(self, DataService, n => n.data_service::<T>(name, mode))
    }

    /// The control topic of one participant (orchestrator -> participant).
    pub(crate) fn control_service(
        &self,
        name: &str,
        mode: Mode,
    ) -> Result<MessageService<crate::Command>, Error> {
        wrap!(self, MessageService, n => n.control_service(name, mode))
    }

    /// The status topic of one participant (participant -> orchestrator).
    pub(crate) fn status_service(
        &self,
        name: &str,
        mode: Mode,
    ) -> Result<MessageService<crate::Status>, Error> {
        wrap!(self, MessageService, n => n.status_service(name, mode))
    }

    /// An event service.
    pub(crate) fn event_service(&self, name: &str, mode: Mode) -> Result<EventService, Error> {
        wrap!(self, EventService, n => n.event_service(name, mode))
    }
}

impl<T: Payload> DataService<T> {
    /// The publisher, sized for `capacity` elements per sample.
    pub(crate) fn writer(&self, capacity: usize) -> Result<ArrayWriter<T>, Failure> {
        wrap!(self, ArrayWriter, s => s.writer(capacity))
    }

    /// The subscriber.
    pub(crate) fn reader(&self) -> Result<ArrayReader<T>, Failure> {
        wrap!(self, ArrayReader, s => s.reader())
    }
}

impl<M: Payload> MessageService<M> {
    /// The publisher.
    pub(crate) fn writer(&self) -> Result<MessageWriter<M>, Failure> {
        wrap!(self, MessageWriter, s => s.writer())
    }

    /// The subscriber.
    pub(crate) fn reader(&self) -> Result<MessageReader<M>, Failure> {
        wrap!(self, MessageReader, s => s.reader())
    }

    /// The topic's publisher, once one exists.
    pub(crate) fn publisher_peer(&self) -> Option<PeerId> {
        wrap!(self, PeerId, s => s.publisher_peer())
    }
}

impl EventService {
    /// A notifier.
    pub(crate) fn notifier(&self) -> Result<Notifier, Failure> {
        wrap!(self, Notifier, s => s.notifier())
    }

    /// A listener.
    pub(crate) fn listener(&self) -> Result<Listener, Failure> {
        wrap!(self, Listener, s => s.listener())
    }
}

impl<T: Payload> ArrayWriter<T> {
    /// Loans a sample of `count` elements (at most the capacity the writer was made for).
    pub(crate) fn loan(&self, count: usize) -> Result<Loan<T>, Failure> {
        wrap!(self, Loan, w => w.loan(count))
    }
}

impl<T: Payload> Loan<T> {
    /// The header, to be filled in.
    pub(crate) fn header_mut(&mut self) -> &mut crate::DataHeader {
        forward!(self, l => l.header_mut())
    }

    /// The elements, to be filled in; every one must be written.
    pub(crate) fn payload_mut(&mut self) -> &mut [T] {
        forward!(self, l => l.payload_mut())
    }

    /// Sends the sample (header and elements as they are now).
    pub(crate) fn send(self) -> Result<(), Failure> {
        forward!(self, l => l.send())
    }
}

impl<T: Payload> ArrayReader<T> {
    /// The next sample, if one arrived.
    pub(crate) fn receive(&self) -> Result<Option<ArraySample<T>>, Failure> {
        match self {
            Self::Ipc(r) => r.receive().map(|s| s.map(ArraySample::Ipc)),
            Self::Zenoh(r) => r.receive().map(|s| s.map(ArraySample::Zenoh)),
        }
    }
}

impl<T: Payload> ArraySample<T> {
    /// The header as sent.
    pub(crate) fn header(&self) -> &crate::DataHeader {
        forward!(self, s => s.header())
    }

    /// The elements as sent.
    pub(crate) fn payload(&self) -> &[T] {
        forward!(self, s => s.payload())
    }
}

impl<M: Payload> MessageWriter<M> {
    /// Sends a copy of `m`.
    pub(crate) fn send(&self, m: M) -> Result<(), Failure> {
        forward!(self, w => w.send(m))
    }
}

impl<M: Payload> MessageReader<M> {
    /// A copy of the next message, if one arrived.
    pub(crate) fn receive(&self) -> Result<Option<M>, Failure> {
        forward!(self, r => r.receive())
    }
}

impl Notifier {
    /// Wakes the listeners (default event id).
    pub(crate) fn notify(&self) -> Result<(), Failure> {
        forward!(self, n => n.notify())
    }

    /// Wakes the listeners with event id `id`.
    pub(crate) fn notify_with(&self, id: usize) -> Result<(), Failure> {
        forward!(self, n => n.notify_with(id))
    }
}

impl Listener {
    /// Sleeps until a notification or `timeout`.
    pub(crate) fn wait(&self, timeout: Duration) -> Result<(), Failure> {
        forward!(self, l => l.wait(timeout))
    }
}
