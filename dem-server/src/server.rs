//! The DEM as a coupling participant: a thin adapter of [`Scene`] to
//! [`protocol::driver::DemSolver`]. The protocol loop itself lives in the `protocol` crate.
//!
//! Outputs go to the participant's `--out` folder: `stones.pvd`, `contacts.pvd` and their VTU
//! frames on the steps the orchestrator flags, `monitors.csv` every step. A checkpoint is
//! `dem.ckpt` in the folder the orchestrator names (the whole scene: stones, contacts with their
//! shear histories, FEM particles, broad phase).

use std::path::{Path, PathBuf};

use protocol::data::Interface;
use protocol::driver::{DemSetup, DemSolver, SetupInfo, SolverError, StepInfo};
use protocol::{FailCode, Kinematics, Vec3};

use crate::config::read_scenario;
use crate::deposition::place_under;
use crate::error::DemError;
use crate::output::OutputWriter;
use crate::scene::{Monitors, Scene};

/// File name of the DEM's part of a coupled checkpoint.
pub const CHECKPOINT_FILE: &str = "dem.ckpt";

/// The monitors each Done carries, in this order.
const MONITORS: [&str; 7] = [
    "fem_fx",
    "fem_fy",
    "fem_fz",
    "contacts",
    "kinetic",
    "max_speed",
    "outside",
];

/// The DEM participant's state.
pub struct DemParticipant {
    config: PathBuf,
    out: PathBuf,
    scene: Option<Scene>,
    writer: Option<OutputWriter>,
    positions: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    forces: Vec<[f64; 3]>,
    /// Monitors of the last step (computed once per step: they walk every body).
    last: Option<Monitors>,
}

/// Setup errors: bad or missing input (keys, stone files, degenerate stones) is a configuration
/// error, reported as such so the orchestrator exits with its bad-input code.
fn setup_error(e: DemError) -> SolverError {
    let code = match e {
        DemError::Checkpoint(_) | DemError::Output(_) => FailCode::Setup,
        _ => FailCode::Config,
    };
    SolverError::new(code, e.to_string())
}

impl DemParticipant {
    /// A participant for the `[dem]` table of the scenario file `config`, writing into `out`.
    /// The file is read at Setup, so that its errors reach the orchestrator as a Failed status.
    pub fn new(config: &Path, out: &Path) -> DemParticipant {
        DemParticipant {
            config: config.to_path_buf(),
            out: out.to_path_buf(),
            scene: None,
            writer: None,
            positions: Vec::new(),
            velocities: Vec::new(),
            forces: Vec::new(),
            last: None,
        }
    }
}

