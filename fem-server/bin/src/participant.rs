//! The FEM as a coupling participant: a thin adapter of [`fem::Model`] to the protocol's
//! [`FemSolver`] / [`FemRunning`]. The protocol loop itself lives in the `protocol` crate; the
//! coupling surface is chosen here ([`fem::Interface`]) and its nodes carry the coupling forces as
//! the model's nodal loads.
//!
//! Outputs go to the participant's `--out` folder: `fem.pvd` + `fem_NNNNNNNN.vtu` and a row of
//! `fem_history.csv` on the steps the orchestrator flags (and at the start). A checkpoint is `fem.ckpt` in the
//! folder the orchestrator names.

use std::path::{Path, PathBuf};

use fem::config::{OutputConfig, Scenario, component_indices};
use fem::output::OutputWriter;
use fem::{FemError, Interface, Model, NodalLoads};
use protocol::participant::driver::{
    self, FemRunning, FemSetup, FemSolver, Running, SetupInfo, SolverError, StepInfo,
};
use protocol::{FailCode, MAX_MONITORS};

/// File name of the FEM's part of a coupled checkpoint.
pub const CHECKPOINT_FILE: &str = "fem.ckpt";

/// The FEM participant before Setup: where its configuration is and where its outputs go.
pub struct FemParticipant {
    config: PathBuf,
    out: PathBuf,
}

/// The FEM participant after Setup.
pub struct RunningFem {
    model: Model,
    writer: OutputWriter,
    /// The interface nodes (mesh indices), in the order of the exchanged arrays.
    nodes: Vec<u32>,
    /// The nodes of each displacement monitor's set (None: no such set, the monitor is NaN).
    monitor_nodes: Vec<Option<Vec<u32>>>,
    /// Each interface node's share in each `contact_force` surface, and the components monitored.
    contact_shares: Vec<Vec<f64>>,
    contact_components: Vec<usize>,
    /// Sub-steps per window of the run (known from its first Step; 1 until then).
    substeps: u32,
    /// The checkpoint file restored from, until the first window checked that it holds the
    /// step the run resumes at.
    restored: Option<std::path::PathBuf>,
}

/// Setup errors: bad or missing input (an unreadable or malformed mesh, inverted elements, bad
/// keys) is a configuration error, reported as such so the orchestrator exits with its bad-input code.
fn setup_error(e: FemError) -> SolverError {
    let code = match e {
        FemError::Checkpoint(_) | FemError::Diverged { .. } | FemError::Output { .. } => {
            FailCode::Setup
        }
        _ => FailCode::Config,
    };
    SolverError::new(code, e.to_string())
}

/// A setup error of the scenario file `config`: errors of its keys are prefixed with its path
/// (those of other files, e.g. a mesh, name theirs).
pub fn in_file(config: &Path, e: FemError) -> FemError {
    match e {
        FemError::Config(m) => FemError::Config(format!("{}: {m}", config.display())),
        other => other,
    }
}

impl FemParticipant {
    /// A participant for the `[fem]` table of the scenario file `config`, writing into `out`.
    /// The file is read at Setup, so that its errors reach the orchestrator as a Failed status.
    pub fn new(config: &Path, out: &Path) -> FemParticipant {
        FemParticipant {
            config: config.to_path_buf(),
            out: out.to_path_buf(),
        }
    }
}

impl FemSolver for FemParticipant {
    type Running = RunningFem;

    fn setup(&mut self, info: &SetupInfo) -> Result<(FemSetup, RunningFem), SolverError> {
        let file = |e| setup_error(in_file(&self.config, e));
        let scenario = Scenario::load(&self.config).map_err(file)?;
        let cfg = scenario.fem().map_err(file)?.clone();
        let mut model = Model::from_config(&cfg, &scenario.base_dir).map_err(file)?;
        // The coupling surface, on the model's mesh (elements in solver order); its nodes carry
        // the coupling forces as the model's nodal loads (zero until the first forces arrive).
        let iface = Interface::new(model.mesh(), &cfg.interface).map_err(file)?;
        model
            .set_nodal_loads(&NodalLoads::zero(iface.nodes.clone()))
            .map_err(setup_error)?;
        if let Some(dir) = &info.restore_from {
            let path = dir.join(CHECKPOINT_FILE);
            let bytes = driver::read_checkpoint(dir, CHECKPOINT_FILE)?;
            model.restore_state(&bytes).map_err(|e| {
                SolverError::new(FailCode::Setup, format!("{}: {e}", path.display()))
            })?;
        }
        let resume = info.restore_from.is_some();
        let mut writer =
            OutputWriter::new(&self.out, &cfg.output, &mut model, resume).map_err(setup_error)?;
        if !resume {
            writer.write_fields(&model).map_err(setup_error)?;
            writer.write_history(&mut model).map_err(setup_error)?;
        }
        let contact_shares = cfg
            .output
            .contact_force
            .iter()
            .map(|name| iface.surface_shares(model.mesh(), name))
            .collect::<Result<Vec<_>, _>>()
            .map_err(file)?;
        let (names, contact_components) = monitors(&cfg.output).map_err(file)?;
        let n = iface.len();
        let setup = FemSetup {
            nodes: iface.coords,
            triangles: iface.triangles,
            critical_dt: model.critical_dt(),
            monitor_names: names,
            can_checkpoint: true,
        };
        let monitor_nodes = cfg
            .output
            .displacement
            .iter()
            .map(|s| model.nodes_of(s).ok())
            .collect();
        tracing::info!(
            interface_nodes = n,
            critical_dt = setup.critical_dt,
            "fem ready"
        );
        let running = RunningFem {
            model,
            writer,
            nodes: iface.nodes,
            monitor_nodes,
            contact_shares,
            contact_components,
            substeps: 1,
            restored: info.restore_from.as_ref().map(|d| d.join(CHECKPOINT_FILE)),
        };
        Ok((setup, running))
    }
}

