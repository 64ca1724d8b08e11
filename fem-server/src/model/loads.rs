//! What acts on the model besides its inertia and stiffness: prescribed motions, the config's
//! nodal and surface loads scaled by their time functions, and the [`NodalLoads`] set from
//! outside; and the external force f_ext(t) they sum to.

use std::collections::{HashMap, HashSet};

use super::Model;
use super::build::unknown_set;
use crate::config::{FemConfig, FixedConfig};
use crate::error::{FemError, Result};
use crate::mesh::{Mesh, cross, sorted3, sub};
use crate::timefn::TimeFunction;

/// Forces on a list of nodes, scaled by a time function.
#[derive(Debug, Clone)]
pub(super) struct TimedLoad {
    nodes: Vec<u32>,
    /// Force per node at `function = 1` (N, global frame).
    pub(super) force: Vec<[f64; 3]>,
    pub(super) function: TimeFunction,
}

/// Prescribed displacements on a list of degrees of freedom (node * 3 + component).
#[derive(Debug, Clone)]
pub(super) struct Prescribed {
    dofs: Vec<u32>,
    values: Vec<f64>,
    function: TimeFunction,
}

/// Forces (N, global frame) on a set of mesh nodes, given from outside the model (e.g. a
/// coupling partner's contact forces) and held constant until replaced. They add to the
/// external force after gravity and the config's loads.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodalLoads {
    /// Mesh node index of each loaded node.
    pub nodes: Vec<u32>,
    /// Force on each node of `nodes`, in the same order (N, global frame).
    pub forces: Vec<[f64; 3]>,
}

impl NodalLoads {
    /// Zero forces on `nodes`.
    pub fn zero(nodes: Vec<u32>) -> Self {
        let forces = vec![[0.0; 3]; nodes.len()];
        NodalLoads { nodes, forces }
    }

    /// Number of loaded nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when no node is loaded.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}

/// The prescribed dofs of the `[[fem.fixed]]` entries (config already validated); their inverse
/// masses are set to 0, so that the update leaves them to the prescription.
pub(super) fn prescribed(
    mesh: &Mesh,
    fixed: &[FixedConfig],
    inv_m: &mut [[f64; 3]],
) -> Result<Vec<Prescribed>> {
    let mut prescribed = Vec::new();
    for (k, f) in fixed.iter().enumerate() {
        let key = format!("fem.fixed[{k}]");
        let nodes = mesh
            .nodes_of(&f.set)
            .ok_or_else(|| unknown_set(mesh, &format!("{key}.set"), &f.set))?;
        let comps = f.component_indices(&key)?;
        let mut p = Prescribed {
            dofs: vec![],
            values: vec![],
            function: f.function.clone(),
        };
        for &i in &nodes {
            for &c in &comps {
                inv_m[i as usize][c] = 0.0;
                p.dofs.push(i * 3 + c as u32);
                p.values.push(f.value[c]);
            }
        }
        prescribed.push(p);
    }
    Ok(prescribed)
}

/// The `[[fem.nodal_loads]]` and then the `[[fem.surface_loads]]` as nodal forces (config
/// already validated).
pub(super) fn timed_loads(mesh: &Mesh, cfg: &FemConfig) -> Result<Vec<TimedLoad>> {
    let mut loads = Vec::new();
    for (k, l) in cfg.nodal_loads.iter().enumerate() {
        let key = format!("fem.nodal_loads[{k}]");
        let nodes = mesh
            .nodes_of(&l.set)
            .ok_or_else(|| unknown_set(mesh, &format!("{key}.set"), &l.set))?;
        let share = if l.total {
            1.0 / nodes.len().max(1) as f64
        } else {
            1.0
        };
        loads.push(TimedLoad {
            force: vec![l.force.map(|x| x * share); nodes.len()],
            nodes,
            function: l.function.clone(),
        });
    }
    for (k, s) in cfg.surface_loads.iter().enumerate() {
        let key = format!("fem.surface_loads[{k}]");
        let tris = mesh.surfaces.get(&s.surface).ok_or_else(|| {
            FemError::Config(format!("{key}.surface: no surface named '{}'", s.surface))
        })?;
        loads.push(surface_load(
            mesh,
            tris,
            s.traction,
            s.pressure,
            s.function.clone(),
        ));
    }
    Ok(loads)
}

/// Lumps `traction - pressure * n` (Pa) over each triangle to its vertices (area / 3 each).
/// The normal n is taken from the tets' outward orientation of the face.
fn surface_load(
    mesh: &Mesh,
    tris: &[[u32; 3]],
    traction: [f64; 3],
    pressure: f64,
    function: TimeFunction,
) -> TimedLoad {
    let boundary: HashMap<[u32; 3], [u32; 3]> = mesh
        .boundary_faces()
        .into_iter()
        .map(|f| (sorted3(f), f))
        .collect();
    let mut force = vec![[0.0; 3]; mesh.n_nodes()];
    let mut used = HashSet::new();
    for t in tris {
        let f = boundary.get(&sorted3(*t)).copied().unwrap_or(*t);
        let p = f.map(|i| mesh.nodes[i as usize]);
        let an = cross(sub(p[1], p[0]), sub(p[2], p[0])); // 2 * area * n
        for &i in &f {
            used.insert(i);
            for c in 0..3 {
                let area = 0.5 * (an[0] * an[0] + an[1] * an[1] + an[2] * an[2]).sqrt();
                force[i as usize][c] += (traction[c] * area - pressure * 0.5 * an[c]) / 3.0;
            }
        }
    }
    let mut nodes: Vec<u32> = used.into_iter().collect();
    nodes.sort_unstable();
    TimedLoad {
        force: nodes.iter().map(|&i| force[i as usize]).collect(),
        nodes,
        function,
    }
}

impl Model {
    /// Sets the forces from outside the model (N, global frame, one per node of `loads.nodes`),
    /// replacing the previous set; they are held until replaced. Refuses a force count that
    /// differs from the node count, or a node the mesh does not have.
    pub fn set_nodal_loads(&mut self, loads: &NodalLoads) -> Result<()> {
        if loads.forces.len() != loads.nodes.len() {
            return Err(FemError::Config(format!(
                "nodal loads: got {} forces for {} nodes",
                loads.forces.len(),
                loads.nodes.len()
            )));
        }
        let n = self.mesh.n_nodes();
        if let Some(&i) = loads.nodes.iter().find(|&&i| i as usize >= n) {
            return Err(FemError::Config(format!(
                "nodal loads: node {i} is not in the mesh ({n} nodes)"
            )));
        }
        // `clone_from` keeps the allocations: the set is replaced every coupled step.
        self.nodal.nodes.clone_from(&loads.nodes);
        self.nodal.forces.clone_from(&loads.forces);
        Ok(())
    }

