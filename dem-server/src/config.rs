//! Configuration: the `[dem]` table of a scenario file (and the `[run]` table of standalone runs), and building
//! a scene from it.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use rand::SeedableRng;
use serde::Deserialize;

use crate::ballast::generator::{StoneSpec, lattice_placements, random_stones};
use crate::ballast::grading::Grading;
use crate::ballast::packing::rain_placements;
use crate::bay::BayConfig;
use crate::contact::Material;
use crate::deposition::{DepositionConfig, Settled, cached_bed, key_of_file, settled_bed};
use crate::error::{DemError, Result};
use crate::scene::{Container, Scene};
use crate::wall::{Wall, box_walls};

/// A whole scenario file as the DEM sees it: its own `[dem]` table, the standalone `[run]` table, and the other
/// participants' tables kept opaque.
#[derive(Debug, Deserialize)]
pub struct ScenarioFile {
    pub dem: Option<DemConfig>,
    pub run: Option<RunConfig>,
    pub simulation: Option<toml::Value>,
    pub fem: Option<toml::Value>,
    pub coupling: Option<toml::Value>,
}

/// The `[dem]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemConfig {
    /// Orchestrator key (command line of the participant); ignored here.
    #[serde(default)]
    pub command: Option<Vec<String>>,
    /// Orchestrator key (solver name); ignored here.
    #[serde(default)]
    pub solver: Option<String>,
    /// Gravity (m/s²). Default [0, 0, −9.81].
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Cundall local damping λ in [0, 1). Default 0.2 (YADE's).
    #[serde(default = "default_damping")]
    pub damping: f64,
    /// Broad-phase margin (m). Default: 0.1 × the smallest stone's circumscribed radius.
    #[serde(default)]
    pub margin: Option<f64>,
    /// Worker threads (rayon). Default: rayon's choice (all cores).
    #[serde(default)]
    pub threads: Option<usize>,
    /// FEM prism thickness relative to √(2·triangle area). Default 0.5 ([`crate::fem_surface::DEFAULT_THICKNESS_FACTOR`]).
    #[serde(default = "default_thickness")]
    pub fem_thickness_factor: f64,
    /// Material of the FEM particles (name from `materials`). Default: the first material.
    #[serde(default)]
    pub fem_material: Option<String>,
    /// Particle groups (at least one).
    pub materials: Vec<Material>,
    /// A box container (walls on its faces).
    #[serde(default)]
    pub container: Option<ContainerConfig>,
    /// Extra infinite walls.
    #[serde(default)]
    pub walls: Vec<WallConfig>,
    /// Random ballast to generate.
    #[serde(default)]
    pub ballast: Option<BallastConfig>,
    /// Stones file to load (format in FORMATS.md), relative to the scenario file's folder.
    #[serde(default)]
    pub stones_file: Option<PathBuf>,
    /// Settle the stones before the run (and cache the settled bed).
    #[serde(default)]
    pub deposition: Option<DepositionConfig>,
    /// A ballast bay deposited around the sleeper (the FEM interface) at setup, of `ballast` stones settled by
    /// `deposition`; it makes its own walls (no `container`).
    #[serde(default)]
    pub bay: Option<BayConfig>,
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}
fn default_damping() -> f64 {
    0.2
}
fn default_thickness() -> f64 {
    crate::fem_surface::DEFAULT_THICKNESS_FACTOR
}

/// `[dem.container]`: the box [lo, hi] (m).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainerConfig {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    /// No lid. Default true.
    #[serde(default = "yes")]
    pub open_top: bool,
    /// Material name. Default: the first material.
    #[serde(default)]
    pub material: Option<String>,
    /// Material of the floor (e.g. rough subgrade under frictionless symmetry walls). Default: `material`.
    #[serde(default)]
    pub floor_material: Option<String>,
}

fn yes() -> bool {
    true
}

/// `[[dem.walls]]`: an infinite wall through `point` (m) with `normal` pointing into the domain.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    pub point: [f64; 3],
    pub normal: [f64; 3],
    #[serde(default)]
    pub material: Option<String>,
}

