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

use std::collections::HashSet;
use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::assemble::{Assembler, Kinematics};
use crate::config::{FemConfig, MeshConfig};
use crate::element::{self, Elements, Lame};
use crate::error::{FemError, Result};
use crate::interface::Interface;
use crate::material::Material;
use crate::mesh::{Mesh, boxmesh, cross, gmsh, sleeper, sub};
use crate::timefn::TimeFunction;

/// Forces on a list of nodes, scaled by a time function.
#[derive(Debug, Clone)]
struct NodalLoad {
    nodes: Vec<u32>,
    force: Vec<[f64; 3]>,
    function: TimeFunction,
}

/// Prescribed displacements on a list of degrees of freedom (node * 3 + component).
#[derive(Debug, Clone)]
struct Prescribed {
    dofs: Vec<u32>,
    values: Vec<f64>,
    function: TimeFunction,
}

/// Version of the checkpoint layout; bump on any change of the `Checkpoint` struct.
pub const CHECKPOINT_VERSION: u32 = 1;

/// Complete dynamic state, as stored in a checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Checkpoint {
    version: u32,
    n_nodes: u64,
    n_tets: u64,
    n_interface: u64,
    time: f64,
    steps: u64,
    dt_prev: f64,
    u: Vec<[f64; 3]>,
    v: Vec<[f64; 3]>,
    coupling: Vec<[f64; 3]>,
}

/// An explicit FEM model with its state.
#[derive(Debug, Clone)]
pub struct Model {
    mesh: Mesh,
    el: Elements,
    material: Material,
    lame: Lame,
    kin: Kinematics,
    damping: f64,
    safety: f64,
    /// Lumped nodal mass (kg).
    mass: Vec<f64>,
    /// Inverse mass per dof, 0 on fixed and prescribed dofs (1/kg).
    inv_m: Vec<[f64; 3]>,
    /// Gravity force m g per node (N).
    gravity: Vec<[f64; 3]>,
    loads: Vec<NodalLoad>,
    prescribed: Vec<Prescribed>,
    interface: Interface,
    /// Coupling force per interface node (N).
    coupling: Vec<[f64; 3]>,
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

/// Builds the mesh described by the config (paths relative to `base_dir`) and adds the box sets.
pub fn build_mesh(cfg: &FemConfig, base_dir: &Path) -> Result<Mesh> {
    let mut mesh = source_mesh(cfg, base_dir)?;
    let boundary = mesh.boundary_faces();
    for s in &cfg.sets {
        let (lo, hi) = (s.min, s.max);
        let tol = 1e-9 * (0..3).map(|k| (hi[k] - lo[k]).abs()).fold(1e-12, f64::max);
        mesh.add_part_where(&s.name, &boundary, |p| {
            (0..3).all(|k| p[k] >= lo[k] - tol && p[k] <= hi[k] + tol)
        });
    }
    Ok(mesh)
}

/// The validated mesh of the config's `mesh` source (file or generator), without the box sets.
pub fn source_mesh(cfg: &FemConfig, base_dir: &Path) -> Result<Mesh> {
    let mesh = match &cfg.mesh {
        MeshConfig::Gmsh { path } => gmsh::read_msh(&base_dir.join(path))?,
        MeshConfig::Box {
            min,
            max,
            size,
            divisions,
        } => {
            let n = match (divisions, size) {
                (Some(n), _) => *n,
                (None, Some(s)) => boxmesh::divisions_for_size(*min, *max, *s)?,
                (None, None) => {
                    return Err(FemError::Config(
                        "fem.mesh: a box needs `size` or `divisions`".into(),
                    ));
                }
            };
            boxmesh::box_mesh(*min, *max, n)?
        }
        MeshConfig::Sleeper { size, half } => sleeper::sleeper_mesh(*size, *half)?,
    };
    mesh.validate()?;
    Ok(mesh)
}

/// Sorts elements by their smallest node index so that thread chunks touch narrow node ranges.
fn sort_elements(mesh: &mut Mesh) {
    let mut order: Vec<usize> = (0..mesh.tets.len()).collect();
    order.sort_by_key(|&e| *mesh.tets[e].iter().min().unwrap_or(&0));
    mesh.tets = order.iter().map(|&e| mesh.tets[e]).collect();
    mesh.tet_ids = order.iter().map(|&e| mesh.tet_ids[e]).collect();
}

fn unknown_set(mesh: &Mesh, key: &str, name: &str) -> FemError {
    FemError::Config(format!(
        "{key}: no node set or surface named '{name}' (known: {:?})",
        mesh.part_names()
    ))
}

impl Model {
    /// Builds a model from the `[fem]` table; relative paths are taken from `base_dir`.
    pub fn from_config(cfg: &FemConfig, base_dir: &Path) -> Result<Self> {
        let mesh = build_mesh(cfg, base_dir)?;
        Self::new(mesh, cfg)
    }

