#![allow(dead_code)]
//! Helpers shared by the integration tests.

use dem::geom::Polyhedron;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};

/// The 8 corners of a cube of edge a centred at the origin.
pub fn cube_vertices(a: f64) -> Vec<Vector3<f64>> {
    let h = 0.5 * a;
    (0..8)
        .map(|i| {
            Vector3::new(
                if i & 1 == 0 { -h } else { h },
                if i & 2 == 0 { -h } else { h },
                if i & 4 == 0 { -h } else { h },
            )
        })
        .collect()
}

/// A cube of edge a in its principal frame.
pub fn cube(a: f64) -> Polyhedron {
    Polyhedron::from_vertices(&cube_vertices(a)).unwrap().0
}

/// A random rotation, uniform on SO(3).
pub fn random_rotation(rng: &mut rand_pcg::Pcg64) -> UnitQuaternion<f64> {
    let u: [f64; 3] = [rng.random(), rng.random(), rng.random()];
    let (s1, s2) = ((1.0 - u[0]).sqrt(), u[0].sqrt());
    let t = std::f64::consts::TAU;
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        s2 * (t * u[2]).cos(),
        s1 * (t * u[1]).sin(),
        s1 * (t * u[1]).cos(),
        s2 * (t * u[2]).sin(),
    ))
}

pub fn rng(seed: u64) -> rand_pcg::Pcg64 {
    rand_pcg::Pcg64::seed_from_u64(seed)
}

/// Rotation matrix of a unit quaternion.
pub fn mat(q: &UnitQuaternion<f64>) -> Matrix3<f64> {
    q.to_rotation_matrix().into_inner()
}
