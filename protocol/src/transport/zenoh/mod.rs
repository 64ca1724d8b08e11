//! The zenoh 1.10 implementation of the transport: the same services over TCP (or TLS) between
//! hosts (PROTOCOL.md §2, "Across hosts: zenoh").
//!
//! Topology: a star. The orchestrator's session is a zenoh router listening on the run's
//! configured endpoint, the run's only open port; each participant is a client that connects
//! to it. Every sample therefore travels participant -> orchestrator -> participant on ordered
//! links, so a DEM's forces reach the FEM before the Step the orchestrator sends after the DEM's
//! Done, as they do in shared memory. Multicast and gossip scouting are off: nothing is
//! discovered, only the configured endpoints are used.
//!
//! - [`settings`]: the scenario's endpoints and TLS files, turned into a zenoh configuration.
//! - [`node`]: the session of this process, and peer liveness from liveliness tokens.
//! - [`services`]: key expressions per service, and the ports they hand out.
//! - [`ports`]: publishers and subscribers carrying the protocol's byte layouts.

mod node;
mod ports;
mod services;
pub(crate) mod settings;

pub(crate) use node::{DEAD_PEER, Node, PeerId};
pub(crate) use ports::{
    ArrayReader, ArraySample, ArrayWriter, Listener, Loan, MessageReader, MessageWriter, Notifier,
};
pub(crate) use services::{DataService, EventService, MessageService};

/// The transport's name, as the protocol's error texts show it.
pub(crate) const NAME: &str = "zenoh";
