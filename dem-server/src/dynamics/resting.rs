//! The sleeper resting on the ballast while a bay is deposited around it: the FEM surface moved as one rigid
//! body along z, under its weight and the stones' forces, integrated like a stone (leap-frog, Cundall damping).
//!
//! Held fixed instead, the sleeper takes whatever the settling bed presses on it: the layers settled at the
//! deposition's density scale spring back as their masses are restored, and the bay is handed over pressing on
//! the sleeper with many times its weight (the B70 quarter bay: 10.9 kN upwards on a 0.70 kN quarter sleeper),
//! which throws it up at the coupled run's first window. Resting, the sleeper rises or sinks with the bed and
//! is handed over carried by it: the stones' force on it is its weight.

use nalgebra::Vector3;

use super::integrator::translate;
use crate::fem_surface::FemSurface;

/// Volume (m³) enclosed by a triangulated surface closed over z: V = Σ z̄ n_z A over its triangles (the
/// divergence theorem for the field (0, 0, z); faces missing from the surface count nothing if they are
/// vertical, as the cut faces of a half or quarter sleeper are). `None` when the surface is not closed over
/// z, that is when Σ n_z A, which vanishes for a closed surface, exceeds 1e-6 of Σ |n_z A| (a surface
/// without its top, say). Positions in m; the triangles' orientation need only be consistent.
pub fn enclosed_volume(positions: &[Vector3<f64>], triangles: &[[u32; 3]]) -> Option<f64> {
    let (mut v, mut az, mut az_abs) = (0.0, 0.0, 0.0);
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        // n A: half the cross product of two edges.
        let na_z = 0.5 * (b - a).cross(&(c - a)).z;
        v += na_z * (a.z + b.z + c.z) / 3.0;
        az += na_z;
        az_abs += na_z.abs();
    }
    (az_abs > 0.0 && az.abs() <= 1e-6 * az_abs).then_some(v.abs())
}

/// A FEM surface resting on the stones as a rigid body free along z only: its nodes keep their placed
/// positions plus a common vertical shift. Along z only because the deposition's loads are symmetric about
/// the sleeper's vertical planes (exactly so in a quarter bay; a half bay's sleeper is held level, as if
/// guided).
#[derive(Clone, Debug)]
pub struct RestingSurface {
    /// Node positions where the surface was placed (m, world frame).
    reference: Vec<Vector3<f64>>,
    /// Real mass (kg).
    mass: f64,
    /// Factor on the mass (not on the weight) while the stones settle density-scaled: the surface's vertical
    /// oscillation on its contacts must stay within the stones' scaled step.
    scale: f64,
    /// Shift from the placed position (m; only z moves) and velocity (m/s) at the half step.
    shift: Vector3<f64>,
    vel: Vector3<f64>,
}

impl RestingSurface {
    /// The surface `fem` (at its current positions) resting with the mass of its enclosed volume at `density`
    /// (kg/m³); `None` when the surface does not enclose a volume (see [`enclosed_volume`]).
    pub fn new(fem: &FemSurface, density: f64) -> Option<RestingSurface> {
        let volume = enclosed_volume(&fem.positions, &fem.triangles)?;
        Some(RestingSurface {
            reference: fem.positions.clone(),
            mass: density * volume,
            scale: 1.0,
            shift: Vector3::zeros(),
            vel: Vector3::zeros(),
        })
    }

    /// Real mass (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Multiplies the mass (its inertia, not its weight) by `s`, as the stones' masses are scaled.
    pub fn scale_mass(&mut self, s: f64) {
        self.scale *= s;
    }

    /// Height (m) above the placed position.
    pub fn rise(&self) -> f64 {
        self.shift.z
    }

    /// Vertical velocity (m/s).
    pub fn velocity(&self) -> f64 {
        self.vel.z
    }

    /// Advances the surface by dt (s) under the stones' forces of the step just taken (`fem.nodal_forces`),
    /// its real weight in gravity `g` (m/s², its z component) and Cundall damping λ, its mass scaled, and
    /// moves `fem`'s nodes there.
    pub fn advance(&mut self, fem: &mut FemSurface, g: Vector3<f64>, lambda: f64, dt: f64) {
        let fz: f64 = fem.nodal_forces.iter().map(|f| f.z).sum();
        translate(
            &mut self.shift,
            &mut self.vel,
            Vector3::new(0.0, 0.0, fz + self.mass * g.z),
            self.scale * self.mass,
            Vector3::zeros(),
            lambda,
            dt,
        );
        for (p, r) in fem.positions.iter_mut().zip(&self.reference) {
            *p = r + self.shift;
        }
        fem.velocities.fill(self.vel);
    }

    /// Puts `fem`'s nodes back where the surface was placed, at rest; returns the rise (m) it had.
    pub fn release(self, fem: &mut FemSurface) -> f64 {
        fem.positions.copy_from_slice(&self.reference);
        fem.velocities.fill(Vector3::zeros());
        self.shift.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube's 12 triangles, outward, spanning [0, a]³ with z from z0.
    fn cube(a: f64, z0: f64) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
        let p = (0..8)
            .map(|i| {
                Vector3::new(
                    a * (i & 1) as f64,
                    a * ((i >> 1) & 1) as f64,
                    z0 + a * ((i >> 2) & 1) as f64,
                )
            })
            .collect();
        let quads = [
            [0, 2, 3, 1], // z = z0, outward -z
            [4, 5, 7, 6], // top
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = a
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = a
        ];
        let t = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        (p, t)
    }

    /// The enclosed volume is exact for a closed polyhedron (the formula is exact for planar triangles: only
    /// round-off, 1e-12 relative), whatever its height, and stays so without the vertical faces (the cut faces
    /// of a half sleeper); without its top it is refused.
    #[test]
    fn volume_of_a_cube_with_and_without_vertical_faces() {
        let (p, t) = cube(0.3, 1.7);
        let v = enclosed_volume(&p, &t).expect("closed");
        assert!((v - 0.027).abs() <= 1e-12 * 0.027, "{v}");
        let no_side: Vec<_> = t[..4].iter().chain(&t[6..]).copied().collect();
        let v = enclosed_volume(&p, &no_side).expect("closed over z");
        assert!((v - 0.027).abs() <= 1e-12 * 0.027, "{v}");
        let no_top: Vec<_> = t[..2].iter().chain(&t[4..]).copied().collect();
        assert_eq!(enclosed_volume(&p, &no_top), None);
    }
}
