//! FEM particles: the interface triangles of a FEM body, extruded into it as prisms.
//!
//! Triangle (v0, v1, v2) has outward normal n = (v1−v0)×(v2−v0)/|…| (out of the FEM body). Its prism is
//! {x : n·(x−v0) ≤ 0, n·(x−v0) ≥ −t, inside the three side planes}, thickness t = factor·√(2A_ref) fixed from
//! the reference area. Where the surface folds sharply (a convex edge whose faces meet at less than 90°,
//! such as the base and a sloped side of a sleeper), the prism extruded along −n would reach past the
//! neighbouring face, out of the body; there the neighbour's plane bounds the prism as well
//! ([`FemSurface::prism`]). Contact forces are split to the nodes by the barycentric weights of the
//! contact point projected on the triangle (clamped to it), and the triangle's velocity at that point is the
//! same interpolation of the nodal velocities, so Σ nodal forces = Σ contact forces exactly (Σ wᵢ = 1).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{DemError, Result};

/// Default prism thickness relative to √(2A) (`[dem] fem_thickness_factor`, and the `dem-server contact`
/// tool's triangles without a `thickness`).
pub const DEFAULT_THICKNESS_FACTOR: f64 = 0.5;

/// Prism thickness t = factor·√(2A) (m) of triangle `c` of area A (m²); `None` when the area is not > 0.
pub fn prism_thickness(c: &[Vector3<f64>; 3], factor: f64) -> Option<f64> {
    let twice_area = (c[1] - c[0]).cross(&(c[2] - c[0])).norm();
    if !(twice_area > 0.0) {
        return None;
    }
    Some(factor * twice_area.sqrt())
}

/// One FEM particle: the prism of thickness t under triangle `corners` (outward normal n, see the module
/// doc), as the convex region {x : nⱼ·x ≤ dⱼ} of its clip planes (world frame, m): the 5 of
/// [`prism_planes`], and up to 3 planes of wedge neighbours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prism {
    /// Triangle corners (m).
    pub corners: [Vector3<f64>; 3],
    /// Thickness t (m).
    pub thickness: f64,
    planes: [(Vector3<f64>, f64); 8],
    len: usize,
}

impl Prism {
    /// The prism of thickness t under triangle `corners`, bounded by its own 5 planes only.
    pub fn new(corners: [Vector3<f64>; 3], thickness: f64) -> Prism {
        let mut planes = [(Vector3::zeros(), 0.0); 8];
        planes[..5].copy_from_slice(&prism_planes(&corners, thickness));
        Prism {
            corners,
            thickness,
            planes,
            len: 5,
        }
    }

    /// Bounds the prism by one more plane (n·x ≤ d); at most 3 are added.
    fn bound(&mut self, plane: (Vector3<f64>, f64)) {
        self.planes[self.len] = plane;
        self.len += 1;
    }

    /// The clip planes (n·x ≤ d, world frame, m).
    pub fn planes(&self) -> &[(Vector3<f64>, f64)] {
        &self.planes[..self.len]
    }
}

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
    /// Per triangle, for its edges v0→v1, v1→v2, v2→v0: the neighbour across the edge whose plane also
    /// bounds the prism ([`NO_WEDGE`] for none), see [`wedge_neighbours`].
    pub wedge: Vec<[u32; 3]>,
    /// Force by the stones on each node during the last step (N).
    pub nodal_forces: Vec<Vector3<f64>>,
    /// Material group index of the FEM particles.
    pub material: u32,
}

