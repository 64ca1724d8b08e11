//! The checkpoint codec: the complete dynamic state of a model as bytes (bincode 2 with a
//! format version), and its restoration into a model of the same mesh.

use serde::{Deserialize, Serialize};

use super::Model;
use crate::error::{FemError, Result};

/// Version of the checkpoint layout; bump on any change of the `Checkpoint` struct.
pub const CHECKPOINT_VERSION: u32 = 1;

/// Complete dynamic state, as stored in a checkpoint. Bincode writes the fields in this order
/// without their names; the layout is that of version 1, whose `n_loaded` and `nodal_forces`
/// held the coupling interface's nodes (which, in a coupled run, are the nodal-load set).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Checkpoint {
    version: u32,
    n_nodes: u64,
    n_tets: u64,
    /// Nodes of the [`super::NodalLoads`] set.
    n_loaded: u64,
    time: f64,
    steps: u64,
    dt_prev: f64,
    u: Vec<[f64; 3]>,
    v: Vec<[f64; 3]>,
    /// The forces of the nodal-load set (N), held into the next step.
    nodal_forces: Vec<[f64; 3]>,
}

impl Model {
    /// Serialises the complete dynamic state (bincode 2, with a format version).
    pub fn save_state(&self) -> Vec<u8> {
        let c = Checkpoint {
            version: CHECKPOINT_VERSION,
            n_nodes: self.mesh.n_nodes() as u64,
            n_tets: self.mesh.n_tets() as u64,
            n_loaded: self.nodal.len() as u64,
            time: self.time,
            steps: self.steps,
            dt_prev: self.dt_prev,
            u: self.u.clone(),
            v: self.v.clone(),
            nodal_forces: self.nodal.forces.clone(),
        };
        // Encoding plain vectors and numbers into a Vec cannot fail.
        bincode::serde::encode_to_vec(&c, bincode::config::standard()).unwrap_or_default()
    }

    /// Restores a state written by [`Model::save_state`] for the same mesh, with a nodal-load
    /// set of the same size already set ([`Model::set_nodal_loads`]); its forces are restored.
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
            self.nodal.len() as u64,
        );
        if (c.n_nodes, c.n_tets, c.n_loaded) != want {
            return Err(FemError::Checkpoint(format!(
                "written for {} nodes, {} tets, {} nodes with nodal loads; this model has {:?}",
                c.n_nodes, c.n_tets, c.n_loaded, want
            )));
        }
        if c.u.len() != want.0 as usize
            || c.v.len() != want.0 as usize
            || c.nodal_forces.len() != want.2 as usize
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
        self.nodal.forces = c.nodal_forces;
        Ok(())
    }
}