/// `[dem.ballast]`: random stones placed on a lattice in the container (or `region`) for deposition.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallastConfig {
    /// Number of stones (required, except with `[dem.bay]`, which rains stones until the bay is full).
    #[serde(default)]
    pub count: Option<usize>,
    /// Random seed. Default 1.
    #[serde(default = "one")]
    pub seed: u64,
    /// Material name. Default: the first material.
    #[serde(default)]
    pub material: Option<String>,
    /// Mean elongation I/L (default 0.7) and half spread (default 0.1).
    #[serde(default = "default_e")]
    pub elongation: f64,
    #[serde(default = "default_spread")]
    pub elongation_spread: f64,
    /// Mean flatness S/I (default 0.65) and half spread (default 0.1).
    #[serde(default = "default_f")]
    pub flatness: f64,
    #[serde(default = "default_spread")]
    pub flatness_spread: f64,
    /// Grading: [[sieve size (m), fraction passing by mass (0..1)], …]. Default EN 13450 31.5/50.
    #[serde(default)]
    pub grading: Option<Vec<[f64; 2]>>,
    /// Region [lo, hi] (m) whose horizontal extent receives the stones. Default: the container.
    #[serde(default)]
    pub region: Option<[[f64; 3]; 2]>,
    /// How the stones are placed: "lattice" (a cubic lattice of pitch 2·max radius, layer above layer, for a
    /// dynamic fall) or "rain" (lowered one by one onto the heap until they touch: a gap-free loose heap that
    /// settles quickly; the region's x and y bounds act as walls). Default "lattice".
    #[serde(default)]
    pub placement: Placement,
}

/// `[dem.ballast] placement`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    #[default]
    Lattice,
    Rain,
}

impl BallastConfig {
    /// The stones' shape and size distribution; fails on a bad grading, naming the key.
    pub fn spec(&self) -> Result<StoneSpec> {
        let grading = match &self.grading {
            Some(g) => Grading {
                points: g.iter().map(|p| (p[0], p[1])).collect(),
            },
            None => Grading::en13450_31_5_50(),
        };
        grading.validate("[dem.ballast] grading")?;
        Ok(StoneSpec {
            grading,
            elongation: self.elongation,
            elongation_spread: self.elongation_spread,
            flatness: self.flatness,
            flatness_spread: self.flatness_spread,
        })
    }
}

fn one() -> u64 {
    1
}
fn default_e() -> f64 {
    0.7
}
fn default_f() -> f64 {
    0.65
}
fn default_spread() -> f64 {
    0.1
}

/// `[run]`: standalone run control.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Simulated time (s) to run (from the restart time when resuming); or give `steps`.
    #[serde(default)]
    pub duration: Option<f64>,
    /// Number of steps; or give `duration`.
    #[serde(default)]
    pub steps: Option<u64>,
    /// Time step (s), refused above the critical step. Default: `dt_safety` × the critical step.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Multiplier of the critical step when `dt` is absent, in (0, 1]. Default 1 (the critical step has its own
    /// safety).
    #[serde(default = "unit")]
    pub dt_safety: f64,
    /// The old name of `dt_safety`: refused by the run with a message naming the new key.
    #[serde(default)]
    pub dt_factor: Option<toml::Value>,
    /// Steps between VTU/CSV outputs (and after the last), as the FEM's `[run]` and the orchestrator's
    /// `[simulation]` count it; 0: the first and the last only. Default: 20 outputs over the run. A float (the old form, in seconds) is refused
    /// by the run with the step count to give instead, see [`OutputInterval`].
    #[serde(default)]
    pub output_interval: Option<OutputInterval>,
    /// Write a checkpoint every this many steps (0 = only at the end). Default 0.
    #[serde(default)]
    pub checkpoint_interval: u64,
    /// The old name of `checkpoint_interval`: refused by the run with a message naming the new key.
    #[serde(default)]
    pub checkpoint_every: Option<toml::Value>,
}

/// `[run] output_interval` as written: a whole number of steps, or a float, the old form in seconds (refused).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum OutputInterval {
    /// Steps between outputs.
    Steps(i64),
    /// The old form (s).
    Seconds(f64),
}

fn unit() -> f64 {
    1.0
}

/// Gap (m) the rain packing leaves between a stone and the walls and stones it comes to rest on: small against
/// the stones (mm) and closed within a few steps of settling.
const RAIN_CLEARANCE: f64 = 1e-4;

