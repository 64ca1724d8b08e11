//! Configuration: the `[fem]` table of a scenario file and the `[run]` table of standalone runs.
//!
//! All lengths in m, forces in N, pressures and moduli in Pa, times in s. Relative paths are
//! relative to the folder of the TOML file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{FemError, Result};
use crate::material::Material;
use crate::timefn::TimeFunction;

/// The `[fem]` table.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FemConfig {
    /// Orchestrator key (command line of the participant); ignored here.
    #[serde(default)]
    pub command: Option<Vec<String>>,
    /// Orchestrator key (solver name); ignored here.
    #[serde(default)]
    pub solver: Option<String>,
    /// Where the mesh comes from.
    pub mesh: MeshConfig,
    /// Elastic constants and density.
    pub material: Material,
    /// Geometrically nonlinear mode (total Lagrangian, St. Venant–Kirchhoff); default false.
    #[serde(default)]
    pub nonlinear: bool,
    /// Mass-proportional damping coefficient alpha of `C = alpha M + beta K` (1/s); default 0.
    #[serde(default)]
    pub damping: f64,
    /// Stiffness-proportional damping coefficient beta of `C = alpha M + beta K` (s); default 0. A
    /// mode of angular frequency omega gets the damping ratio beta·omega/2: it damps the mesh's
    /// high modes and leaves the structure's low ones alone. The stable step shrinks to
    /// (2/omega_max)·(√(1 + ζ²) − ζ), ζ = beta·omega_max/2.
    #[serde(default)]
    pub stiffness_damping: f64,
    /// Gravity acceleration (m/s^2, global frame); default [0, 0, 0].
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Safety factor on the stability limit 2/omega_max (-); default 0.9.
    #[serde(default = "default_safety")]
    pub safety: f64,
    /// Initial velocity of every node (m/s); default 0.
    #[serde(default)]
    pub initial_velocity: [f64; 3],
    /// Extra node sets selected by a box.
    #[serde(default)]
    pub sets: Vec<BoxSetConfig>,
    /// Fixed or prescribed degrees of freedom.
    #[serde(default)]
    pub fixed: Vec<FixedConfig>,
    /// Forces on the nodes of a set.
    #[serde(default)]
    pub nodal_loads: Vec<NodalLoadConfig>,
    /// Tractions or pressures on a named surface.
    #[serde(default)]
    pub surface_loads: Vec<SurfaceLoadConfig>,
    /// Which boundary faces form the coupling interface.
    #[serde(default)]
    pub interface: InterfaceConfig,
    /// What the CSV history records.
    #[serde(default)]
    pub output: OutputConfig,
}

fn default_safety() -> f64 {
    0.9
}

impl FemConfig {
    /// Checks every value that needs no mesh: material, damping, safety factor, gravity, initial
    /// velocity, the components and time functions of the fixed dofs and the time functions of
    /// the loads. Set and surface names are checked against the mesh when the model is built.
    pub fn validate(&self) -> Result<()> {
        self.material.validate("fem.material")?;
        if !(self.damping >= 0.0 && self.damping.is_finite()) {
            return Err(FemError::Config(format!(
                "fem.damping must be >= 0 1/s, got {}",
                self.damping
            )));
        }
        if !(self.stiffness_damping >= 0.0 && self.stiffness_damping.is_finite()) {
            return Err(FemError::Config(format!(
                "fem.stiffness_damping must be >= 0 s, got {}",
                self.stiffness_damping
            )));
        }
        if !(self.safety > 0.0 && self.safety <= 1.0) {
            return Err(FemError::Config(format!(
                "fem.safety must lie in (0, 1], got {}",
                self.safety
            )));
        }
        for (key, v) in [
            ("fem.gravity", self.gravity),
            ("fem.initial_velocity", self.initial_velocity),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(FemError::Config(format!("{key} must be finite, got {v:?}")));
            }
        }
        for (k, f) in self.fixed.iter().enumerate() {
            let key = format!("fem.fixed[{k}]");
            f.function.validate(&format!("{key}.function"))?;
            f.component_indices(&key)?;
        }
        for (k, l) in self.nodal_loads.iter().enumerate() {
            l.function
                .validate(&format!("fem.nodal_loads[{k}].function"))?;
        }
        for (k, s) in self.surface_loads.iter().enumerate() {
            s.function
                .validate(&format!("fem.surface_loads[{k}].function"))?;
        }
        Ok(())
    }
}

