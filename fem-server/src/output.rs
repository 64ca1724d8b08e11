//! Outputs: one VTU per output step collected in a PVD, a CSV history, checkpoint files.

use std::path::{Path, PathBuf};

use cosim_io::csv::CsvSeries;
use cosim_io::pvd::PvdSeries;
use cosim_io::vtu::{CellType, UnstructuredGrid};

use crate::config::OutputConfig;
use crate::element::von_mises;
use crate::error::{FemError, Result};
use crate::model::Model;

fn out_err(path: &Path, e: impl std::fmt::Display) -> FemError {
    FemError::Output {
        path: path.to_path_buf(),
        msg: e.to_string(),
    }
}

/// Writes the mesh with point data `displacement` (m), `velocity` (m/s, half-step) and cell data
/// `stress` (Cauchy, 9 components, Pa) and `von_mises` (Pa), on the reference coordinates.
pub fn write_vtu(model: &Model, path: &Path) -> Result<()> {
    let mesh = model.mesh();
    let mut g = UnstructuredGrid::new();
    g.add_points(&mesh.nodes);
    for t in &mesh.tets {
        g.add_cell(CellType::Tetra, &t.map(u64::from));
    }
    g.point_data(
        "displacement",
        3,
        model.displacements().iter().flatten().copied().collect(),
    );
    g.point_data(
        "velocity",
        3,
        model.velocities().iter().flatten().copied().collect(),
    );
    let s = model.element_stresses();
    g.cell_data(
        "stress",
        9,
        s.iter().flat_map(|m| m.iter().flatten().copied()).collect(),
    );
    g.cell_data("von_mises", 1, s.iter().map(von_mises).collect());
    g.cell_data_i64(
        "element_id",
        mesh.tet_ids.iter().map(|&i| i as i64).collect(),
    );
    g.write(path).map_err(|e| out_err(path, e))
}

/// A folder of outputs: `fem.pvd` with `fem_NNNNNN.vtu` files, and `fem_history.csv`.
pub struct OutputWriter {
    dir: PathBuf,
    pvd: PvdSeries,
    csv: CsvSeries,
    cfg: OutputConfig,
}

impl OutputWriter {
    /// Creates the folder and the history file (header: time, step, mean displacement of each
    /// chosen set, reaction of each chosen set, total external load, kinetic and strain energy).
    /// With `resume`, the history is appended to and the PVD keeps entries up to the current time.
    pub fn new(dir: &Path, cfg: &OutputConfig, model: &mut Model, resume: bool) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(|source| FemError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        // Check the set names now rather than at the first row.
        for s in cfg.displacement.iter() {
            model.mean_displacement(s)?;
        }
        for s in cfg.reaction.iter() {
            model.reaction(s)?;
        }
        let header = Self::header(cfg);
        let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
        let csv_path = dir.join("fem_history.csv");
        let csv = if resume {
            // Drop rows written after the checkpoint by the interrupted run, so none is doubled.
            let steps = model.steps() as f64;
            CsvSeries::resume(&csv_path, &hdr, 1, |s| s <= steps)
        } else {
            CsvSeries::create(&csv_path, &hdr)
        }
        .map_err(|e| out_err(&csv_path, e))?;
        let pvd_path = dir.join("fem.pvd");
        let pvd = if resume {
            // Re-list the VTU files written before the checkpoint.
            PvdSeries::resume(&pvd_path, model.time()).map_err(|e| out_err(dir, e))?
        } else {
            PvdSeries::new(&pvd_path)
        };
        Ok(OutputWriter {
            dir: dir.to_path_buf(),
            pvd,
            csv,
            cfg: cfg.clone(),
        })
    }

    fn header(cfg: &OutputConfig) -> Vec<String> {
        let mut h = vec!["time".to_string(), "step".to_string()];
        for s in &cfg.displacement {
            h.extend(["ux", "uy", "uz"].map(|c| format!("{s}_{c}")));
        }
        for s in &cfg.reaction {
            h.extend(["rx", "ry", "rz"].map(|c| format!("{s}_{c}")));
        }
        h.extend(["fext_x", "fext_y", "fext_z", "kinetic", "strain"].map(String::from));
        h
    }

    /// Writes one VTU for the current state and adds it to the PVD.
    pub fn write_fields(&mut self, model: &Model) -> Result<PathBuf> {
        let name = format!("fem_{:08}.vtu", model.steps());
        let path = self.dir.join(&name);
        write_vtu(model, &path)?;
        self.pvd
            .add(model.time(), Path::new(&name))
            .map_err(|e| out_err(&self.dir, e))?;
        Ok(path)
    }

    /// Appends one history row for the current state.
    pub fn write_history(&mut self, model: &mut Model) -> Result<()> {
        let mut row = vec![model.time(), model.steps() as f64];
        for s in &self.cfg.displacement {
            row.extend(model.mean_displacement(s)?);
        }
        for s in &self.cfg.reaction {
            row.extend(model.reaction(s)?);
        }
        row.extend(model.total_external_load());
        row.push(model.kinetic_energy());
        row.push(model.strain_energy());
        let p = self.dir.join("fem_history.csv");
        self.csv.row(&row).map_err(|e| out_err(&p, e))
    }

    /// Writes `checkpoint_NNNNNNNN.bin` atomically and returns its path.
    pub fn write_checkpoint(&self, model: &Model) -> Result<PathBuf> {
        let path = self
            .dir
            .join(format!("checkpoint_{:08}.bin", model.steps()));
        cosim_io::write_atomic(&path, &model.save_state()).map_err(|source| FemError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(path)
    }
}