impl DemSolver for DemParticipant {
    fn setup(&mut self, info: &SetupInfo, interface: &Interface) -> Result<DemSetup, SolverError> {
        let file = read_scenario(&self.config).map_err(setup_error)?;
        let cfg = file.dem.ok_or_else(|| {
            SolverError::new(
                FailCode::Config,
                format!("{}: missing [dem] table", self.config.display()),
            )
        })?;
        let base = self.config.parent().unwrap_or(Path::new("."));
        // A resumed run restores the whole scene from its checkpoint: no deposition then.
        let in_file = |e: DemError| {
            let mut s = setup_error(e);
            s.message = format!("{}: {}", self.config.display(), s.message);
            s
        };
        let mut scene = match &info.restore_from {
            Some(_) => cfg.build(base).map_err(in_file)?,
            None => cfg.build_settled(base).map_err(in_file)?.0,
        };
        match &info.restore_from {
            Some(dir) => {
                let path = dir.join(CHECKPOINT_FILE);
                let bytes = protocol::driver::read_checkpoint(dir, CHECKPOINT_FILE)?;
                scene.restore_state(&bytes).map_err(|e| {
                    SolverError::new(FailCode::Setup, format!("{}: {e}", path.display()))
                })?;
            }
            None => {
                if let Some(gap) = cfg.deposition.as_ref().and_then(|d| d.gap) {
                    let dz = place_under(&mut scene, &interface.nodes, gap).map_err(setup_error)?;
                    tracing::info!(
                        shift = dz,
                        gap,
                        "ballast bed placed under the FEM interface"
                    );
                }
                scene
                    .set_fem_surface(&interface.nodes, &interface.triangles)
                    .map_err(setup_error)?
            }
        }
        let writer = match &info.restore_from {
            Some(_) => OutputWriter::resume(&self.out, &scene).map_err(setup_error)?,
            None => {
                let mut w = OutputWriter::new(&self.out).map_err(setup_error)?;
                w.write(&scene).map_err(setup_error)?;
                w
            }
        };
        let n = interface.nodes.len();
        self.positions = vec![[0.0; 3]; n];
        self.velocities = vec![[0.0; 3]; n];
        self.forces = vec![[0.0; 3]; n];
        let setup = DemSetup {
            critical_dt: scene.critical_dt(),
            monitor_names: MONITORS.iter().map(|s| s.to_string()).collect(),
        };
        tracing::info!(
            stones = scene.bodies.len(),
            fem_triangles = interface.triangles.len(),
            critical_dt = setup.critical_dt,
            "dem ready"
        );
        self.scene = Some(scene);
        self.writer = Some(writer);
        Ok(setup)
    }

    fn step(&mut self, s: &StepInfo, kinematics: &[Kinematics]) -> Result<(), SolverError> {
        let (Some(scene), Some(writer)) = (self.scene.as_mut(), self.writer.as_mut()) else {
            return Err(SolverError::new(FailCode::Protocol, "Step before Setup"));
        };
        for ((p, v), k) in self
            .positions
            .iter_mut()
            .zip(&mut self.velocities)
            .zip(kinematics)
        {
            *p = k.position;
            *v = k.velocity;
        }
        scene
            .set_fem_kinematics(&self.positions, &self.velocities)
            .map_err(|e| SolverError::new(FailCode::Protocol, e.to_string()))?;
        scene.step(s.dt);
        scene
            .fem_nodal_forces(&mut self.forces)
            .map_err(|e| SolverError::new(FailCode::Internal, e.to_string()))?;
        let m = scene.monitors();
        if !(m.kinetic_energy.is_finite() && m.fem_force.iter().all(|f| f.is_finite())) {
            return Err(SolverError::new(
                FailCode::NonFinite,
                format!(
                    "the DEM state became non-finite at step {} (dt = {:e} s; kinetic energy {}, force on the FEM {:?})",
                    s.step, s.dt, m.kinetic_energy, m.fem_force
                ),
            ));
        }
        self.last = Some(m);
        let r = if s.output {
            writer.write(scene)
        } else {
            writer.monitor_row_of(scene, &m)
        };
        r.map_err(|e| SolverError::new(FailCode::Io, e.to_string()))
    }

    fn forces(&self, out: &mut [Vec3]) {
        for (o, f) in out.iter_mut().zip(&self.forces) {
            o.v = *f;
        }
    }

    fn monitors(&self) -> Vec<f64> {
        let Some(m) = self
            .last
            .or_else(|| self.scene.as_ref().map(Scene::monitors))
        else {
            return Vec::new();
        };
        vec![
            m.fem_force.x,
            m.fem_force.y,
            m.fem_force.z,
            m.n_contacts as f64,
            m.kinetic_energy,
            m.max_speed,
            m.outside as f64,
        ]
    }

    fn checkpoint(&mut self, _step: u64, dir: &Path) -> Result<(), SolverError> {
        let scene = self
            .scene
            .as_ref()
            .ok_or_else(|| SolverError::new(FailCode::Protocol, "Checkpoint before Setup"))?;
        protocol::driver::write_checkpoint(dir, CHECKPOINT_FILE, &scene.save_state())
    }

    fn finish(&mut self) -> Result<(), SolverError> {
        Ok(())
    }
}
