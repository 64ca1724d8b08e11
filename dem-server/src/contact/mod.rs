//! Contacts: geometry (narrow phase), separating-axis cache, materials and the force law.

pub mod geometry;
pub mod law;
pub mod material;
pub mod overlap_search;
pub mod sat;

pub use geometry::{ContactGeom, Placed, Scratch};
pub use material::{Material, PairMaterial};
