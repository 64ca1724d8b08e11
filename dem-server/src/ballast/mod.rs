//! Ballast: grading curves and random stone generation (our own cut stones, and third-party-like random hulls).

pub mod generator;
pub mod grading;
pub mod packing;
pub mod random_hull;
