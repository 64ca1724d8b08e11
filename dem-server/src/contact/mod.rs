//! Contacts: geometry (narrow phase), separating-axis cache, materials and the force law, and one query per
//! pair kind (stone–stone, stone–wall, stone–FEM prism).

pub mod geometry;
pub mod law;
pub mod material;
pub mod overlap_search;
pub mod sat;
pub mod stone_prism;
pub mod stone_stone;
pub mod stone_wall;
pub mod topology;

pub use geometry::{ContactGeom, Placed, Scratch};
pub use material::{Material, PairMaterial};
pub use stone_prism::{PrismContact, stone_prism};
pub use stone_stone::stone_stone;
pub use stone_wall::stone_wall;
