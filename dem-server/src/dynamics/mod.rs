//! Rigid-body dynamics: state and time integration.

pub mod body;
pub mod integrator;
pub mod resting;

pub use body::{Body, Motion};
