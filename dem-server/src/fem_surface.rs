//! FEM particles: the interface triangles of a FEM body, extruded into it as prisms.
//!
//! Triangle (v0, v1, v2) has outward normal n = (v1−v0)×(v2−v0)/|…| (out of the FEM body). Its prism is
//! {x : n·(x−v0) ≤ 0, n·(x−v0) ≥ −t, inside the three side planes}, thickness t = factor·√(2A_ref) fixed from
//! the reference area. Across an edge shared with a neighbour the side plane is the bisector of the two
//! faces (the plane through the edge that halves the dihedral angle), across a free edge the plane through
//! the edge along n. So the prisms tile the body's skin, every point of it in the prism of the face nearest
//! to it, and a stone's overlap V = Σ Vᵢ is counted once: the contact forces Σ kn·Vᵢ·(−nᵢ) at the overlaps'
//! centroids are then the gradient of the potential kn·∫ (depth below the nearest face) dV, and a stone
//! that bounces off an edge leaves with the energy it came with. (Side planes along n overlap inside a
//! convex edge, where both prisms count the body's corner, and leave a gap inside a concave one: a stone
//! rolled over a 90° edge then gained up to 20× its energy, see `dem-server/tests/fem_particles.rs`.)
//! Contact forces are split to the nodes by the barycentric weights of the contact point projected on the
//! triangle (clamped to it), and the triangle's velocity at that point is the same interpolation of the
//! nodal velocities, so Σ nodal forces = Σ contact forces exactly (Σ wᵢ = 1).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{DemError, Result};

/// Version of the prisms' geometry, part of the cache key of a bed deposited against them (a bay): 2 since
/// the sides at shared edges are the faces' bisectors (1: along the normals).
pub const PRISM_VERSION: u32 = 2;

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
/// doc), as the convex region {x : nⱼ·x ≤ dⱼ} of its 5 clip planes (world frame, m): the triangle's, the
/// bottom's and one side plane per edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prism {
    /// Triangle corners (m).
    pub corners: [Vector3<f64>; 3],
    /// Thickness t (m).
    pub thickness: f64,
    planes: [(Vector3<f64>, f64); 5],
}

impl Prism {
    /// The right prism of thickness t under triangle `corners`: side planes through the edges along n.
    pub fn new(corners: [Vector3<f64>; 3], thickness: f64) -> Prism {
        Prism {
            corners,
            thickness,
            planes: prism_planes(&corners, thickness),
        }
    }

    /// Replaces the side plane of edge `e` (v_e → v_(e+1)) by the bisector of this face and the neighbour's
    /// face of unit outward normal `nm` across it; kept when the faces are coplanar or fold flat onto each
    /// other (the bisector would not separate them).
    fn bisect(&mut self, e: usize, nm: &Vector3<f64>) {
        let c = &self.corners;
        let (a, b, third) = (c[e], c[(e + 1) % 3], c[(e + 2) % 3]);
        let n = triangle_normal(c);
        let edge = b - a;
        // The bisector contains the edge and n + nm; its normal is along n − nm, turned away from the face.
        let Some(mut s) = (n - nm).try_normalize(1e-9) else {
            return;
        };
        let inside = s.dot(&(third - a));
        if inside.abs() <= 1e-9 * edge.norm() {
            return;
        }
        if inside > 0.0 {
            s = -s;
        }
        self.planes[2 + e] = (s, s.dot(&a));
    }

    /// The clip planes (n·x ≤ d, world frame, m).
    pub fn planes(&self) -> &[(Vector3<f64>, f64)] {
        &self.planes
    }

    /// The 6 corners of the prism (m): the triangle's, then where the two side planes through each corner meet
    /// the bottom plane; their convex hull is the prism. A bottom corner is kept within 4 t of its top corner:
    /// only folds of more than about 150° (knife edges) tilt a corner's line that far, and a prism's bounding
    /// box should not run away there.
    pub fn vertices(&self) -> [Vector3<f64>; 6] {
        let c = &self.corners;
        let n = triangle_normal(c);
        let t = self.thickness;
        let bottom = |i: usize| {
            // Side planes of the edges into and out of corner i: (i−1 → i) and (i → i+1).
            let (sa, sb) = (self.planes[2 + (i + 2) % 3].0, self.planes[2 + i].0);
            let d = sa.cross(&sb);
            let along = n.dot(&d);
            if along.abs() < 1e-12 * d.norm().max(1e-300) {
                return c[i] - t * n;
            }
            let step = d * (-t / along);
            c[i] + step * (4.0 * t / step.norm()).min(1.0)
        };
        [c[0], c[1], c[2], bottom(0), bottom(1), bottom(2)]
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
    /// Per triangle, for its edges v0→v1, v1→v2, v2→v0: the neighbour across the edge ([`NO_NEIGHBOUR`] for
    /// none), whose face and this one's bisector is the prism's side there, see [`edge_neighbours`].
    pub neighbours: Vec<[u32; 3]>,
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
            neighbours: edge_neighbours(triangles),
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

    /// Prism k at the current positions: [`Prism::new`] of the triangle, its side at each
    /// [`FemSurface::neighbours`] edge the bisector with the neighbour's current face.
    pub fn prism(&self, k: usize) -> Prism {
        let mut p = Prism::new(self.corners(k), self.thickness[k]);
        for (e, &m) in self.neighbours.get(k).into_iter().flatten().enumerate() {
            if m != NO_NEIGHBOUR {
                p.bisect(e, &triangle_normal(&self.corners(m as usize)));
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

    /// The 6 vertices of prism k (top triangle then bottom), see [`Prism::vertices`].
    pub fn prism_vertices(&self, k: usize) -> [Vector3<f64>; 6] {
        self.prism(k).vertices()
    }
}

/// No neighbour across an edge.
pub const NO_NEIGHBOUR: u32 = u32::MAX;

/// For every triangle and edge (v0→v1, v1→v2, v2→v0), the neighbour across the edge, else [`NO_NEIGHBOUR`]:
/// the triangle that has the edge traversed the other way (consistently oriented surfaces). An edge of three
/// or more triangles, or one traversed twice the same way (an inconsistently oriented surface), has none.
pub fn edge_neighbours(triangles: &[[u32; 3]]) -> Vec<[u32; 3]> {
    // Directed edge -> the triangle that has it.
    let mut edges: std::collections::HashMap<(u32, u32), u32> =
        std::collections::HashMap::with_capacity(3 * triangles.len());
    for (k, t) in triangles.iter().enumerate() {
        for e in 0..3 {
            let key = (t[e], t[(e + 1) % 3]);
            edges
                .entry(key)
                .and_modify(|v| *v = NO_NEIGHBOUR)
                .or_insert(k as u32);
        }
    }
    triangles
        .iter()
        .enumerate()
        .map(|(k, t)| {
            std::array::from_fn(|e| {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                match (edges.get(&(b, a)), edges.get(&(a, b))) {
                    (Some(&m), Some(&own))
                        if m != NO_NEIGHBOUR && m as usize != k && own as usize == k =>
                    {
                        m
                    }
                    _ => NO_NEIGHBOUR,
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