impl FemSurface {
    /// Nodal forces (N) of triangle k that carry the moment `m` (N·m, normal to the triangle, as the
    /// twisting moment of a prism contact is): fᵢ = m × rᵢ / Σ|rⱼ|², rᵢ the corners from the triangle's
    /// centroid. They sum to zero and their moment is m, so the force the FEM receives is unchanged.
    pub fn couple(&self, k: usize, m: &Vector3<f64>) -> [Vector3<f64>; 3] {
        let t = self.triangles[k];
        let p = t.map(|i| self.positions[i as usize]);
        let c = (p[0] + p[1] + p[2]) / 3.0;
        let r = p.map(|q| q - c);
        let s: f64 = r.iter().map(|x| x.norm_squared()).sum();
        if !(s > 0.0) || *m == Vector3::zeros() {
            return [Vector3::zeros(); 3];
        }
        r.map(|x| m.cross(&x) / s)
    }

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
            let th = prism_thickness(&t.map(|i| pos[i as usize]), thickness_factor)
                .ok_or_else(|| DemError::InvalidShape(format!("FEM triangle {k} has zero area")))?;
            thickness.push(th);
        }
        Ok(FemSurface {
            wedge: wedge_neighbours(&pos, triangles),
            triangles: triangles.to_vec(),
            velocities: vec![Vector3::zeros(); pos.len()],
            nodal_forces: vec![Vector3::zeros(); pos.len()],
            positions: pos,
            thickness,
            material,
        })
    }

    /// Moves and reshapes the triangles.
    pub fn set_kinematics(&mut self, kinematics: &[[[f64; 3]; 2]]) -> Result<()> {
        let n = self.positions.len();
        if kinematics.len() != n {
            return Err(DemError::Size(format!(
                "FEM kinematics: {} positions and velocities for {n} nodes",
                kinematics.len()
            )));
        }
        for (d, [x, _]) in self.positions.iter_mut().zip(kinematics) {
            *d = Vector3::from(*x);
        }
        for (d, [_, v]) in self.velocities.iter_mut().zip(kinematics) {
            *d = Vector3::from(*v);
        }
        Ok(())
    }

    /// Corner positions of triangle k.
    pub fn corners(&self, k: usize) -> [Vector3<f64>; 3] {
        self.triangles[k].map(|i| self.positions[i as usize])
    }

    /// Prism k at the current positions: [`Prism::new`] of the triangle, bounded by the current plane of each
    /// [`FemSurface::wedge`] neighbour.
    pub fn prism(&self, k: usize) -> Prism {
        let mut p = Prism::new(self.corners(k), self.thickness[k]);
        for &m in self.wedge.get(k).into_iter().flatten() {
            if m != NO_WEDGE {
                let cm = self.corners(m as usize);
                let n = triangle_normal(&cm);
                p.bound((n, n.dot(&cm[0])));
            }
        }
        p
    }

    /// Velocity (m/s) of triangle k's point with barycentric weights `w`: the same interpolation of the nodal
    /// velocities.
    pub fn velocity_at(&self, k: usize, w: &[f64; 3]) -> Vector3<f64> {
        let tri = self.triangles[k];
        (0..3)
            .map(|i| self.velocities[tri[i] as usize] * w[i])
            .sum::<Vector3<f64>>()
    }

    /// The 6 vertices of prism k (top triangle then bottom).
    pub fn prism_vertices(&self, k: usize) -> [Vector3<f64>; 6] {
        let [a, b, c] = self.corners(k);
        let n = (b - a).cross(&(c - a)).normalize() * self.thickness[k];
        [a, b, c, a - n, b - n, c - n]
    }
}

/// No wedge neighbour across an edge.
pub const NO_WEDGE: u32 = u32::MAX;

/// For every triangle and edge (v0→v1, v1→v2, v2→v0), the neighbour across the edge when the edge is convex
/// and the two outward normals turn by more than 60° (n·n' < 1/2), else [`NO_WEDGE`]. A prism reaches past the
/// neighbour's plane only when the turn exceeds 90° (the faces meet at less than 90°); the margin keeps a
/// deforming body's wedges. Neighbours are found by the shared edge traversed the other way (consistently
/// oriented surfaces; edges of three or more triangles have none). Convexity: this triangle's third vertex
/// lies strictly inside the neighbour's plane (by more than 1e-9 of the edge's length).
pub fn wedge_neighbours(pos: &[Vector3<f64>], triangles: &[[u32; 3]]) -> Vec<[u32; 3]> {
    // Directed edge -> the triangle that has it.
    let mut edges: std::collections::HashMap<(u32, u32), u32> =
        std::collections::HashMap::with_capacity(3 * triangles.len());
    for (k, t) in triangles.iter().enumerate() {
        for e in 0..3 {
            let key = (t[e], t[(e + 1) % 3]);
            // A repeated directed edge marks a non-manifold or inconsistently oriented surface.
            edges
                .entry(key)
                .and_modify(|v| *v = NO_WEDGE)
                .or_insert(k as u32);
        }
    }
    triangles
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let ck = t.map(|i| pos[i as usize]);
            let nk = triangle_normal(&ck);
            std::array::from_fn(|e| {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                let Some(&m) = edges.get(&(b, a)) else {
                    return NO_WEDGE;
                };
                if m == NO_WEDGE || m as usize == k || edges.get(&(a, b)) != Some(&(k as u32)) {
                    return NO_WEDGE;
                }
                let cm = triangles[m as usize].map(|i| pos[i as usize]);
                let nm = triangle_normal(&cm);
                let third = ck[(e + 2) % 3];
                let edge_len = (ck[(e + 1) % 3] - ck[e]).norm();
                let convex = nm.dot(&(third - ck[e])) < -1e-9 * edge_len;
                if convex && nk.dot(&nm) < 0.5 {
                    m
                } else {
                    NO_WEDGE
                }
            })
        })
        .collect()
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