    /// Builds a model on a given mesh; `cfg.mesh` is ignored.
    pub fn new(mut mesh: Mesh, cfg: &FemConfig) -> Result<Self> {
        cfg.material.validate("fem.material")?;
        if !(cfg.damping >= 0.0 && cfg.damping.is_finite()) {
            return Err(FemError::Config(format!(
                "fem.damping must be >= 0 1/s, got {}",
                cfg.damping
            )));
        }
        if !(cfg.safety > 0.0 && cfg.safety <= 1.0) {
            return Err(FemError::Config(format!(
                "fem.safety must lie in (0, 1], got {}",
                cfg.safety
            )));
        }
        for (key, v) in [
            ("fem.gravity", cfg.gravity),
            ("fem.initial_velocity", cfg.initial_velocity),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(FemError::Config(format!("{key} must be finite, got {v:?}")));
            }
        }
        mesh.validate()?;
        sort_elements(&mut mesh);
        let el = Elements::new(&mesh);
        let n = mesh.n_nodes();
        let mut mass = vec![0.0; n];
        for (t, v) in el.conn.iter().zip(&el.vol) {
            for &i in t {
                mass[i as usize] += cfg.material.density * v / 4.0;
            }
        }
        // A node no tet uses has no mass: it is held in place rather than producing NaN.
        let mut inv_m: Vec<[f64; 3]> = mass
            .iter()
            .map(|&m| if m > 0.0 { [1.0 / m; 3] } else { [0.0; 3] })
            .collect();
        let gravity = mass.iter().map(|&m| cfg.gravity.map(|g| m * g)).collect();

