//! Infinite planar walls and box containers.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The solid half-space {x : normal·(x − point) ≤ 0}; `normal` is the unit normal pointing into the domain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
    /// Material group index.
    pub material: u32,
}

impl Wall {
    /// Wall through `point` with (not necessarily unit) normal `normal` pointing into the domain.
    pub fn new(point: Vector3<f64>, normal: Vector3<f64>, material: u32) -> Self {
        Wall {
            point,
            normal: normal.normalize(),
            material,
        }
    }

    /// The wall's solid as a clip plane (n·x ≤ d).
    pub fn plane(&self) -> (Vector3<f64>, f64) {
        (self.normal, self.normal.dot(&self.point))
    }
}

/// The walls of the box [lo, hi]: bottom, four sides and, unless `open_top`, a lid.
pub fn box_walls(lo: Vector3<f64>, hi: Vector3<f64>, open_top: bool, material: u32) -> Vec<Wall> {
    let mut w = vec![
        Wall::new(lo, Vector3::z(), material),
        Wall::new(lo, Vector3::x(), material),
        Wall::new(hi, -Vector3::x(), material),
        Wall::new(lo, Vector3::y(), material),
        Wall::new(hi, -Vector3::y(), material),
    ];
    if !open_top {
        w.push(Wall::new(hi, -Vector3::z(), material));
    }
    w
}