/// Mesh source, `kind = "gmsh" | "box" | "sleeper"`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MeshConfig {
    /// A Gmsh `.msh` file (2.2 or 4.1 ASCII); physical groups become named sets.
    Gmsh {
        /// Path of the file.
        path: PathBuf,
    },
    /// Structured box `[min, max]` (m); parts `xmin`, `xmax`, ..., `zmax`.
    Box {
        /// Lower corner (m).
        min: [f64; 3],
        /// Upper corner (m).
        max: [f64; 3],
        /// Target element size (m); used when `divisions` is absent.
        size: Option<f64>,
        /// Hexahedra per axis (each split into 6 tets).
        divisions: Option<[usize; 3]>,
    },
    /// B70-like sleeper; parts `base`, `top`, `rail_seat_left`, `rail_seat_right`, `end_left`, `end_right`
    /// (and `centre_plane` and `side` for a half sleeper; a quarter has `mid_plane` instead of the left
    /// seat and end).
    Sleeper {
        /// Target element size (m).
        size: f64,
        /// Only the half y >= 0, with the cut face as part `centre_plane`; default false.
        #[serde(default)]
        half: bool,
        /// Only the quarter x >= 0, y >= 0 (implies `half`), with the cut face x = 0 as part
        /// `mid_plane`; default false.
        #[serde(default)]
        quarter: bool,
    },
}

/// A node set of all nodes inside a box (bounds inclusive, with a relative tolerance of 1e-9 of the mesh size).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSetConfig {
    /// Name of the new set.
    pub name: String,
    /// Lower corner (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
}

/// Prescribed displacement `value * function(t)` on the chosen components of a set.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedConfig {
    /// Node set or surface name.
    pub set: String,
    /// Components to fix, any of "x", "y", "z" (e.g. "xz"); default "xyz".
    #[serde(default = "xyz")]
    pub components: String,
    /// Prescribed displacement (m); default 0.
    #[serde(default)]
    pub value: [f64; 3],
    /// Time function multiplying `value`; default constant 1.
    #[serde(default)]
    pub function: TimeFunction,
}

impl FixedConfig {
    /// The fixed components as indices 0 (x), 1 (y), 2 (z), in the order written; `key` names
    /// this entry in the error (e.g. `fem.fixed[0]`).
    pub fn component_indices(&self, key: &str) -> Result<Vec<usize>> {
        component_indices(&self.components, &format!("{key}.components"))
    }
}

/// The components named by `letters` ("x", "y", "z", e.g. "xz") as indices 0, 1, 2, in the order
/// written; `key` names the key in the error.
pub fn component_indices(letters: &str, key: &str) -> Result<Vec<usize>> {
    letters
        .chars()
        .map(|ch| match ch {
            'x' | 'X' => Ok(0),
            'y' | 'Y' => Ok(1),
            'z' | 'Z' => Ok(2),
            _ => Err(FemError::Config(format!(
                "{key}: '{letters}' is not a combination of x, y, z"
            ))),
        })
        .collect()
}

fn xyz() -> String {
    "xyz".into()
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            displacement: Vec::new(),
            reaction: Vec::new(),
            contact_force: Vec::new(),
            contact_components: xyz(),
        }
    }
}

/// Force `force * function(t)` on every node of a set.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodalLoadConfig {
    /// Node set or surface name.
    pub set: String,
    /// Force per node (N, global frame), unless `total` is true.
    pub force: [f64; 3],
    /// When true, `force` is the total over the set, shared equally by its nodes; default false.
    #[serde(default)]
    pub total: bool,
    /// Time function; default constant 1.
    #[serde(default)]
    pub function: TimeFunction,
}

