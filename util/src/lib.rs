//! Utilities shared by the solvers, the participants and the orchestrator that are not part of
//! the coupling: where threads compute ([`threads`]) and a hash that is stable across builds and
//! platforms ([`hash`]).

pub mod hash;
pub mod threads;
