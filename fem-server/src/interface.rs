//! Coupling interface: outward boundary triangles of the mesh and the interface-node map.
//!
//! A pure selection, mesh + `[fem.interface]` -> [`Interface`]: the coupling adapter computes it
//! on the model's mesh and hands its nodes to the model as a nodal-load set
//! ([`crate::model::NodalLoads`]); the model itself knows nothing of the interface.

use std::collections::HashSet;

use crate::config::InterfaceConfig;
use crate::error::{FemError, Result};
use crate::mesh::{Mesh, sorted3};

/// The coupling surface.
#[derive(Debug, Clone, Default)]
pub struct Interface {
    /// Mesh node index of each interface node (ascending).
    pub nodes: Vec<u32>,
    /// Reference coordinates of the interface nodes (m).
    pub coords: Vec<[f64; 3]>,
    /// Triangles as indices into `nodes`, counter-clockwise seen from outside:
    /// `(v1 - v0) x (v2 - v0)` points out of the body.
    pub triangles: Vec<[u32; 3]>,
    /// Mesh node -> interface index, `u32::MAX` when the node is not on the interface.
    pub of_mesh_node: Vec<u32>,
}

impl Interface {
    /// Selects the boundary faces named by `cfg` (all of them by default). Give the model's mesh
    /// ([`crate::Model::mesh`], elements in solver order): the triangles come in the order of
    /// its boundary faces.
    pub fn new(mesh: &Mesh, cfg: &InterfaceConfig) -> Result<Self> {
        let boundary = mesh.boundary_faces();
        let mut faces: Vec<[u32; 3]> = if cfg.surfaces.is_empty() {
            boundary
        } else {
            let mut wanted: HashSet<[u32; 3]> = HashSet::new();
            for name in &cfg.surfaces {
                let tris = mesh.surfaces.get(name).ok_or_else(|| {
                    FemError::Config(format!(
                        "fem.interface.surfaces: no surface named '{name}' (known: {:?})",
                        mesh.surfaces.keys().collect::<Vec<_>>()
                    ))
                })?;
                wanted.extend(tris.iter().map(|&f| sorted3(f)));
            }
            // Orientation comes from the tets, whatever the source surface said.
            boundary
                .into_iter()
                .filter(|f| wanted.contains(&sorted3(*f)))
                .collect()
        };
        if let Some([lo, hi]) = cfg.within {
            faces.retain(|f| {
                let c = [0, 1, 2]
                    .map(|k| f.iter().map(|&i| mesh.nodes[i as usize][k]).sum::<f64>() / 3.0);
                (0..3).all(|k| c[k] >= lo[k] && c[k] <= hi[k])
            });
        }
        if faces.is_empty() {
            return Err(FemError::Config(format!(
                "fem.interface selects no boundary triangle (surfaces = {:?}{}; the mesh has {} boundary triangles): the stones would have nothing to touch",
                cfg.surfaces,
                cfg.within.map_or(String::new(), |[lo, hi]| format!(
                    ", within = [{lo:?}, {hi:?}]"
                )),
                mesh.boundary_faces().len()
            )));
        }
        Ok(Self::from_faces(mesh, &faces))
    }

    /// Builds the interface from outward faces given in mesh node indices.
    pub fn from_faces(mesh: &Mesh, faces: &[[u32; 3]]) -> Self {
        let mut nodes: Vec<u32> = faces.iter().flatten().copied().collect();
        nodes.sort_unstable();
        nodes.dedup();
        let mut of_mesh_node = vec![u32::MAX; mesh.n_nodes()];
        for (k, &n) in nodes.iter().enumerate() {
            of_mesh_node[n as usize] = k as u32;
        }
        let triangles = faces
            .iter()
            .map(|f| f.map(|i| of_mesh_node[i as usize]))
            .collect();
        let coords = nodes.iter().map(|&n| mesh.nodes[n as usize]).collect();
        Interface {
            nodes,
            coords,
            triangles,
            of_mesh_node,
        }
    }

    /// Each interface node's share in the surface `name` of `mesh`: the fraction of the node's
    /// interface triangles that belong to the surface. Over surfaces that tile the interface the
    /// shares of a node add up to 1, so the force each surface receives (Σ share × nodal force)
    /// adds up to the whole.
    pub fn surface_shares(&self, mesh: &Mesh, name: &str) -> Result<Vec<f64>> {
        let surface: HashSet<[u32; 3]> = mesh
            .surfaces
            .get(name)
            .ok_or_else(|| {
                FemError::Config(format!(
                    "fem.output.contact_force: no surface named '{name}' (known: {:?})",
                    mesh.surfaces.keys().collect::<Vec<_>>()
                ))
            })?
            .iter()
            .map(|&f| sorted3(f))
            .collect();
        let mut mine = vec![0u32; self.len()];
        let mut all = vec![0u32; self.len()];
        for t in &self.triangles {
            let in_surface = surface.contains(&sorted3(t.map(|i| self.nodes[i as usize])));
            for &i in t {
                all[i as usize] += 1;
                mine[i as usize] += in_surface as u32;
            }
        }
        Ok(mine
            .iter()
            .zip(&all)
            .map(|(&m, &a)| if a == 0 { 0.0 } else { m as f64 / a as f64 })
            .collect())
    }

    /// Number of interface nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when no face was selected.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}
