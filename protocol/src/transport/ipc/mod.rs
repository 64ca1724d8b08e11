//! The iceoryx2 0.10 implementation of the transport: zero-copy shared memory between the
//! processes of one machine.
//!
//! - [`type_names`]: the wire types as iceoryx2 payloads (`ZeroCopySend` with their protocol names).
//! - [`node`]: the node of this process, peer liveness, dead-node cleanup, listing.
//! - [`services`]: service creation and opening with the protocol's fixed QoS.
//! - [`ports`]: typed publishers, subscribers, notifiers and listeners.

mod node;
mod ports;
mod services;
mod type_names;

pub(crate) use node::{DEAD_PEER, Node, PeerId, nodes_named, services_with_prefix};
pub(crate) use ports::{
    ArrayReader, ArraySample, ArrayWriter, Listener, Loan, MessageReader, MessageWriter, Notifier,
};
pub(crate) use services::{DataService, EventService, MESSAGES_IN_FLIGHT, MessageService};
pub use type_names::Payload;

/// The transport's name, as the protocol's error texts show it.
pub(crate) const NAME: &str = "iceoryx2";
