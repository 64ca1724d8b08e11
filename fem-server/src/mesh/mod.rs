//! Tetrahedral mesh: nodes, 4-node tetrahedra, named node sets and named surfaces.
//!
//! Coordinates are in metres in the global frame. A tetrahedron `[a, b, c, d]` is positively
//! oriented when `((b - a) x (c - a)) . (d - a) > 0`; the solver only accepts such elements.

pub mod boxmesh;
pub mod gmsh;
pub mod hexsplit;
pub mod sleeper;

use std::collections::BTreeMap;

use crate::error::{FemError, Result};

/// A linear-tetrahedron mesh with named parts.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    /// Node reference coordinates X (m).
    pub nodes: Vec<[f64; 3]>,
    /// Tetrahedra as node indices (0-based), positively oriented.
    pub tets: Vec<[u32; 4]>,
    /// Source id of each tetrahedron (the Gmsh element tag, or 1-based index for generated meshes),
    /// used in error messages.
    pub tet_ids: Vec<u64>,
    /// Named node sets (sorted, unique node indices).
    pub node_sets: BTreeMap<String, Vec<u32>>,
    /// Named surfaces as triangles of node indices (orientation as given by the source).
    pub surfaces: BTreeMap<String, Vec<[u32; 3]>>,
}

/// Signed volume of the tetrahedron (a, b, c, d): `((b-a) x (c-a)) . (d-a) / 6`.
pub fn tet_volume(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    let e1 = sub(b, a);
    let e2 = sub(c, a);
    let e3 = sub(d, a);
    dot(cross(e1, e2), e3) / 6.0
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl Mesh {
    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Number of tetrahedra.
    pub fn n_tets(&self) -> usize {
        self.tets.len()
    }

    /// Total volume (m^3).
    pub fn volume(&self) -> f64 {
        self.tets
            .iter()
            .map(|t| {
                let p = t.map(|i| self.nodes[i as usize]);
                tet_volume(p[0], p[1], p[2], p[3])
            })
            .sum()
    }

    /// Checks node indices and rejects inverted or degenerate tetrahedra.
    ///
    /// A tetrahedron is degenerate when its volume is below `1e-12 * L^3`, with `L` its longest
    /// edge: such an element has a shape quality far below anything a mesher produces on purpose
    /// and would make the critical time step collapse.
    pub fn validate(&self) -> Result<()> {
        if self.tets.is_empty() {
            return Err(FemError::Mesh("the mesh has no tetrahedra".into()));
        }
        if self.tet_ids.len() != self.tets.len() {
            return Err(FemError::Mesh("tet_ids and tets differ in length".into()));
        }
        let n = self.nodes.len();
        for (k, t) in self.tets.iter().enumerate() {
            if let Some(&bad) = t.iter().find(|&&i| i as usize >= n) {
                return Err(FemError::Mesh(format!(
                    "tetrahedron {k} (source element {}) refers to node {bad}, but the mesh has {n} nodes",
                    self.tet_ids[k]
                )));
            }
            let p = t.map(|i| self.nodes[i as usize]);
            let vol = tet_volume(p[0], p[1], p[2], p[3]);
            let mut lmax2: f64 = 0.0;
            for i in 0..4 {
                for j in i + 1..4 {
                    let e = sub(p[i], p[j]);
                    lmax2 = lmax2.max(dot(e, e));
                }
            }
            let scale = lmax2 * lmax2.sqrt();
            let kind = if vol.is_nan() || vol.abs() <= 1e-12 * scale {
                Some("degenerate")
            } else if vol < 0.0 {
                Some("inverted")
            } else {
                None
            };
            if let Some(kind) = kind {
                return Err(FemError::BadElement {
                    index: k,
                    id: self.tet_ids[k],
                    kind,
                    volume: vol,
                    nodes: *t,
                });
            }
        }
        for (name, set) in &self.node_sets {
            if let Some(&bad) = set.iter().find(|&&i| i as usize >= n) {
                return Err(FemError::Mesh(format!(
                    "node set '{name}' refers to node {bad}, but the mesh has {n} nodes"
                )));
            }
        }
        Ok(())
    }

    /// Boundary triangles: faces used by exactly one tetrahedron, oriented so that
    /// `(v1 - v0) x (v2 - v0)` points out of the body. Ordered by (element, local face).
    pub fn boundary_faces(&self) -> Vec<[u32; 3]> {
        // Sort all faces by their node set; a face that occurs once is on the boundary.
        // (Sorting beats hashing here: 4 faces per tet, millions of tets.)
        let mut faces: Vec<([u32; 3], u32)> = Vec::with_capacity(4 * self.tets.len());
        for (e, t) in self.tets.iter().enumerate() {
            for (k, f) in oriented_faces(*t).into_iter().enumerate() {
                faces.push((sorted3(f), (4 * e + k) as u32));
            }
        }
        faces.sort_unstable();
        let mut single: Vec<u32> = Vec::new();
        let mut i = 0;
        while i < faces.len() {
            let mut j = i + 1;
            while j < faces.len() && faces[j].0 == faces[i].0 {
                j += 1;
            }
            if j == i + 1 {
                single.push(faces[i].1);
            }
            i = j;
        }
        single.sort_unstable();
        single
            .into_iter()
            .map(|id| oriented_faces(self.tets[id as usize / 4])[id as usize % 4])
            .collect()
    }

    /// Adds (or replaces) a node set and the boundary surface made of the boundary faces whose
    /// three nodes all satisfy `pred(X)`.
    pub fn add_part_where(
        &mut self,
        name: &str,
        boundary: &[[u32; 3]],
        pred: impl Fn([f64; 3]) -> bool,
    ) {
        let inside: Vec<bool> = self.nodes.iter().map(|&p| pred(p)).collect();
        let set: Vec<u32> = (0..self.nodes.len() as u32)
            .filter(|&i| inside[i as usize])
            .collect();
        let tris: Vec<[u32; 3]> = boundary
            .iter()
            .copied()
            .filter(|f| f.iter().all(|&i| inside[i as usize]))
            .collect();
        self.node_sets.insert(name.to_string(), set);
        self.surfaces.insert(name.to_string(), tris);
    }

    /// Node set by name, or, failing that, the nodes of the surface of that name.
    pub fn nodes_of(&self, name: &str) -> Option<Vec<u32>> {
        if let Some(s) = self.node_sets.get(name) {
            return Some(s.clone());
        }
        self.surfaces.get(name).map(|tris| {
            let mut v: Vec<u32> = tris.iter().flatten().copied().collect();
            v.sort_unstable();
            v.dedup();
            v
        })
    }

    /// Names of all node sets and surfaces, for error messages.
    pub fn part_names(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .node_sets
            .keys()
            .chain(self.surfaces.keys())
            .cloned()
            .collect();
        v.sort();
        v.dedup();
        v
    }
}

/// The four faces of a positively oriented tetrahedron, each counter-clockwise seen from outside.
pub fn oriented_faces(t: [u32; 4]) -> [[u32; 3]; 4] {
    let [a, b, c, d] = t;
    [[a, c, b], [a, b, d], [b, c, d], [a, d, c]]
}

pub(crate) fn sorted3(mut f: [u32; 3]) -> [u32; 3] {
    f.sort_unstable();
    f
}
