//! `fem`: explicit dynamics of linear tetrahedra (central differences, lumped mass,
//! mass-proportional damping), the sleeper side of the FEM–DEM co-simulation.
//!
//! Modules:
//! - [`mesh`]: mesh type, Gmsh reader (ASCII 2.2/4.1, binary 4.1) and writers (ASCII 2.2/4.1), box
//!   mesher, sleeper generator;
//! - [`element`]: precomputed shape gradients and element kernels (linear, St. Venant–Kirchhoff);
//! - [`assemble`]: race-free, deterministic parallel internal-force assembly;
//! - [`model`]: the time integrator, loads, boundary conditions, monitors, checkpoints; forces
//!   from outside (a coupling partner's) enter as [`model::NodalLoads`];
//! - [`interface`]: the selection of the coupling surface (mesh + config -> [`Interface`]);
//! - [`config`], [`timefn`], [`material`]: inputs;
//! - [`output`]: VTU/PVD/CSV writing; [`standalone`]: the `fem-server solve` run loop.
//!
//! The library is physics only: it knows nothing of the coupling protocol. The `fem-server`
//! binary (`fem-server/bin/`) adapts it to the protocol as a participant.

// Index loops mirror the tensor notation of the kernels (sigma_ij, f_a,i).
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` is deliberate: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod assemble;
pub mod config;
pub mod element;
pub mod error;
pub mod interface;
pub mod material;
pub mod mesh;
pub mod model;
pub mod output;
pub mod standalone;
pub mod timefn;

pub use config::{FemConfig, RunConfig, Scenario};
pub use error::{FemError, Result};
pub use interface::Interface;
pub use material::Material;
pub use mesh::Mesh;
pub use model::{Model, NodalLoads};
