//! The DEM as a coupling participant: a thin adapter of [`dem::Scene`] to the protocol's
//! [`DemSolver`] / [`DemRunning`]. The protocol loop itself lives in the `protocol` crate.
//!
//! Outputs go to the participant's `--out` folder: `stones.pvd`, `contacts.pvd` and their VTU
//! frames on the steps the orchestrator flags, `monitors.csv` at the end of every coupling window. A checkpoint is
//! `dem.ckpt` in the folder the orchestrator names (the whole scene: stones, contacts with their
//! shear histories, FEM particles, broad phase).

use std::path::{Path, PathBuf};

use dem::config::read_scenario;
use dem::deposition::place_under;
use dem::error::DemError;
use dem::output::OutputWriter;
use dem::scene::{Monitors, Scene};
use protocol::FailCode;
use protocol::participant::Interface;
use protocol::participant::driver::{
    self, DemRunning, DemSetup, DemSolver, Running, SetupInfo, SolverError, StepInfo,
};

/// File name of the DEM's part of a coupled checkpoint.
pub const CHECKPOINT_FILE: &str = "dem.ckpt";

/// The monitors each Done carries, in this order.
const MONITORS: [&str; 10] = [
    "fem_fx",
    "fem_fy",
    "fem_fz",
    "contacts",
    "kinetic",
    "max_speed",
    "outside",
    "momentum_x",
    "momentum_y",
    "momentum_z",
];

/// The DEM participant before Setup: where its configuration is and where its outputs go.
pub struct DemParticipant {
    config: PathBuf,
    out: PathBuf,
}

/// The DEM participant after Setup.
pub struct RunningDem {
    scene: Scene,
    writer: OutputWriter,
    /// Monitors of the last window (computed once per step: they walk every body).
    last: Monitors,
    /// Sum of the force on the FEM over the current window's sub-steps (N).
    window_force: [f64; 3],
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
        }
    }
}

/// Warns when no stone can reach the FEM interface (a mesh or bed in the wrong place): the run
/// would couple nothing. A warning, not an error: a user may mean it, e.g. to run the FEM alone.
fn warn_if_out_of_reach(scene: &dem::scene::Scene, config: &Path) {
    if let Some(m) = dem::fem_reach::out_of_reach(scene) {
        tracing::warn!("{}: {m}", config.display());
    }
}

impl DemSolver for DemParticipant {
    type Running = RunningDem;

    fn setup(
        &mut self,
        info: &SetupInfo,
        interface: &Interface,
    ) -> Result<(DemSetup, RunningDem), SolverError> {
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
                let bytes = driver::read_checkpoint(dir, CHECKPOINT_FILE)?;
                scene.restore_state(&bytes).map_err(|e| {
                    SolverError::new(FailCode::Setup, format!("{}: {e}", path.display()))
                })?;
            }
            None if cfg.bay.is_some() => {
                cfg.deposit_bay(&mut scene, base, &interface.nodes, &interface.triangles)
                    .map_err(in_file)?;
                warn_if_out_of_reach(&scene, &self.config);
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
                    .map_err(setup_error)?;
                warn_if_out_of_reach(&scene, &self.config);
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
        let setup = DemSetup {
            critical_dt: scene.critical_dt(),
            monitor_names: MONITORS.iter().map(|s| s.to_string()).collect(),
            can_checkpoint: true,
        };
        tracing::info!(
            stones = scene.bodies.len(),
            fem_triangles = interface.triangles.len(),
            critical_dt = setup.critical_dt,
            "dem ready"
        );
        let last = scene.monitors();
        Ok((
            setup,
            RunningDem {
                scene,
                writer,
                last,
                window_force: [0.0; 3],
            },
        ))
    }
}

impl DemRunning for RunningDem {
    fn step(&mut self, s: &StepInfo, kinematics: &[[[f64; 3]; 2]]) -> Result<(), SolverError> {
        let scene = &mut self.scene;
        scene
            .set_fem_kinematics(kinematics)
            .map_err(|e| SolverError::new(FailCode::Protocol, e.to_string()))?;
        scene.step(s.dt);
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
        // A window's monitors and output row are those of its end; with sub-steps, the force on
        // the FEM is the mean over them, the force the FEM receives (protocol::scheme).
        let mut m = m;
        if s.substeps > 1 {
            if s.substep == 0 {
                self.window_force = [0.0; 3];
            }
            for (sum, f) in self.window_force.iter_mut().zip(m.fem_force.iter()) {
                *sum += f;
            }
            if !s.ends_window() {
                return Ok(());
            }
            for (f, sum) in m.fem_force.iter_mut().zip(self.window_force) {
                *f = sum / s.substeps as f64;
            }
        }
        self.last = m;
        let r = if s.output {
            self.writer.write(scene)
        } else {
            self.writer.monitor_row_of(scene, &m)
        };
        r.map_err(|e| SolverError::new(FailCode::Io, e.to_string()))
    }

    fn forces(&self, out: &mut [[f64; 3]]) -> Result<(), SolverError> {
        self.scene
            .fem_nodal_forces(out)
            .map_err(|e| SolverError::new(FailCode::Internal, e.to_string()))
    }
}

impl Running for RunningDem {
    fn monitors(&self) -> Vec<f64> {
        let m = &self.last;
        vec![
            m.fem_force.x,
            m.fem_force.y,
            m.fem_force.z,
            m.n_contacts as f64,
            m.kinetic_energy,
            m.max_speed,
            m.outside as f64,
            m.momentum.x,
            m.momentum.y,
            m.momentum.z,
        ]
    }

    fn checkpoint(&mut self, _step: u64, dir: &Path) -> Result<(), SolverError> {
        driver::write_checkpoint(dir, CHECKPOINT_FILE, &self.scene.save_state())
    }

    fn finish(&mut self) -> Result<(), SolverError> {
        Ok(())
    }
}
