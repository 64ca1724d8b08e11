//! The protocol's typed channels, and the one module that knows how they are carried.
//!
//! The rest of the crate (participant, coordinator, data links) sees only what is listed here;
//! the implementation is iceoryx2 shared memory in [`ipc`]. A second transport must provide
//! the same surface:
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

use std::fmt::Debug;

use crate::Error;

pub use ipc::Payload;
pub(crate) use ipc::{
    ArrayReader, ArraySample, ArrayWriter, DEAD_PEER, DataService, EventService, Listener,
    MessageReader, MessageService, MessageWriter, NAME, Node, Notifier, PeerId, nodes_named,
    services_with_prefix,
};

/// Whether a service is created (the orchestrator, once per run) or opened (the participants).
#[derive(Clone, Copy)]
pub(crate) enum Mode {
    Create,
    Open,
}

/// A transport operation failed; holds the transport's own description of why.
#[derive(Debug)]
pub(crate) struct Failure {
    detail: String,
}

impl Failure {
    /// Records the transport's error value (its debug text becomes the detail).
    pub(crate) fn new(e: impl Debug) -> Failure {
        Failure {
            detail: format!("{e:?}"),
        }
    }

    /// The protocol error for this failure while `context` (e.g. "sending status").
    pub(crate) fn context(self, context: impl Into<String>) -> Error {
        Error::Ipc {
            context: context.into(),
            detail: self.detail,
        }
    }
}