/// Reads a scenario file; errors name the file, and toml's messages keep the line, column and key path.
pub fn read_scenario(path: &Path) -> Result<ScenarioFile> {
    let text = std::fs::read_to_string(path).map_err(|source| DemError::Io {
        path: path.into(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| DemError::Format {
        path: path.into(),
        message: e.to_string(),
    })
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

impl DemConfig {
    /// Builds the scene and, with a `[dem.deposition]` table, settles it (or takes the settled bed from the
    /// cache). Returns the scene and what the deposition did.
    pub fn build_settled(&self, base: &Path) -> Result<(Scene, Option<Settled>)> {
        let mut scene = self.build(base)?;
        // A bay is deposited at setup, around the sleeper ([`DemConfig::deposit_bay`]).
        let Some(dep) = self.deposition.as_ref().filter(|_| self.bay.is_none()) else {
            return Ok((scene, None));
        };
        let settled = settled_bed(&mut scene, dep, &self.bed_key(base)?)?;
        Ok((scene, Some(settled)))
    }

    /// With a `[dem.bay]`, deposits the bay around the sleeper's surface (`nodes` in m, world frame, and
    /// `triangles`: the FEM interface) into `scene` as built by [`DemConfig::build`], or takes it from the
    /// cache; the interface becomes the scene's FEM surface. None without a bay.
    pub fn deposit_bay(
        &self,
        scene: &mut Scene,
        base: &Path,
        nodes: &[[f64; 3]],
        triangles: &[[u32; 3]],
    ) -> Result<Option<Settled>> {
        let Some(bay) = &self.bay else {
            return Ok(None);
        };
        let (Some(b), Some(dep)) = (&self.ballast, &self.deposition) else {
            return Err(DemError::Config(
                "[dem.bay] needs a [dem.ballast] table (the stones) and a [dem.deposition] table (their settling)"
                    .into(),
            ));
        };
        let spec = b.spec()?;
        let material = self.material(scene, &b.material, "ballast.material")?;
        let mut key = self.bed_key(base)?;
        // The keys a box bed does not depend on, but a bay deposited against the sleeper's prisms does.
        key.push_str(&format!(
            "\nbay gap {:?} prism thickness {:?} prism material {:?} prism version {}\n",
            dep.gap,
            self.fem_thickness_factor,
            self.fem_material,
            crate::fem_surface::PRISM_VERSION
        ));
        let bits: Vec<u8> = nodes
            .iter()
            .flatten()
            .flat_map(|x| x.to_bits().to_le_bytes())
            .chain(triangles.iter().flatten().flat_map(|i| i.to_le_bytes()))
            .collect();
        key.push_str(&format!(
            "interface {:016x}",
            cosim_util::hash::fnv1a(&bits)
        ));
        let settled = cached_bed(scene, dep, &key, |scene| {
            let bed = crate::bay::Bay {
                config: bay,
                deposition: dep,
                spec: &spec,
                seed: b.seed,
                material,
            };
            bed.deposit(scene, nodes, triangles, &|s: &Scene| self.margin_for(s))
                .map(|bed| bed.settled)
        })?;
        // The FEM surface is the deposited (or cached, keyed by the same interface and prisms) bay's own, with
        // its contacts: set anew, it would drop their shear springs, and the crib's friction on the sleeper's
        // sides with them (the B70 quarter bay then pressed on its base with 4.6 kN at the first window
        // instead of the 0.72 kN that carried its 0.70 kN weight).
        Ok(Some(settled))
    }

    /// Canonical text of everything that determines the deposited bed: this table without the keys that act
    /// only after deposition (or not on the physics), and the content of the stones file.
    fn bed_key(&self, base: &Path) -> Result<String> {
        let mut c = self.clone();
        c.command = None;
        c.solver = None;
        c.threads = None;
        c.damping = 0.0;
        c.fem_thickness_factor = 0.0;
        c.fem_material = None;
        if let Some(d) = &mut c.deposition {
            d.cache = false;
            d.cache_dir = None;
            d.gap = None;
        }
        let mut key = format!("{c:?}");
        if let Some(f) = &self.stones_file {
            key.push('\n');
            key.push_str(&key_of_file(&base.join(f))?);
        }
        Ok(key)
    }

    /// The broad-phase margin (m): `margin`, else a tenth of the smallest stone's circumscribed radius (at most
    /// 1 cm).
    pub fn margin_for(&self, scene: &Scene) -> Result<f64> {
        match self.margin {
            Some(m) if m > 0.0 => Ok(m),
            Some(m) => Err(DemError::Config(format!("[dem] margin = {m} must be > 0"))),
            None => Ok(0.1
                * scene
                    .shapes
                    .iter()
                    .map(|s| s.radius)
                    .fold(f64::INFINITY, f64::min)
                    .min(0.1)),
        }
    }

    fn material(&self, scene: &Scene, name: &Option<String>, key: &str) -> Result<u32> {
        match name {
            None => Ok(0),
            Some(n) => scene
                .material_index(n)
                .ok_or_else(|| DemError::Config(format!("[dem] {key}: unknown material '{n}'"))),
        }
    }

    /// Builds the scene: materials, walls, container, stones (loaded or generated). `base` is the folder of the
    /// scenario file, for relative paths.
    pub fn build(&self, base: &Path) -> Result<Scene> {
        if let Some(d) = &self.deposition {
            d.validate()?;
        }
        if !(0.0..1.0).contains(&self.damping) {
            return Err(DemError::Config(format!(
                "[dem] damping = {} must be in [0, 1)",
                self.damping
            )));
        }
        if !(self.fem_thickness_factor > 0.0) {
            return Err(DemError::Config(
                "[dem] fem_thickness_factor must be > 0".into(),
            ));
        }
        if let Some(bay) = &self.bay {
            bay.validate()?;
            if self.container.is_some() {
                return Err(DemError::Config(
                    "[dem.container] and [dem.bay] exclude each other: the bay makes its own walls"
                        .into(),
                ));
            }
            if self.ballast.as_ref().is_some_and(|b| b.count.is_some()) {
                return Err(DemError::Config(
                    "[dem.ballast] count: not used with [dem.bay], which rains stones until it is full".into(),
                ));
            }
        }
        let mut scene = Scene::new(self.materials.clone(), v3(self.gravity), self.damping, 0.0)?;
        scene.fem_thickness_factor = self.fem_thickness_factor;
        if let Some(bay) = &self.bay {
            bay.materials(&scene, 0)?;
        }
        if let Some(c) = &self.container {
            let m = self.material(&scene, &c.material, "container.material")?;
            let (lo, hi) = (v3(c.lo), v3(c.hi));
            if !(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z) {
                return Err(DemError::Config(
                    "[dem.container] lo must be below hi on every axis".into(),
                ));
            }
            let floor = match &c.floor_material {
                None => m,
                name => self.material(&scene, name, "container.floor_material")?,
            };
            for (k, mut w) in box_walls(lo, hi, c.open_top, m).into_iter().enumerate() {
                // box_walls puts the floor first.
                if k == 0 {
                    w.material = floor;
                }
                scene.add_wall(w);
            }
            scene.container = Some(Container {
                lo,
                hi,
                open_top: c.open_top,
            });
        }
        for (k, w) in self.walls.iter().enumerate() {
            let m = self.material(&scene, &w.material, &format!("walls[{k}].material"))?;
            if !(v3(w.normal).norm() > 0.0) {
                return Err(DemError::Config(format!("[dem] walls[{k}].normal is zero")));
            }
            scene.add_wall(Wall::new(v3(w.point), v3(w.normal), m));
        }
        if let Some(f) = &self.stones_file {
            let path = base.join(f);
            crate::stones_file::load(&mut scene, &path)?;
        }
        if let Some(b) = self.ballast.as_ref().filter(|_| self.bay.is_none()) {
            let m = self.material(&scene, &b.material, "ballast.material")?;
            let spec = b.spec()?;
            let count = b.count.ok_or_else(|| {
                DemError::Config("[dem.ballast] count: missing (the number of stones)".into())
            })?;
            let (lo, hi) = match (b.region, &self.container) {
                (Some(r), _) => (v3(r[0]), v3(r[1])),
                (None, Some(c)) => (v3(c.lo), v3(c.hi)),
                (None, None) => {
                    return Err(DemError::Config(
                        "[dem.ballast] needs a region or a [dem.container]".into(),
                    ));
                }
            };
            let mut rng = rand_pcg::Pcg64::seed_from_u64(b.seed);
            let stones = random_stones(&mut rng, &spec, count)?;
            let places = match b.placement {
                Placement::Lattice => lattice_placements(&mut rng, &stones, lo, hi),
                Placement::Rain => rain_placements(&mut rng, &stones, lo, hi, RAIN_CLEARANCE)?,
            };
            for (s, p) in stones.into_iter().zip(places) {
                scene.add_body(s, p, m);
            }
        }
        scene.margin = self.margin_for(&scene)?;
        if let Some(name) = &self.fem_material {
            scene.fem_material = self.material(&scene, &Some(name.clone()), "fem_material")?;
        }
        Ok(scene)
    }
}