/// Traction (Pa, global frame) and/or pressure (Pa, positive pushes into the body) on a
/// surface, lumped to the nodes as `area / 3` per triangle vertex.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceLoadConfig {
    /// Surface name.
    pub surface: String,
    /// Traction vector (Pa); default 0.
    #[serde(default)]
    pub traction: [f64; 3],
    /// Pressure on the reference normal (Pa); default 0.
    #[serde(default)]
    pub pressure: f64,
    /// Time function; default constant 1.
    #[serde(default)]
    pub function: TimeFunction,
}

/// Interface selection. With neither key, every boundary face is on the interface.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterfaceConfig {
    /// Named surfaces whose boundary faces form the interface.
    #[serde(default)]
    pub surfaces: Vec<String>,
    /// Keep only boundary faces whose centroid lies in this box: `[[xmin, ymin, zmin], [xmax, ymax, zmax]]` (m).
    pub within: Option<[[f64; 3]; 2]>,
}

/// History output selection.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Sets whose mean displacement (m) is recorded.
    #[serde(default)]
    pub displacement: Vec<String>,
    /// Sets whose reaction force (N, sum of f_int - f_ext) is recorded.
    #[serde(default)]
    pub reaction: Vec<String>,
    /// Surfaces whose part of the coupling force (N, the force of the other solver on the
    /// interface) is monitored every step; an interface node shared by several faces gives each
    /// face's surface its share (see [`crate::interface::Interface::surface_shares`]), so that
    /// surfaces that tile the interface add up to the whole.
    #[serde(default)]
    pub contact_force: Vec<String>,
    /// Components of each `contact_force` monitored: letters of "xyz". Default "xyz".
    #[serde(default = "xyz")]
    pub contact_components: String,
}

/// The `[run]` table of a standalone run.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Number of steps; or give `duration`.
    pub steps: Option<u64>,
    /// Simulated time (s); the step count is `ceil(duration / dt)`.
    pub duration: Option<f64>,
    /// Time step (s); default `dt_safety` × the model's critical step (its own safety factor
    /// applied). A dt above the critical step is refused.
    pub dt: Option<f64>,
    /// Multiplier of the critical step when `dt` is absent, in (0, 1]; default 1.
    #[serde(default = "one_f64")]
    pub dt_safety: f64,
    /// Steps between VTU outputs; default 0 = first and last step only.
    #[serde(default)]
    pub output_interval: u64,
    /// Steps between CSV history rows; default 1.
    #[serde(default = "one_u64")]
    pub history_interval: u64,
    /// Steps between checkpoints; default 0 = only at the end.
    #[serde(default)]
    pub checkpoint_interval: u64,
    /// Rayon threads; default: all cores.
    pub threads: Option<usize>,
}

fn one_u64() -> u64 {
    1
}

fn one_f64() -> f64 {
    1.0
}

/// A whole scenario file: `[fem]` and `[run]` are ours, the other tables are kept opaque.
#[derive(Debug, Clone, Deserialize)]
pub struct ScenarioFile {
    /// Orchestrator table.
    pub simulation: Option<toml::Value>,
    /// DEM table.
    pub dem: Option<toml::Value>,
    /// Coupling table.
    pub coupling: Option<toml::Value>,
    /// Our table.
    pub fem: Option<FemConfig>,
    /// Standalone run table.
    pub run: Option<RunConfig>,
}

/// A parsed scenario together with the folder its relative paths refer to.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The parsed file.
    pub file: ScenarioFile,
    /// Folder of the TOML file.
    pub base_dir: PathBuf,
    /// Path of the TOML file.
    pub path: PathBuf,
}

impl Scenario {
    /// Reads and parses a scenario file; errors name the file, line, column and key.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| FemError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file =
            Self::parse(&text).map_err(|e| FemError::Config(format!("{}: {e}", path.display())))?;
        let base_dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Ok(Scenario {
            file,
            base_dir,
            path: path.to_path_buf(),
        })
    }

    /// Parses scenario text (errors carry line/column and key path).
    pub fn parse(text: &str) -> std::result::Result<ScenarioFile, toml::de::Error> {
        toml::from_str(text)
    }

    /// The `[fem]` table, or an error naming the file.
    pub fn fem(&self) -> Result<&FemConfig> {
        self.file.fem.as_ref().ok_or_else(|| {
            FemError::Config(format!("{}: missing [fem] table", self.path.display()))
        })
    }
}
