//! Rigid-body dynamics: state and time integration.

pub mod body;
pub mod integrator;

pub use body::{Body, Motion};