    /// Replaces the forces of the held nodal-load set, node by node in its order (N, global
    /// frame): the per-step update of a coupling load on fixed nodes, without copying the nodes.
    pub fn set_nodal_forces(&mut self, forces: &[[f64; 3]]) -> Result<()> {
        if forces.len() != self.nodal.nodes.len() {
            return Err(FemError::Config(format!(
                "nodal loads: got {} forces for {} nodes",
                forces.len(),
                self.nodal.nodes.len()
            )));
        }
        self.nodal.forces.copy_from_slice(forces);
        Ok(())
    }

    /// The forces set from outside by [`Model::set_nodal_loads`] (none at first).
    pub fn nodal_loads(&self) -> &NodalLoads {
        &self.nodal
    }

    /// f_ext(t) = gravity + loads * f(t) + nodal loads, into `out`.
    pub(super) fn external_force(&self, t: f64, out: &mut [[f64; 3]]) {
        out.copy_from_slice(&self.gravity);
        for l in &self.loads {
            let s = l.function.eval(t);
            for (&i, f) in l.nodes.iter().zip(&l.force) {
                let o = &mut out[i as usize];
                o[0] += s * f[0];
                o[1] += s * f[1];
                o[2] += s * f[2];
            }
        }
        for (&i, f) in self.nodal.nodes.iter().zip(&self.nodal.forces) {
            let o = &mut out[i as usize];
            o[0] += f[0];
            o[1] += f[1];
            o[2] += f[2];
        }
    }

    /// The initial state of the prescribed dofs: `u = value * f(0)`, `v = 0`.
    pub(super) fn impose_prescribed_initial(&mut self) {
        for p in &self.prescribed {
            let s = p.function.eval(0.0);
            for (&d, &val) in p.dofs.iter().zip(&p.values) {
                self.u[d as usize / 3][d as usize % 3] = val * s;
                self.v[d as usize / 3][d as usize % 3] = 0.0;
            }
        }
    }

    /// After the update of a step from `t` to `t1 = t + dt`: the prescribed dofs get
    /// `u = value * f(t1)` and `v = value * (f(t1) - f(t)) / dt`.
    pub(super) fn impose_prescribed_step(&mut self, t: f64, t1: f64, dt: f64) {
        for p in &self.prescribed {
            let s = p.function.eval(t1);
            let s0 = p.function.eval(t);
            for (&d, &val) in p.dofs.iter().zip(&p.values) {
                let (i, c) = (d as usize / 3, d as usize % 3);
                self.u[i][c] = val * s;
                self.v[i][c] = val * (s - s0) / dt;
            }
        }
    }
}
