//! Output: VTU of the stones (polygon faces; cell data id, size, velocity) and of the contact network (one line
//! per contact; cell data force), PVD series of both, and a CSV of the monitors. Callable at any step.

use std::path::{Path, PathBuf};

use cosim_io::csv::CsvSeries;
use cosim_io::pvd::PvdSeries;
use cosim_io::vtu::{CellType, UnstructuredGrid};

use crate::error::{DemError, Result};
use crate::interaction::Other;
use crate::scene::{Monitors, Scene};

fn err(e: impl std::fmt::Display) -> DemError {
    DemError::Output(e.to_string())
}

/// Grid of all stones: every face a polygon cell; cell data `id`, `size` (equivalent-sphere diameter (6V/π)^⅓,
/// m), `velocity` (m/s).
pub fn stones_grid(scene: &Scene) -> UnstructuredGrid {
    let mut g = UnstructuredGrid::new();
    let (mut ids, mut size, mut vel) = (Vec::new(), Vec::new(), Vec::new());
    for (i, b) in scene.bodies.iter().enumerate() {
        let s = &scene.shapes[b.shape as usize];
        let r = b.rot();
        let pts: Vec<[f64; 3]> = s.vertices.iter().map(|v| (r * v + b.pos).into()).collect();
        let base = g.add_points(&pts);
        let d = (6.0 * s.volume / std::f64::consts::PI).cbrt();
        for f in 0..s.n_faces() {
            let nodes: Vec<u64> = s.face_verts[s.face_range(f)]
                .iter()
                .map(|&k| base + k as u64)
                .collect();
            g.add_cell(CellType::Polygon, &nodes);
            ids.push(i as i64);
            size.push(d);
            vel.extend_from_slice(b.vel.as_slice());
        }
    }
    g.cell_data_i64("id", ids);
    g.cell_data("size", 1, size);
    g.cell_data("velocity", 3, vel);
    g
}

/// Grid of the contact network: one line per contact in overlap from stone A's centroid to the other body's
/// centroid (or to the contact point for walls and FEM triangles); cell data `force` (on B, N), `normal_force`
/// magnitude (N), `volume` (m³), `kind` (0 stone, 1 wall, 2 FEM triangle).
pub fn contacts_grid(scene: &Scene) -> UnstructuredGrid {
    let mut g = UnstructuredGrid::new();
    let (mut force, mut fnm, mut vol, mut kind) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for p in &scene.pairs {
        let Some(r) = &p.result else { continue };
        let a = scene.bodies[p.a as usize].pos;
        let (b, k) = match p.other {
            Other::Body(j) => (scene.bodies[j as usize].pos, 0),
            Other::Wall(_) => (r.centroid, 1),
            Other::Tri(_) => (r.centroid, 2),
        };
        let i0 = g.add_point(a.into());
        let i1 = g.add_point(b.into());
        g.add_cell(CellType::Line, &[i0, i1]);
        force.extend_from_slice((r.fn_ + r.fs).as_slice());
        fnm.push(r.fn_.norm());
        vol.push(r.volume);
        kind.push(k);
    }
    g.cell_data("force", 3, force);
    g.cell_data("normal_force", 1, fnm);
    g.cell_data("volume", 1, vol);
    g.cell_data_i64("kind", kind);
    g
}

/// Header of the monitors CSV.
pub const MONITOR_HEADER: [&str; 10] = [
    "step",
    "time",
    "kinetic_energy",
    "max_speed",
    "contacts",
    "outside",
    "fem_fx",
    "fem_fy",
    "fem_fz",
    "rebuilds",
];

/// Writes numbered VTU files, PVD series and the monitors CSV into one folder.
pub struct OutputWriter {
    dir: PathBuf,
    stones: PvdSeries,
    contacts: PvdSeries,
    csv: CsvSeries,
    count: usize,
}

impl OutputWriter {
    /// Creates the folder and the series `stones.pvd`, `contacts.pvd`, `monitors.csv`.
    pub fn new(dir: &Path) -> Result<Self> {
        Self::open(dir, None)
    }

    /// Continues the series in `dir` after a restart from a checkpoint of `scene` (its step and
    /// time): rows and frames written after the checkpoint by the interrupted run are dropped, the
    /// earlier ones kept, and frame numbering goes on after the kept frames.
    pub fn resume(dir: &Path, scene: &Scene) -> Result<Self> {
        Self::open(dir, Some((scene.step_count, scene.time)))
    }

    fn open(dir: &Path, resume: Option<(u64, f64)>) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(|source| DemError::Io {
            path: dir.into(),
            source,
        })?;
        let (stones, contacts, csv) = match resume {
            None => (
                PvdSeries::new(&dir.join("stones.pvd")),
                PvdSeries::new(&dir.join("contacts.pvd")),
                CsvSeries::create(&dir.join("monitors.csv"), &MONITOR_HEADER),
            ),
            Some((step, time)) => (
                PvdSeries::resume(&dir.join("stones.pvd"), time).map_err(err)?,
                PvdSeries::resume(&dir.join("contacts.pvd"), time).map_err(err)?,
                CsvSeries::resume(&dir.join("monitors.csv"), &MONITOR_HEADER, 0, |s| {
                    s <= step as f64
                }),
            ),
        };
        Ok(OutputWriter {
            dir: dir.into(),
            count: stones.len(),
            stones,
            contacts,
            csv: csv.map_err(err)?,
        })
    }

    /// Writes one frame.
    pub fn write(&mut self, scene: &Scene) -> Result<()> {
        let sname = format!("stones_{:06}.vtu", self.count);
        let cname = format!("contacts_{:06}.vtu", self.count);
        stones_grid(scene)
            .write(&self.dir.join(&sname))
            .map_err(err)?;
        contacts_grid(scene)
            .write(&self.dir.join(&cname))
            .map_err(err)?;
        self.stones
            .add(scene.time, Path::new(&sname))
            .map_err(err)?;
        self.contacts
            .add(scene.time, Path::new(&cname))
            .map_err(err)?;
        self.monitor_row(scene)?;
        self.count += 1;
        Ok(())
    }

    /// Appends one row to the monitors CSV.
    pub fn monitor_row(&mut self, scene: &Scene) -> Result<()> {
        self.monitor_row_of(scene, &scene.monitors())
    }

    /// Appends one row to the monitors CSV from monitors `m` already computed for `scene` (they walk
    /// every pair and body: a coupled step computes them once).
    pub fn monitor_row_of(&mut self, scene: &Scene, m: &Monitors) -> Result<()> {
        self.csv
            .row(&[
                m.step as f64,
                m.time,
                m.kinetic_energy,
                m.max_speed,
                m.n_contacts as f64,
                m.outside as f64,
                m.fem_force.x,
                m.fem_force.y,
                m.fem_force.z,
                scene.rebuilds as f64,
            ])
            .map_err(err)
    }
}