impl FemRunning for RunningFem {
    fn kinematics(&self, out: &mut [[[f64; 3]; 2]]) {
        self.model.node_kinematics(&self.nodes, out);
    }

    fn step(&mut self, s: &StepInfo, forces: Option<&[[f64; 3]]>) -> Result<(), SolverError> {
        // The model counts its own steps: window n starts after n·k of them (the sub-steps per
        // window are known only from the Steps, so a restored state is checked here).
        if s.substep == 0 {
            self.substeps = s.substeps;
            let expected = s.step * s.substeps as u64;
            if self.model.steps() != expected {
                let what = match self.restored.take() {
                    Some(path) => format!(
                        "{} holds step {}, the orchestrator resumes at step {} ({} sub-steps each: step {expected} of the FEM)",
                        path.display(),
                        self.model.steps(),
                        s.step,
                        s.substeps
                    ),
                    None => format!(
                        "window {} of {} sub-steps should start at FEM step {expected}, the FEM is at step {}",
                        s.step,
                        s.substeps,
                        self.model.steps()
                    ),
                };
                return Err(SolverError::new(FailCode::Protocol, what));
            }
            self.restored = None;
        }
        if let Some(f) = forces {
            self.hold_forces(f)?;
        }
        let model = &mut self.model;
        model.step(s.dt);
        model.check_finite().map_err(|e| {
            SolverError::new(FailCode::NonFinite, format!("{e} (dt = {:e} s)", s.dt))
        })?;
        // The history (with its reactions, one assembly each) and the fields are written on the
        // steps the orchestrator flags; the per-step series is the orchestrator's monitors.csv.
        if s.output {
            let io = |e: FemError| SolverError::new(FailCode::Io, e.to_string());
            self.writer.write_history(model).map_err(io)?;
            self.writer.write_fields(model).map_err(io)?;
        }
        Ok(())
    }

    fn hold_forces(&mut self, forces: &[[f64; 3]]) -> Result<(), SolverError> {
        self.model
            .set_nodal_forces(forces)
            .map_err(|e| SolverError::new(FailCode::Protocol, e.to_string()))
    }
}

impl Running for RunningFem {
    fn monitors(&self) -> Vec<f64> {
        let model = &self.model;
        let mut model_values = Vec::new();
        for nodes in &self.monitor_nodes {
            model_values.extend(
                nodes
                    .as_ref()
                    .map_or([f64::NAN; 3], |n| model.mean_displacement_of(n)),
            );
        }
        model_values.extend(model.total_external_load());
        model_values.push(model.kinetic_energy());
        model_values.extend(model.applied_load());
        let forces = &model.nodal_loads().forces;
        for shares in &self.contact_shares {
            let mut f = [0.0; 3];
            for (w, nf) in shares.iter().zip(forces) {
                for c in 0..3 {
                    f[c] += w * nf[c];
                }
            }
            model_values.extend(self.contact_components.iter().map(|&c| f[c]));
        }
        model_values.truncate(MAX_MONITORS);
        model_values
    }

    fn checkpoint(&mut self, step: u64, dir: &Path) -> Result<(), SolverError> {
        let expected = step * self.substeps as u64;
        if self.model.steps() != expected {
            return Err(SolverError::new(
                FailCode::Protocol,
                format!(
                    "checkpoint of step {step} requested ({} sub-steps each: step {expected} of the FEM), the FEM is at step {}",
                    self.substeps,
                    self.model.steps()
                ),
            ));
        }
        driver::write_checkpoint(dir, CHECKPOINT_FILE, &self.model.save_state())
    }

    fn finish(&mut self) -> Result<(), SolverError> {
        Ok(())
    }
}

/// The monitor names `[fem.output]` asks for, and the indices of its `contact_components`; an error
/// when they are more than a Done status carries ([`MAX_MONITORS`]). Checked at `--check` as at setup.
pub fn monitors(cfg: &OutputConfig) -> Result<(Vec<String>, Vec<usize>), FemError> {
    let contact_components =
        component_indices(&cfg.contact_components, "fem.output.contact_components")?;
    let names = monitor_names(cfg, &contact_components);
    if names.len() > MAX_MONITORS {
        return Err(FemError::Config(format!(
            "fem.output: {} monitors ({}), at most {MAX_MONITORS}: monitor fewer sets, surfaces or contact_components",
            names.len(),
            names.join(", ")
        )));
    }
    Ok((names, contact_components))
}

/// Monitor names: mean displacement of each chosen set, total external load (prescribed loads,
/// gravity and coupling forces), kinetic energy, applied load (the prescribed loads alone), the
/// chosen components of each `contact_force` surface's part of the coupling force ([`monitors`]
/// refuses more than [`MAX_MONITORS`]). Reactions are not monitored every step (each costs a force
/// assembly); they are in `fem_history.csv` on the output steps.
fn monitor_names(cfg: &OutputConfig, contact_components: &[usize]) -> Vec<String> {
    let mut names: Vec<String> = cfg
        .displacement
        .iter()
        .flat_map(|s| ["ux", "uy", "uz"].map(|c| format!("{s}_{c}")))
        .collect();
    names.extend(
        [
            "fext_x", "fext_y", "fext_z", "kinetic", "load_x", "load_y", "load_z",
        ]
        .map(String::from),
    );
    for s in &cfg.contact_force {
        names.extend(
            contact_components
                .iter()
                .map(|&c| format!("{s}_contact_{}", ["x", "y", "z"][c])),
        );
    }

    names
}