        let mut prescribed = Vec::new();
        for (k, f) in cfg.fixed.iter().enumerate() {
            let key = format!("fem.fixed[{k}]");
            f.function.validate(&format!("{key}.function"))?;
            let nodes = mesh
                .nodes_of(&f.set)
                .ok_or_else(|| unknown_set(&mesh, &format!("{key}.set"), &f.set))?;
            let mut comps = Vec::new();
            for ch in f.components.chars() {
                let c = match ch {
                    'x' | 'X' => 0,
                    'y' | 'Y' => 1,
                    'z' | 'Z' => 2,
                    _ => {
                        return Err(FemError::Config(format!(
                            "{key}.components: '{}' is not a combination of x, y, z",
                            f.components
                        )));
                    }
                };
                comps.push(c);
            }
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

        let mut loads = Vec::new();
        for (k, l) in cfg.nodal_loads.iter().enumerate() {
            let key = format!("fem.nodal_loads[{k}]");
            l.function.validate(&format!("{key}.function"))?;
            let nodes = mesh
                .nodes_of(&l.set)
                .ok_or_else(|| unknown_set(&mesh, &format!("{key}.set"), &l.set))?;
            let share = if l.total {
                1.0 / nodes.len().max(1) as f64
            } else {
                1.0
            };
            loads.push(NodalLoad {
                force: vec![l.force.map(|x| x * share); nodes.len()],
                nodes,
                function: l.function.clone(),
            });
        }
        for (k, s) in cfg.surface_loads.iter().enumerate() {
            let key = format!("fem.surface_loads[{k}]");
            s.function.validate(&format!("{key}.function"))?;
            let tris = mesh.surfaces.get(&s.surface).ok_or_else(|| {
                FemError::Config(format!("{key}.surface: no surface named '{}'", s.surface))
            })?;
            loads.push(surface_load(
                &mesh,
                tris,
                s.traction,
                s.pressure,
                s.function.clone(),
            ));
        }

        let interface = Interface::new(&mesh, &cfg.interface)?;
        let (lambda, mu) = cfg.material.lame();
        let lame = Lame { lambda, mu };
        let threads = rayon::current_num_threads();
        let assembler = Assembler::new(&el, threads);
        let mut model = Model {
            coupling: vec![[0.0; 3]; interface.len()],
            u: vec![[0.0; 3]; n],
            v: vec![cfg.initial_velocity; n],
            f_int: vec![[0.0; 3]; n],
            f_ext: vec![[0.0; 3]; n],
            mesh,
            el,
            material: cfg.material,
            lame,
            kin: if cfg.nonlinear {
                Kinematics::Nonlinear
            } else {
                Kinematics::Linear
            },
            damping: cfg.damping,
            safety: cfg.safety,
            mass,
            inv_m,
            gravity,
            loads,
            prescribed,
            interface,
            time: 0.0,
            steps: 0,
            dt_prev: 0.0,
            dt_stable: 0.0,
            assembler,
        };
        for p in &model.prescribed {
            let s = p.function.eval(0.0);
            for (&d, &val) in p.dofs.iter().zip(&p.values) {
                model.u[d as usize / 3][d as usize % 3] = val * s;
                model.v[d as usize / 3][d as usize % 3] = 0.0;
            }
        }
        model.dt_stable = model.stability_limit();
        tracing::info!(
            nodes = model.mesh.n_nodes(),
            tets = model.mesh.n_tets(),
            interface_nodes = model.interface.len(),
            dt_limit = model.dt_stable,
            dt_hmin_over_cp = model.min_height() / model.material.p_wave_speed(),
            "fem model built"
        );
        Ok(model)
    }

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

    /// Stability limit 2/omega_max of central differences (s), without safety factor.
    pub fn stability_limit_raw(&self) -> f64 {
        self.dt_stable
    }

    /// Largest step to use (s): `safety * 2 / omega_max`.
    pub fn critical_dt(&self) -> f64 {
        self.safety * self.dt_stable
    }

