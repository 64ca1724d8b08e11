//! Ballast: grading curves and random stone generation.

pub mod generator;
pub mod grading;
pub mod packing;
