//! Building a model: the mesh of a config (file or generator, plus the box sets) and the model
//! on a mesh (element order, lumped mass, constraints, loads, initial state, stability limit).

use std::path::Path;

use super::Model;
use super::loads::{self, NodalLoads};
use super::stability::damped_limit;
use crate::assemble::{Assembler, Kinematics};
use crate::config::{FemConfig, MeshConfig};
use crate::element::{Elements, Lame};
use crate::error::{FemError, Result};
use crate::mesh::{Mesh, boxmesh, gmsh, sleeper};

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
        MeshConfig::Sleeper {
            size,
            half,
            quarter,
        } => {
            let part = match (*quarter, *half) {
                (true, _) => sleeper::SleeperPart::Quarter,
                (false, true) => sleeper::SleeperPart::Half,
                (false, false) => sleeper::SleeperPart::Whole,
            };
            sleeper::sleeper_part_mesh(*size, part)?
        }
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

/// Lumped nodal masses (kg): a quarter of each tet's mass `density * volume` to each of its nodes.
fn lumped_mass(el: &Elements, density: f64, n_nodes: usize) -> Vec<f64> {
    let mut mass = vec![0.0; n_nodes];
    for (t, v) in el.conn.iter().zip(&el.vol) {
        for &i in t {
            mass[i as usize] += density * v / 4.0;
        }
    }
    mass
}

/// Inverse mass per dof (1/kg). A node no tet uses has no mass: it is held in place (0) rather
/// than producing NaN.
fn inverse_mass(mass: &[f64]) -> Vec<[f64; 3]> {
    mass.iter()
        .map(|&m| if m > 0.0 { [1.0 / m; 3] } else { [0.0; 3] })
        .collect()
}

/// The error of a set or surface name the mesh does not have; `key` names the config entry.
pub(super) fn unknown_set(mesh: &Mesh, key: &str, name: &str) -> FemError {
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

    /// Builds a model on a given mesh; `cfg.mesh` is ignored. The model starts with no
    /// [`NodalLoads`] (see [`Model::set_nodal_loads`]).
    pub fn new(mut mesh: Mesh, cfg: &FemConfig) -> Result<Self> {
        cfg.validate()?;
        mesh.validate()?;
        sort_elements(&mut mesh);
        let el = Elements::new(&mesh);
        let n = mesh.n_nodes();
        let mass = lumped_mass(&el, cfg.material.density, n);
        let mut inv_m = inverse_mass(&mass);
        let gravity = mass.iter().map(|&m| cfg.gravity.map(|g| m * g)).collect();
        let prescribed = loads::prescribed(&mesh, &cfg.fixed, &mut inv_m)?;
        let loads = loads::timed_loads(&mesh, cfg)?;

        let (lambda, mu) = cfg.material.lame();
        let assembler = Assembler::new(&el, rayon::current_num_threads());
        let mut model = Model {
            nodal: NodalLoads::default(),
            u: vec![[0.0; 3]; n],
            v: vec![cfg.initial_velocity; n],
            f_int: vec![[0.0; 3]; n],
            f_ext: vec![[0.0; 3]; n],
            mesh,
            el,
            material: cfg.material,
            lame: Lame { lambda, mu },
            kin: if cfg.nonlinear {
                Kinematics::Nonlinear
            } else {
                Kinematics::Linear
            },
            damping: cfg.damping,
            beta: cfg.stiffness_damping,
            u_damped: Vec::new(),
            safety: cfg.safety,
            mass,
            inv_m,
            gravity,
            loads,
            prescribed,
            time: 0.0,
            steps: 0,
            dt_prev: 0.0,
            dt_stable: 0.0,
            assembler,
        };
        model.impose_prescribed_initial();
        model.dt_stable = damped_limit(model.stability_limit(), model.beta);
        tracing::info!(
            nodes = model.mesh.n_nodes(),
            tets = model.mesh.n_tets(),
            dt_limit = model.dt_stable,
            dt_hmin_over_cp = model.min_height() / model.material.p_wave_speed(),
            "fem model built"
        );
        Ok(model)
    }
}