    /// Refuses a step that is not positive or exceeds [`Model::critical_dt`].
    pub fn check_dt(&self, dt: f64) -> Result<()> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(FemError::Config(format!(
                "time step must be > 0 s, got {dt}"
            )));
        }
        if dt > self.critical_dt() {
            return Err(FemError::Config(format!(
                "time step {dt:e} s exceeds the critical step {:e} s of this mesh (safety factor {} applied)",
                self.critical_dt(),
                self.safety
            )));
        }
        Ok(())
    }

    /// Fails, naming the step, time and node, if any displacement or velocity is not finite
    /// (the solution diverged or a coupling force was NaN).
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

    /// Smallest element height (node to opposite face, m): the LS-DYNA characteristic length.
    pub fn min_height(&self) -> f64 {
        let mut h = f64::INFINITY;
        for (e, t) in self.el.conn.iter().enumerate() {
            let p = t.map(|i| self.mesh.nodes[i as usize]);
            let v3 = 3.0 * self.el.vol[e];
            for skip in 0..4 {
                let f: Vec<[f64; 3]> = (0..4).filter(|&k| k != skip).map(|k| p[k]).collect();
                let n = cross(sub(f[1], f[0]), sub(f[2], f[0]));
                let area = 0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                h = h.min(v3 / area);
            }
        }
        h
    }

    /// omega_max^2 of `M^-1 K` on the free dofs by power iteration (Rayleigh quotient, which
    /// approaches omega_max^2 from below), and the limit 2/omega_max. The linear stiffness is used
    /// in both modes (the tangent at the reference state).
    fn stability_limit(&self) -> f64 {
        let n = self.mesh.n_nodes();
        // Deterministic +-1 start vector with content at all wavelengths.
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut x: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                [0, 1, 2].map(|c| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    if self.inv_m[i][c] == 0.0 {
                        0.0
                    } else if state & 1 == 0 {
                        1.0
                    } else {
                        -1.0
                    }
                })
            })
            .collect();
        let mut kx = vec![[0.0; 3]; n];
        // Serial assembly: the reported step must not depend on the thread count.
        let mut serial = Assembler::new(&self.el, 1);
        let mut history: Vec<f64> = Vec::new();
        let mut lam = 0.0;
        for it in 0..300 {
            serial.internal_force(&self.el, &x, self.lame, Kinematics::Linear, &mut kx);
            let (mut xkx, mut xmx) = (0.0, 0.0);
            for i in 0..n {
                for c in 0..3 {
                    xkx += x[i][c] * kx[i][c];
                    xmx += x[i][c] * x[i][c] * self.mass[i];
                }
            }
            lam = xkx / xmx;
            // x <- M^-1 K x, normalised in the M norm.
            let mut norm = 0.0;
            for i in 0..n {
                for c in 0..3 {
                    x[i][c] = kx[i][c] * self.inv_m[i][c];
                    norm += x[i][c] * x[i][c] * self.mass[i];
                }
            }
            let s = 1.0 / norm.sqrt();
            x.iter_mut().flatten().for_each(|a| *a *= s);
            // Converged when the quotient grew by less than 1e-5 over 10 iterations (a single
            // small step can be a plateau before the top modes take over).
            if it >= 30 && (lam - history[it - 10]).abs() <= 1e-5 * lam {
                break;
            }
            history.push(lam);
        }
        2.0 / lam.sqrt()
    }

    /// The coupling interface.
    pub fn interface(&self) -> &Interface {
        &self.interface
    }

    /// Sets the coupling force (N, global frame) on each interface node; held until replaced.
    pub fn set_coupling_forces(&mut self, f: &[[f64; 3]]) -> Result<()> {
        if f.len() != self.coupling.len() {
            return Err(FemError::Config(format!(
                "coupling forces: got {} vectors for {} interface nodes",
                f.len(),
                self.coupling.len()
            )));
        }
        self.coupling.copy_from_slice(f);
        Ok(())
    }

    /// Current positions x = X + u and velocities of the interface nodes.
    ///
    /// The velocity given is the half-step velocity `v_{n-1/2} = (u_n - u_{n-1}) / dt` of the last
    /// step: it is the only velocity consistent with the positions that does not depend on the
    /// next coupling force (not yet known), and integrated over the step it gives exactly the
    /// surface's displacement increment, which is what the DEM's incremental shear law needs.
    pub fn interface_kinematics(&self, positions: &mut [[f64; 3]], velocities: &mut [[f64; 3]]) {
        for (k, &n) in self.interface.nodes.iter().enumerate() {
            let (x, u) = (self.mesh.nodes[n as usize], self.u[n as usize]);
            if let Some(p) = positions.get_mut(k) {
                *p = [x[0] + u[0], x[1] + u[1], x[2] + u[2]];
            }
            if let Some(v) = velocities.get_mut(k) {
                *v = self.v[n as usize];
            }
        }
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

    fn ensure_assembler(&mut self) {
        let t = rayon::current_num_threads();
        if t != self.assembler.threads() {
            self.assembler = Assembler::new(&self.el, t);
        }
    }

    /// f_ext(t) = gravity + loads * f(t) + coupling forces, into `out`.
    fn external_force(&self, t: f64, out: &mut [[f64; 3]]) {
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
        for (&i, f) in self.interface.nodes.iter().zip(&self.coupling) {
            let o = &mut out[i as usize];
            o[0] += f[0];
            o[1] += f[1];
            o[2] += f[2];
        }
    }

    /// One central-difference step from t_n to t_{n+1} = t_n + dt.
    pub fn step(&mut self, dt: f64) {
        self.ensure_assembler();
        let t = self.time;
        let mut f_ext = std::mem::take(&mut self.f_ext);
        self.external_force(t, &mut f_ext);
        self.f_ext = f_ext;
        self.assembler
            .internal_force(&self.el, &self.u, self.lame, self.kin, &mut self.f_int);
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
        for p in &self.prescribed {
            let s = p.function.eval(t1);
            let s0 = p.function.eval(t);
            for (&d, &val) in p.dofs.iter().zip(&p.values) {
                let (i, c) = (d as usize / 3, d as usize % 3);
                self.u[i][c] = val * s;
                self.v[i][c] = val * (s - s0) / dt;
            }
        }
        self.time = t1;
        self.steps += 1;
        self.dt_prev = dt;
    }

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

    /// Total external load (N) at the current time: gravity + loads + coupling forces (summed
    /// source by source; a monitor of every coupled step, so without assembling the nodal vector).
    pub fn total_external_load(&self) -> [f64; 3] {
        let mut s = self.applied_load();
        for f in self.gravity.iter().chain(&self.coupling) {
            for c in 0..3 {
                s[c] += f[c];
            }
        }
        s
    }

    /// Sum (N) of the prescribed nodal and surface loads at the current time: the external load without
    /// gravity and coupling forces.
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

    /// Serialises the complete dynamic state (bincode 2, with a format version).
    pub fn save_state(&self) -> Vec<u8> {
        let c = Checkpoint {
            version: CHECKPOINT_VERSION,
            n_nodes: self.mesh.n_nodes() as u64,
            n_tets: self.mesh.n_tets() as u64,
            n_interface: self.interface.len() as u64,
            time: self.time,
            steps: self.steps,
            dt_prev: self.dt_prev,
            u: self.u.clone(),
            v: self.v.clone(),
            coupling: self.coupling.clone(),
        };
        // Encoding plain vectors and numbers into a Vec cannot fail.
        bincode::serde::encode_to_vec(&c, bincode::config::standard()).unwrap_or_default()
    }

    /// Restores a state written by [`Model::save_state`] for the same mesh.
    pub fn restore_state(&mut self, bytes: &[u8]) -> Result<()> {
        let (c, _): (Checkpoint, usize) =
            bincode::serde::decode_from_slice(bytes, bincode::config::standard())
                .map_err(|e| FemError::Checkpoint(format!("cannot decode: {e}")))?;
        if c.version != CHECKPOINT_VERSION {
            return Err(FemError::Checkpoint(format!(
                "format version {} but this build reads version {CHECKPOINT_VERSION}",
                c.version
            )));
        }
        let want = (
            self.mesh.n_nodes() as u64,
            self.mesh.n_tets() as u64,
            self.interface.len() as u64,
        );
        if (c.n_nodes, c.n_tets, c.n_interface) != want {
            return Err(FemError::Checkpoint(format!(
                "written for {} nodes, {} tets, {} interface nodes; this model has {:?}",
                c.n_nodes, c.n_tets, c.n_interface, want
            )));
        }
        if c.u.len() != want.0 as usize
            || c.v.len() != want.0 as usize
            || c.coupling.len() != want.2 as usize
        {
            return Err(FemError::Checkpoint(
                "array lengths do not match the header".into(),
            ));
        }
        self.time = c.time;
        self.steps = c.steps;
        self.dt_prev = c.dt_prev;
        self.u = c.u;
        self.v = c.v;
        self.coupling = c.coupling;
        Ok(())
    }
}

/// Lumps `traction - pressure * n` (Pa) over each triangle to its vertices (area / 3 each).
/// The normal n is taken from the tets' outward orientation of the face.
fn surface_load(
    mesh: &Mesh,
    tris: &[[u32; 3]],
    traction: [f64; 3],
    pressure: f64,
    function: TimeFunction,
) -> NodalLoad {
    let boundary: std::collections::HashMap<[u32; 3], [u32; 3]> = mesh
        .boundary_faces()
        .into_iter()
        .map(|f| (crate::mesh::sorted3(f), f))
        .collect();
    let mut force = vec![[0.0; 3]; mesh.n_nodes()];
    let mut used = HashSet::new();
    for t in tris {
        let f = boundary
            .get(&crate::mesh::sorted3(*t))
            .copied()
            .unwrap_or(*t);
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
    NodalLoad {
        force: nodes.iter().map(|&i| force[i as usize]).collect(),
        nodes,
        function,
    }
}
