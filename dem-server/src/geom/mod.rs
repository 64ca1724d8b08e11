//! Geometry of convex polyhedra: shape, mass properties, clipping, plane fitting.

pub mod clip;
pub mod mass;
pub mod normal;
pub mod polyhedron;

pub use polyhedron::{Placement, Polyhedron};
