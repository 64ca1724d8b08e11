//! A solver's side of the protocol (PROTOCOL.md §1, §4, §5):
//!
//! - [`connection`]: connect to a run, announce (Hello), take commands, report statuses, watch
//!   the orchestrator's liveness.
//! - [`links`]: the per-step arrays between the solvers (interface, forces, kinematics).
//! - [`driver`]: the whole participant loop, one for both roles, around a solver's traits.
//! - [`cli`]: the participant command line (`--run --role --config --out`, `--check`).

pub mod cli;
pub mod connection;
pub mod driver;
pub mod links;

pub use connection::{Announce, Participant};
pub use links::Interface;
