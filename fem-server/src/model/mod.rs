//! The explicit dynamics model: central differences with lumped mass and mass-proportional
//! damping (the scheme of OOFEM's NlDEIDynamic).
//!
//! With nodal masses m, damping `C = alpha M`, internal force f_int and external force f_ext:
//!
//! ```text
//! h         = (dt_{n-1/2} + dt_{n+1/2}) / 2          (dt_{-1/2} = 0: the first step is a half kick)
//! v_{n+1/2} = ((1 - alpha h/2) v_{n-1/2} + h (f_ext(t_n) - f_int(u_n)) / m) / (1 + alpha h/2)
//! u_{n+1}   = u_n + dt_{n+1/2} v_{n+1/2}
//! ```
//!
//! For a constant dt this is exactly `M (u_{n+1} - 2u_n + u_{n-1})/dt^2 + alpha M (u_{n+1} - u_{n-1})/(2dt)
//! + f_int(u_n) = f_ext(t_n)`. Fixed degrees of freedom have zero inverse mass; prescribed ones are
//! overwritten with `value * f(t_{n+1})` after the update.
//!
//! This module holds the state and the step; the rest of the model is in rooms of its own:
//! - `build`: the mesh of a config and the model built on it (mass, constraints, loads);
//! - `loads`: prescribed motions, time-scaled loads and the [`NodalLoads`] set from outside
//!   (e.g. a coupling partner's forces), and the external force they sum to;
//! - `measures`: quantities read off the state (mean displacements, reactions, loads, energies,
//!   stresses, node positions and velocities);
//! - `checkpoint`: the save/restore codec of the dynamic state;
//! - `stability`: the critical step and the checks of a step size.

mod build;
mod checkpoint;
mod loads;
mod measures;
mod stability;

pub use build::{build_mesh, source_mesh};
pub use checkpoint::CHECKPOINT_VERSION;
pub use loads::NodalLoads;

use rayon::prelude::*;

use crate::assemble::{Assembler, Kinematics};
use crate::element::{Elements, Lame};
use crate::error::{FemError, Result};
use crate::material::Material;
use crate::mesh::Mesh;
use loads::{Prescribed, TimedLoad};

/// An explicit FEM model with its state.
#[derive(Debug, Clone)]
pub struct Model {
    mesh: Mesh,
    el: Elements,
    material: Material,
    lame: Lame,
    kin: Kinematics,
    damping: f64,
    /// Stiffness-proportional damping beta (s): the internal force is taken at u + beta·v.
    beta: f64,
    /// Scratch for u + beta·v (empty when beta = 0).
    u_damped: Vec<[f64; 3]>,
    safety: f64,
    /// Lumped nodal mass (kg).
    mass: Vec<f64>,
    /// Inverse mass per dof, 0 on fixed and prescribed dofs (1/kg).
    inv_m: Vec<[f64; 3]>,
    /// Gravity force m g per node (N).
    gravity: Vec<[f64; 3]>,
    /// The config's nodal and surface loads, each scaled by its time function.
    loads: Vec<TimedLoad>,
    prescribed: Vec<Prescribed>,
    /// Forces set from outside (N), held until replaced; none until [`Model::set_nodal_loads`].
    nodal: NodalLoads,
    /// Displacement u_n (m).
    u: Vec<[f64; 3]>,
    /// Half-step velocity v_{n-1/2} (m/s); the initial velocity before the first step.
    v: Vec<[f64; 3]>,
    f_int: Vec<[f64; 3]>,
    f_ext: Vec<[f64; 3]>,
    time: f64,
    steps: u64,
    dt_prev: f64,
    dt_stable: f64,
    assembler: Assembler,
}

impl Model {
    /// The mesh (elements in solver order).
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// The material.
    pub fn material(&self) -> &Material {
        &self.material
    }

    /// Lumped nodal masses (kg).
    pub fn masses(&self) -> &[f64] {
        &self.mass
    }

    /// Total mass (kg).
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Simulated time t_n (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Displacements u_n (m).
    pub fn displacements(&self) -> &[[f64; 3]] {
        &self.u
    }

    /// Half-step velocities v_{n-1/2} (m/s).
    pub fn velocities(&self) -> &[[f64; 3]] {
        &self.v
    }

    /// Overwrites displacement and velocity (initial conditions); prescribed dofs keep their values.
    pub fn set_state(&mut self, u: &[[f64; 3]], v: &[[f64; 3]]) -> Result<()> {
        if u.len() != self.u.len() || v.len() != self.v.len() {
            return Err(FemError::Config("set_state: wrong number of nodes".into()));
        }
        self.u.copy_from_slice(u);
        self.v.copy_from_slice(v);
        Ok(())
    }

    /// Fails, naming the step, time and node, if any displacement or velocity is not finite
    /// (the solution diverged or a nodal load was NaN).
    pub fn check_finite(&self) -> Result<()> {
        let bad = self
            .u
            .iter()
            .zip(&self.v)
            .position(|(u, v)| u.iter().chain(v).any(|x| !x.is_finite()));
        match bad {
            None => Ok(()),
            Some(i) => Err(FemError::Diverged {
                step: self.steps,
                time: self.time,
                node: i,
            }),
        }
    }

    fn ensure_assembler(&mut self) {
        let t = rayon::current_num_threads();
        if t != self.assembler.threads() {
            self.assembler = Assembler::new(&self.el, t);
        }
    }

    /// One central-difference step from t_n to t_{n+1} = t_n + dt.
    pub fn step(&mut self, dt: f64) {
        self.ensure_assembler();
        let t = self.time;
        let mut f_ext = std::mem::take(&mut self.f_ext);
        self.external_force(t, &mut f_ext);
        self.f_ext = f_ext;
        let u = if self.beta > 0.0 {
            // C v = beta K v on the half-step velocity v_{n-1/2} (explicit, hence the shorter stable
            // step of `damped_limit`): the internal force of u_n + beta·v_{n-1/2}.
            let beta = self.beta;
            self.u_damped.resize(self.u.len(), [0.0; 3]);
            self.u_damped
                .iter_mut()
                .zip(self.u.iter().zip(&self.v))
                .for_each(|(d, (u, v))| *d = [0, 1, 2].map(|c| u[c] + beta * v[c]));
            &self.u_damped
        } else {
            &self.u
        };
        self.assembler
            .internal_force(&self.el, u, self.lame, self.kin, &mut self.f_int);
        let h = 0.5 * (self.dt_prev + dt);
        let a = 0.5 * self.damping * h;
        let (c1, c2) = ((1.0 - a) / (1.0 + a), h / (1.0 + a));
        // Nodes per parallel chunk: the update costs a few ns per node, so a smaller chunk is not
        // worth waking another thread for.
        const B: usize = 16384;
        self.u
            .par_chunks_mut(B)
            .zip(self.v.par_chunks_mut(B))
            .zip(self.f_int.par_chunks(B))
            .zip(self.f_ext.par_chunks(B))
            .zip(self.inv_m.par_chunks(B))
            .for_each(|((((u, v), fi), fe), im)| {
                for k in 0..u.len() {
                    for c in 0..3 {
                        let vn = c1 * v[k][c] + c2 * (fe[k][c] - fi[k][c]) * im[k][c];
                        v[k][c] = vn;
                        u[k][c] += dt * vn;
                    }
                }
            });
        let t1 = t + dt;
        self.impose_prescribed_step(t, t1, dt);
        self.time = t1;
        self.steps += 1;
        self.dt_prev = dt;
    }
}
