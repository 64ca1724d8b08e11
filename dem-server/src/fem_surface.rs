//! FEM particles: the interface triangles of a FEM body, extruded into it as prisms.
//!
//! Triangle (v0, v1, v2) has outward normal n = (v1−v0)×(v2−v0)/|…| (out of the FEM body). Its prism is
//! {x : n·(x−v0) ≤ 0, n·(x−v0) ≥ −t, inside the three side planes}, thickness t = factor·√(2A_ref) fixed from
//! the reference area. Contact forces are split to the nodes by the barycentric weights of the contact point
//! projected on the triangle (clamped to it), and the triangle's velocity at that point is the same
//! interpolation of the nodal velocities, so Σ nodal forces = Σ contact forces exactly (Σ wᵢ = 1).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{DemError, Result};

/// The FEM interface as seen by the DEM.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FemSurface {
    pub triangles: Vec<[u32; 3]>,
    /// Current node positions (m).
    pub positions: Vec<Vector3<f64>>,
    /// Current node velocities (m/s).
    pub velocities: Vec<Vector3<f64>>,
    /// Prism thickness per triangle (m).
    pub thickness: Vec<f64>,
    /// Force by the stones on each node during the last step (N).
    pub nodal_forces: Vec<Vector3<f64>>,
    /// Material group index of the FEM particles.
    pub material: u32,
}

impl FemSurface {
    /// Creates the surface from reference positions and triangles (indices into the node list).
    pub fn new(
        positions: &[[f64; 3]],
        triangles: &[[u32; 3]],
        thickness_factor: f64,
        material: u32,
    ) -> Result<Self> {
        let pos: Vec<Vector3<f64>> = positions.iter().map(|p| Vector3::from(*p)).collect();
        let mut thickness = Vec::with_capacity(triangles.len());
        for (k, t) in triangles.iter().enumerate() {
            if t.iter().any(|&i| i as usize >= pos.len()) {
                return Err(DemError::Size(format!(
                    "triangle {k} refers to node beyond {}",
                    pos.len()
                )));
            }
            let [a, b, c] = t.map(|i| pos[i as usize]);
            let twice_area = (b - a).cross(&(c - a)).norm();
            if !(twice_area > 0.0) {
                return Err(DemError::InvalidShape(format!(
                    "FEM triangle {k} has zero area"
                )));
            }
            thickness.push(thickness_factor * twice_area.sqrt());
        }
        Ok(FemSurface {
            triangles: triangles.to_vec(),
            velocities: vec![Vector3::zeros(); pos.len()],
            nodal_forces: vec![Vector3::zeros(); pos.len()],
            positions: pos,
            thickness,
            material,
        })
    }

    /// Moves and reshapes the triangles.
    pub fn set_kinematics(
        &mut self,
        positions: &[[f64; 3]],
        velocities: &[[f64; 3]],
    ) -> Result<()> {
        let n = self.positions.len();
        if positions.len() != n || velocities.len() != n {
            return Err(DemError::Size(format!(
                "FEM kinematics: {} positions and {} velocities for {n} nodes",
                positions.len(),
                velocities.len()
            )));
        }
        for (d, s) in self.positions.iter_mut().zip(positions) {
            *d = Vector3::from(*s);
        }
        for (d, s) in self.velocities.iter_mut().zip(velocities) {
            *d = Vector3::from(*s);
        }
        Ok(())
    }

    /// Corner positions of triangle k.
    pub fn corners(&self, k: usize) -> [Vector3<f64>; 3] {
        self.triangles[k].map(|i| self.positions[i as usize])
    }

    /// The 6 vertices of prism k (top triangle then bottom).
    pub fn prism_vertices(&self, k: usize) -> [Vector3<f64>; 6] {
        let [a, b, c] = self.corners(k);
        let n = (b - a).cross(&(c - a)).normalize() * self.thickness[k];
        [a, b, c, a - n, b - n, c - n]
    }
}

/// Unit outward normal of triangle (a, b, c).
pub fn triangle_normal(c: &[Vector3<f64>; 3]) -> Vector3<f64> {
    (c[1] - c[0])
        .cross(&(c[2] - c[0]))
        .try_normalize(0.0)
        .unwrap_or_else(Vector3::z)
}

/// The 5 clip planes (n·x ≤ d) of the prism under triangle `c` with thickness t.
pub fn prism_planes(c: &[Vector3<f64>; 3], t: f64) -> [(Vector3<f64>, f64); 5] {
    let n = triangle_normal(c);
    let side = |i: usize, j: usize| {
        let s = (c[j] - c[i]).cross(&n).try_normalize(0.0).unwrap_or(n);
        (s, s.dot(&c[i]))
    };
    [
        (n, n.dot(&c[0])),
        (-n, -n.dot(&c[0]) + t),
        side(0, 1),
        side(1, 2),
        side(2, 0),
    ]
}

/// Barycentric weights of the projection of x on triangle c, clamped to the triangle (non-negative, sum 1).
pub fn barycentric_clamped(c: &[Vector3<f64>; 3], x: &Vector3<f64>) -> [f64; 3] {
    let e1 = c[1] - c[0];
    let e2 = c[2] - c[0];
    let p = x - c[0];
    let (d11, d12, d22) = (e1.dot(&e1), e1.dot(&e2), e2.dot(&e2));
    let (p1, p2) = (p.dot(&e1), p.dot(&e2));
    let det = d11 * d22 - d12 * d12;
    if !(det > 0.0) {
        return [1.0 / 3.0; 3];
    }
    let w1 = (d22 * p1 - d12 * p2) / det;
    let w2 = (d11 * p2 - d12 * p1) / det;
    let mut w = [(1.0 - w1 - w2).max(0.0), w1.max(0.0), w2.max(0.0)];
    let s = w[0] + w[1] + w[2];
    if s > 0.0 {
        w.iter_mut().for_each(|x| *x /= s);
    } else {
        w = [1.0 / 3.0; 3];
    }
    w
}
