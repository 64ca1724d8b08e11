//! Polyhedral DEM (Eliáš's volumetric contact between convex polyhedra) for railway ballast, with FEM surface
//! particles for coupling.
//!
//! Frames: bodies store their shape in the principal frame; positions, velocities, forces are world frame (m,
//! m/s, N). Stiffness kn is volumetric (N/m³): the normal force of a contact is kn·V.
//!
//! Coupling entry points (all on [`Scene`]): build with [`config::DemConfig::build`], then
//! [`Scene::critical_dt`], [`Scene::set_fem_surface`], [`Scene::set_fem_kinematics`], [`Scene::step`],
//! [`Scene::fem_nodal_forces`], [`Scene::monitors`], [`output::OutputWriter`], [`Scene::save_state`] /
//! [`Scene::restore_state`].

// `!(x > 0.0)` is used on purpose: it also rejects NaN, which `x <= 0.0` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod ballast;
pub mod bay;
pub mod broad;
pub mod checkpoint;
pub mod config;
pub mod contact;
pub mod deposition;
pub mod dynamics;
pub mod error;
pub mod fem_reach;
pub mod fem_surface;
pub mod geom;
pub mod interaction;
pub mod output;
pub mod scene;
pub mod single_contact;
pub mod standalone;
pub mod stones_file;
pub mod wall;

pub use error::{DemError, Result};
pub use scene::{Monitors, Scene};
