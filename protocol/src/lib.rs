//! The FEM–DEM coupling contract: payload types, service names, the handshake, and the
//! transport for both sides (iceoryx2 shared memory, behind the private `transport` module).
//!
//! - [`wire`]: the `#[repr(C)]` payloads and headers (byte layouts in `PROTOCOL.md`).
//! - [`names`]: run ids, run tags and the per-run service names.
//! - [`FailCode`], [`Error`]: the failure codes of a Failed status and the protocol's errors.
//! - [`receipt`]: the checks on every received sample, command and status.
//! - [`scheme`]: which step's data each side uses, and the order of the grants.
//! - [`timestep`]: choose dt, refuse above a critical step, steps from a duration.
//! - [`participant`]: a solver's side: connection, data links, the one participant loop for
//!   both roles, the participant command line.
//! - [`coordinator`]: the orchestrator's side: create services, broadcast commands, gather
//!   statuses, watch peers.
//! - `transport` (private): the only module that names the shared-memory transport.
//!
//! `PROTOCOL.md` beside this crate is the language-neutral specification.

pub mod coordinator;
pub mod names;
pub mod participant;
pub mod receipt;
pub mod scheme;
pub mod wire;

/// The time-step rules (crate `cosim-timestep`): choose dt, refuse above a critical step, steps
/// from a duration.
pub use cosim_timestep as timestep;

mod error;
mod transport;

pub use error::{Error, FailCode};
pub use names::RunId;
pub use transport::{LEASE_MS, TlsFiles, Transport, ZenohSettings};

/// A `tracing` filter at `level` for the programs of a run, with the transport libraries' own
/// logging at warnings only (zenoh reports every session it opens and closes at info).
pub fn log_filter(level: &str) -> String {
    format!("{level},zenoh=warn,zenoh_transport=warn,zenoh_link_tcp=warn")
}
pub use wire::*;

/// Version of the protocol this crate implements; announced in Hello and Setup, checked at setup.
pub const PROTOCOL_VERSION: u32 = 2;

/// The two solver roles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    Dem = 1,
    Fem = 2,
}

impl Role {
    /// Both roles, DEM first.
    pub const ALL: [Role; 2] = [Role::Dem, Role::Fem];

    /// The lower-case name used in service names and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Dem => "dem",
            Role::Fem => "fem",
        }
    }

    /// Decodes a wire value.
    pub fn from_u32(v: u32) -> Option<Role> {
        match v {
            1 => Some(Role::Dem),
            2 => Some(Role::Fem),
            _ => None,
        }
    }

    /// Index 0 for DEM, 1 for FEM (for per-role arrays).
    pub fn index(self) -> usize {
        self as usize - 1
    }

    /// The peer: the FEM for the DEM and the other way round.
    pub fn other(self) -> Role {
        match self {
            Role::Dem => Role::Fem,
            Role::Fem => Role::Dem,
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Role {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "dem" => Ok(Role::Dem),
            "fem" => Ok(Role::Fem),
            other => Err(format!("unknown role '{other}' (expected 'dem' or 'fem')")),
        }
    }
}
