//! Rigid body state.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// How a body moves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// Integrated from forces.
    Free,
    /// Never moves.
    Fixed,
    /// Moves with the prescribed velocity and angular velocity (world frame), ignoring forces.
    Driven {
        velocity: Vector3<f64>,
        angular_velocity: Vector3<f64>,
    },
}

/// A rigid polyhedral body. Velocities are those of the leap-frog half step (t − dt/2 before a step).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Body {
    /// Index of the shape in the scene's shape list.
    pub shape: u32,
    /// Index of the material group.
    pub material: u32,
    pub motion: Motion,
    /// Centroid (m).
    pub pos: Vector3<f64>,
    /// Orientation: local (principal) → world.
    pub ori: UnitQuaternion<f64>,
    /// Velocity (m/s).
    pub vel: Vector3<f64>,
    /// Angular velocity (rad/s, world).
    pub angvel: Vector3<f64>,
    /// Angular momentum (kg m²/s, world).
    pub angmom: Vector3<f64>,
    /// Mass (kg).
    pub mass: f64,
    /// Principal moments of inertia (kg m²).
    pub inertia: Vector3<f64>,
}

impl Body {
    /// A free body at rest; `volume` (m³) and `inertia_per_density` (m⁵) come from the shape.
    pub fn new(
        shape: u32,
        material: u32,
        density: f64,
        volume: f64,
        inertia_per_density: Vector3<f64>,
    ) -> Self {
        Body {
            shape,
            material,
            motion: Motion::Free,
            pos: Vector3::zeros(),
            ori: UnitQuaternion::identity(),
            vel: Vector3::zeros(),
            angvel: Vector3::zeros(),
            angmom: Vector3::zeros(),
            mass: density * volume,
            inertia: inertia_per_density * density,
        }
    }

    /// Rotation matrix local → world.
    pub fn rot(&self) -> Matrix3<f64> {
        self.ori.to_rotation_matrix().into_inner()
    }

    /// Sets the angular velocity (world) and the matching angular momentum L = R I Rᵀ ω.
    pub fn set_angvel(&mut self, w: Vector3<f64>) {
        let r = self.rot();
        self.angvel = w;
        self.angmom = r * (self.inertia.component_mul(&(r.transpose() * w)));
    }

    /// Kinetic energy (J) from the stored velocities.
    pub fn kinetic_energy(&self) -> f64 {
        let wb = self.rot().transpose() * self.angvel;
        0.5 * self.mass * self.vel.norm_squared() + 0.5 * wb.dot(&self.inertia.component_mul(&wb))
    }

    /// Velocity of the material point at x (world).
    #[inline]
    pub fn point_velocity(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.vel + self.angvel.cross(&(x - self.pos))
    }
}
