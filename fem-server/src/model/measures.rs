//! Quantities read off the model's state: mean displacements and reactions of sets, the
//! external and applied loads, kinetic and strain energy, element stresses, and the current
//! positions and velocities of chosen nodes.

use rayon::prelude::*;

use super::Model;
use super::build::unknown_set;
use crate::assemble::{Assembler, Kinematics};
use crate::element;
use crate::error::Result;

impl Model {
    /// Mean displacement (m) of the nodes of a set or surface.
    pub fn mean_displacement(&self, set: &str) -> Result<[f64; 3]> {
        Ok(self.mean_displacement_of(&self.nodes_of(set)?))
    }

    /// Mean displacement (m) of the nodes `nodes` (e.g. [`Model::nodes_of`] of a set, kept).
    pub fn mean_displacement_of(&self, nodes: &[u32]) -> [f64; 3] {
        let mut s = [0.0; 3];
        for &i in nodes {
            for c in 0..3 {
                s[c] += self.u[i as usize][c];
            }
        }
        s.map(|x| x / nodes.len().max(1) as f64)
    }

    /// The nodes of a set or surface, ascending.
    pub fn nodes_of(&self, set: &str) -> Result<Vec<u32>> {
        self.mesh
            .nodes_of(set)
            .ok_or_else(|| unknown_set(&self.mesh, "monitor", set))
    }

    /// Current `[position x = X + u (m), velocity (m/s)]` of each node of `nodes`, global frame,
    /// into `out` (as far as it is long).
    ///
    /// The velocity given is the half-step velocity `v_{n-1/2} = (u_n - u_{n-1}) / dt` of the last
    /// step: it is the only velocity consistent with the positions that does not depend on the
    /// next nodal loads (not yet known to a coupling partner), and integrated over the step it
    /// gives exactly the surface's displacement increment, which is what the DEM's incremental
    /// shear law needs.
    pub fn node_kinematics(&self, nodes: &[u32], out: &mut [[[f64; 3]; 2]]) {
        for (o, &n) in out.iter_mut().zip(nodes) {
            let (x, u) = (self.mesh.nodes[n as usize], self.u[n as usize]);
            *o = [[x[0] + u[0], x[1] + u[1], x[2] + u[2]], self.v[n as usize]];
        }
    }

    /// Reaction force (N) of a set at the current state: the sum over its nodes of
    /// `f_int(u_n) - f_ext(t_n)`, i.e. the force the supports exert on the body (inertia of the
    /// supported nodes neglected, exact for fixed nodes).
    pub fn reaction(&self, set: &str) -> Result<[f64; 3]> {
        let nodes = self.nodes_of(set)?;
        let n = self.mesh.n_nodes();
        let mut fi = vec![[0.0; 3]; n];
        let mut fe = vec![[0.0; 3]; n];
        // A workspace of its own keeps this `&self`; same thread count, same sums as a step.
        Assembler::new(&self.el, rayon::current_num_threads())
            .internal_force(&self.el, &self.u, self.lame, self.kin, &mut fi);
        self.external_force(self.time, &mut fe);
        let mut r = [0.0; 3];
        for &i in &nodes {
            for c in 0..3 {
                r[c] += fi[i as usize][c] - fe[i as usize][c];
            }
        }
        Ok(r)
    }

    /// Total external load (N) at the current time: gravity + loads + nodal loads (summed
    /// source by source; a monitor of every coupled step, so without assembling the nodal vector).
    pub fn total_external_load(&self) -> [f64; 3] {
        let mut s = self.applied_load();
        for f in self.gravity.iter().chain(&self.nodal.forces) {
            for c in 0..3 {
                s[c] += f[c];
            }
        }
        s
    }

    /// Sum (N) of the prescribed nodal and surface loads at the current time: the external load
    /// without gravity and the nodal loads set from outside.
    pub fn applied_load(&self) -> [f64; 3] {
        let mut s = [0.0; 3];
        for l in &self.loads {
            let f = l.function.eval(self.time);
            for p in &l.force {
                for c in 0..3 {
                    s[c] += f * p[c];
                }
            }
        }
        s
    }

    /// Kinetic energy `sum m v^2 / 2` (J) with the half-step velocities v_{n-1/2}.
    pub fn kinetic_energy(&self) -> f64 {
        self.kinetic_energy_of(&self.v)
    }

    /// Kinetic energy (J) of a velocity field.
    pub fn kinetic_energy_of(&self, v: &[[f64; 3]]) -> f64 {
        v.iter()
            .zip(&self.mass)
            .map(|(v, m)| 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
            .sum()
    }

    /// Strain energy (J) at u_n (small-strain or St. Venant–Kirchhoff, as the model's mode).
    pub fn strain_energy(&self) -> f64 {
        let nl = self.kin == Kinematics::Nonlinear;
        // Fixed blocks summed in order: the result does not depend on rayon's work stealing.
        let partial: Vec<f64> = (0..self.el.len().div_ceil(4096))
            .into_par_iter()
            .map(|b| {
                (b * 4096..((b + 1) * 4096).min(self.el.len()))
                    .map(|e| {
                        self.el.vol[e]
                            * element::energy_density(
                                &self.el.disp_gradient(e, &self.u),
                                self.lame,
                                nl,
                            )
                    })
                    .sum::<f64>()
            })
            .collect();
        partial.iter().sum()
    }

    /// Cauchy stress per element (Pa), elements in solver order.
    pub fn element_stresses(&self) -> Vec<[[f64; 3]; 3]> {
        let nl = self.kin == Kinematics::Nonlinear;
        (0..self.el.len())
            .into_par_iter()
            .map(|e| element::cauchy_stress(&self.el.disp_gradient(e, &self.u), self.lame, nl))
            .collect()
    }
}
