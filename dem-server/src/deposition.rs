//! Deposition of a ballast bed before the coupled run: a damped settling of the generated stones under gravity,
//! a cache of the settled bed keyed by everything that determines it, and the vertical placement of the bed
//! just under the FEM interface (the sleeper is then "laid" on the bed by gravity in the coupled run).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{DemError, Result};
use crate::scene::Scene;

/// Format of a cached bed file; part of the cache key. The key holds the configuration, not the code: bump this
/// whenever the scene's serialisation, the stone generator, the packing or the settling changes what a given
/// configuration deposits, or stale beds would be reused.
const BED_VERSION: u32 = 8;

/// `[dem.deposition]`: settle the stones before the run (and cache the result).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepositionConfig {
    /// Longest settling time (s). Default 0.5.
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Settling ends early, but not before a tenth of `duration`, once every stone is slower than this (m/s).
    /// Default 0.01.
    #[serde(default = "default_speed")]
    pub rest_speed: f64,
    /// Cundall local damping during settling, in [0, 1). Default 0.4.
    #[serde(default = "default_damping")]
    pub damping: f64,
    /// Settling time step (s). Default: the scene's critical step (of the scaled masses).
    #[serde(default)]
    pub dt: Option<f64>,
    /// Density scaling of the settling: stones are `density_scale` times heavier while they settle, which
    /// leaves the gravity-driven motion unchanged but allows a √density_scale times longer stable step. The
    /// real masses are restored afterwards and the bed relaxes for `relax_duration` (the contacts, pressed
    /// density_scale times harder, spring back). Default 1 (no scaling).
    #[serde(default = "unit")]
    pub density_scale: f64,
    /// Friction angle (rad) of every material during settling, when lower than its own: a low value gives a
    /// dense bed, as tamping does. Default: the materials' own.
    #[serde(default)]
    pub friction_angle: Option<f64>,
    /// After settling, stones whose centroid lies higher than this (m, world z of the deposition) are removed
    /// to level the bed's top; the rest then relaxes. Default: none removed.
    #[serde(default)]
    pub keep_below: Option<f64>,
    /// Longest relaxation with the real masses and friction after the settling (s). Default 0.02.
    #[serde(default = "default_relax")]
    pub relax_duration: f64,
    /// Cache the settled bed and reuse it when nothing that determines it changed. Default true.
    #[serde(default = "yes")]
    pub cache: bool,
    /// Cache folder. Default `$COSIM_CACHE_DIR`, else `$XDG_CACHE_HOME/cosim`, else `~/.cache/cosim`.
    #[serde(default)]
    pub cache_dir: Option<PathBuf>,
    /// When set, the whole bed (stones, walls, container) is moved vertically so that its highest point under
    /// the FEM interface's horizontal footprint is this far (m) below the interface's lowest node.
    #[serde(default)]
    pub gap: Option<f64>,
}

fn default_duration() -> f64 {
    0.5
}
fn default_speed() -> f64 {
    0.01
}
fn default_damping() -> f64 {
    0.4
}
fn yes() -> bool {
    true
}
fn unit() -> f64 {
    1.0
}
fn default_relax() -> f64 {
    0.02
}

impl DepositionConfig {
    /// Checks the values; messages name the key.
    pub fn validate(&self) -> Result<()> {
        let bad = |k: &str, v: f64, what: &str| {
            Err(DemError::Config(format!(
                "[dem.deposition] {k} = {v} must be {what}"
            )))
        };
        if !(self.duration > 0.0 && self.duration.is_finite()) {
            return bad("duration", self.duration, "> 0");
        }
        if !(self.rest_speed >= 0.0) {
            return bad("rest_speed", self.rest_speed, ">= 0");
        }
        if !(0.0..1.0).contains(&self.damping) {
            return bad("damping", self.damping, "in [0, 1)");
        }
        if let Some(dt) = self.dt
            && !(dt > 0.0)
        {
            return bad("dt", dt, "> 0");
        }
        if !(self.density_scale >= 1.0 && self.density_scale.is_finite()) {
            return bad("density_scale", self.density_scale, ">= 1");
        }
        if !(self.relax_duration >= 0.0 && self.relax_duration.is_finite()) {
            return bad("relax_duration", self.relax_duration, ">= 0");
        }
        if let Some(f) = self.friction_angle
            && !(0.0..std::f64::consts::FRAC_PI_2).contains(&f)
        {
            return bad("friction_angle", f, "in [0, pi/2)");
        }
        if let Some(z) = self.keep_below
            && !z.is_finite()
        {
            return bad("keep_below", z, "a finite height");
        }
        if let Some(g) = self.gap
            && !(g >= 0.0 && g.is_finite())
        {
            return bad("gap", g, ">= 0");
        }
        Ok(())
    }

    /// The cache folder this configuration uses.
    pub fn cache_folder(&self) -> Option<PathBuf> {
        if let Some(d) = &self.cache_dir {
            return Some(d.clone());
        }
        let env = |k: &str| {
            std::env::var_os(k)
                .filter(|v| !v.is_empty())
                .map(PathBuf::from)
        };
        env("COSIM_CACHE_DIR")
            .or_else(|| env("XDG_CACHE_HOME").map(|d| d.join("cosim")))
            .or_else(|| env("HOME").map(|d| d.join(".cache").join("cosim")))
    }
}

/// What a settling run did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settled {
    pub steps: u64,
    /// Simulated settling time (s).
    pub time: f64,
    /// Largest stone speed at the end (m/s).
    pub max_speed: f64,
    /// Whether the bed came from the cache.
    pub cached: bool,
}

/// Settles `scene` under gravity with the deposition damping (and density scaling, then relaxation with the
/// real masses) until every stone is slower than `rest_speed` (checked from a tenth of each phase's duration
/// on) or the phase's duration is over; then resets the clock to t = 0 (the settled bed is the coupled run's
/// initial state) and restores the scene's own damping.
pub fn settle(scene: &mut Scene, cfg: &DepositionConfig) -> Result<Settled> {
    let conditions = Conditions::set(scene, cfg);
    scale_masses(scene, 0, cfg.density_scale);
    let mut steps = deposit_phase(scene, cfg, "depositing the ballast bed")?;
    steps += unscale(scene, cfg)?;
    conditions.restore(scene);
    if let Some(z) = cfg.keep_below {
        level(scene, z);
    }
    let changed =
        cfg.density_scale != 1.0 || cfg.friction_angle.is_some() || cfg.keep_below.is_some();
    if changed && cfg.relax_duration > 0.0 {
        steps += relax(scene, cfg, "relaxing the ballast bed")?;
    }
    let time = scene.time;
    scene.time = 0.0;
    scene.step_count = 0;
    Ok(Settled {
        steps,
        time,
        max_speed: max_speed(scene),
        cached: false,
    })
}

/// The deposition's damping and (when it has one) its friction angle, set on a scene for as long as it
/// settles; [`Conditions::restore`] gives the scene back its own.
pub struct Conditions {
    damping: f64,
    materials: Option<Vec<crate::contact::material::Material>>,
}

impl Conditions {
    /// Sets `cfg`'s damping and caps every material's friction angle at `cfg.friction_angle`.
    pub fn set(scene: &mut Scene, cfg: &DepositionConfig) -> Conditions {
        let damping = scene.damping;
        scene.damping = cfg.damping;
        let materials = cfg.friction_angle.map(|phi| {
            let own = scene.materials.clone();
            let mut m = own.clone();
            m.iter_mut()
                .for_each(|m| m.friction_angle = m.friction_angle.min(phi));
            // Same count and order as the scene's own: cannot fail.
            let _ = scene.set_materials(m);
            own
        });
        Conditions { damping, materials }
    }

    /// Gives `scene` back the damping and materials it had before [`Conditions::set`].
    pub fn restore(self, scene: &mut Scene) {
        scene.damping = self.damping;
        if let Some(m) = self.materials {
            let _ = scene.set_materials(m);
        }
    }
}

/// One deposition phase: steps `scene` for at most `cfg.duration` (s) at `cfg.dt` or the critical step,
/// ending early at rest; returns the steps taken.
pub fn deposit_phase(scene: &mut Scene, cfg: &DepositionConfig, what: &str) -> Result<u64> {
    run_phase(scene, cfg, cfg.dt, cfg.duration, what)
}

/// Removes the stones whose centroid lies higher than z (m, world): a level top.
pub fn level(scene: &mut Scene, z: f64) {
    let before = scene.bodies.len();
    scene.retain_bodies(|b| b.pos.z <= z);
    tracing::info!(
        removed = before - scene.bodies.len(),
        kept = scene.bodies.len(),
        above = z,
        "ballast bed levelled"
    );
}

/// Lets `scene` relax for at most `cfg.relax_duration` (s) at its own masses, friction and the deposition's
/// damping, ending early at rest; returns the steps taken.
pub fn relax(scene: &mut Scene, cfg: &DepositionConfig, what: &str) -> Result<u64> {
    let own_damping = scene.damping;
    scene.damping = cfg.damping;
    let steps = run_phase(scene, cfg, None, cfg.relax_duration, what);
    scene.damping = own_damping;
    steps
}

/// Steps of each stage of [`unscale`]: a stone's contact oscillation lasts some 10–20 critical steps, so
/// that Cundall damping takes out most of a stage's released energy within it.
const UNSCALE_STEPS: f64 = 200.0;

/// Brings the masses of a bed settled at `cfg.density_scale` back to the real ones in halvings; returns the
/// steps taken. Its contacts were pressed `density_scale` times harder, and the energy they store is released
/// as the weight falls: released at once it throws the stones (1.6 m/s at a scale of 50). Each halving is a
/// ramp of the masses over [`UNSCALE_STEPS`] steps, so that the bed unloads gradually rather than as a
/// step load, then as many damped steps at the lighter masses, ending early at rest; the step is the
/// critical one of the lighter bed.
pub fn unscale(scene: &mut Scene, cfg: &DepositionConfig) -> Result<u64> {
    let mut s = cfg.density_scale;
    let mut steps = 0;
    while s > 1.0 {
        let next = (s / 2.0).max(1.0);
        // Every stone's mass and inertia scale alike, so the critical step scales as their square root.
        let dt = scene.critical_dt() * (next / s).sqrt();
        if dt.is_finite() {
            let ramp = UNSCALE_STEPS as u64;
            let per_step = (next / s).powf(1.0 / ramp as f64);
            for _ in 0..ramp {
                scale_masses(scene, 0, per_step);
                scene.step(dt);
            }
            steps += ramp;
            // The ramp's product is next / s up to round-off; the masses are set exactly.
            let rest = next / (s * per_step.powi(ramp as i32));
            scale_masses(scene, 0, rest);
            steps += run_phase(scene, cfg, None, UNSCALE_STEPS * dt, "restoring the masses")?;
        } else {
            scale_masses(scene, 0, next / s);
        }
        s = next;
    }
    Ok(steps)
}

/// Multiplies the mass and inertia of every free stone from index `first` on by `s`, keeping its velocities
/// (and so scaling its angular momentum); from the first stone on (`first` = 0), the resting FEM surface's
/// mass too.
pub fn scale_masses(scene: &mut Scene, first: usize, s: f64) {
    if s == 1.0 {
        return;
    }
    if first == 0
        && let Some(r) = scene.resting.as_mut()
    {
        r.scale_mass(s);
    }
    for b in scene.bodies.iter_mut().skip(first) {
        b.mass *= s;
        b.inertia *= s;
        b.angmom *= s;
    }
}

/// Steps `scene` for at most `duration` (s), ending early at rest (every stone slower than `cfg.rest_speed`);
/// returns the steps taken. The step is `requested` or the scene's critical step, by the shared time-step
/// rules ([`cosim_timestep`]): a requested step above the critical one is refused.
fn run_phase(
    scene: &mut Scene,
    cfg: &DepositionConfig,
    requested: Option<f64>,
    duration: f64,
    what: &str,
) -> Result<u64> {
    let dt = match cosim_timestep::choose_dt(requested, scene.critical_dt(), 1.0) {
        Ok(dt) => dt,
        // No free stone: nothing moves, nothing to settle.
        Err(cosim_timestep::DtError::Unlimited) => return Ok(0),
        Err(e) => return Err(DemError::Config(format!("[dem.deposition] {e}"))),
    };
    let steps_max = cosim_timestep::steps_in(duration, dt);
    let report_every = (steps_max / 20).max(1);
    // Stones faster than the rest speed: one stone rolling off a slope, or a bed still flowing.
    let moving = |scene: &Scene| {
        let v2 = cfg.rest_speed * cfg.rest_speed;
        scene
            .bodies
            .iter()
            .filter(|b| b.vel.norm_squared() >= v2)
            .count()
    };
    let mut steps = 0;
    while steps < steps_max {
        scene.step(dt);
        steps += 1;
        // Checking the speeds costs one pass over the bodies; every 100 steps is plenty. Stones rained in
        // touching start at rest: only a bed that has had time to settle counts.
        if (steps % 100 == 0 && steps as f64 * dt >= 0.1 * duration) && moving(scene) == 0 {
            tracing::info!(time = steps as f64 * dt, "{what}: at rest");
            break;
        }
        if steps % report_every == 0 {
            let kinetic: f64 = scene.bodies.iter().map(|b| b.kinetic_energy()).sum();
            let fastest = scene
                .bodies
                .iter()
                .max_by(|a, b| a.vel.norm_squared().total_cmp(&b.vel.norm_squared()));
            // Where the fastest stone is tells a bed still flowing (many) from one stone rolling off a slope.
            let (max_speed, at) = fastest.map_or((0.0, [0.0; 3]), |b| {
                (b.vel.norm(), [b.pos.x, b.pos.y, b.pos.z])
            });
            tracing::info!(
                time = steps as f64 * dt,
                of = duration,
                max_speed,
                fastest_at = ?at,
                moving = moving(scene),
                kinetic,
                "{what}"
            );
        }
    }
    Ok(steps)
}

/// The settled bed for `scene` (freshly built from `key_text`'s configuration): from the cache when a bed with
/// the same key exists, else settled now and cached. `key_text` must determine the bed completely (the
/// configuration's canonical text and the content of every file it reads).
pub fn settled_bed(scene: &mut Scene, cfg: &DepositionConfig, key_text: &str) -> Result<Settled> {
    cached_bed(scene, cfg, key_text, |scene| settle(scene, cfg))
}

/// The bed `deposit` makes of `scene`, from the cache when a bed with the same key exists, else deposited now
/// and cached (in `cfg`'s cache folder, unless `cfg.cache` is off). `key_text` must determine the bed
/// completely.
pub fn cached_bed(
    scene: &mut Scene,
    cfg: &DepositionConfig,
    key_text: &str,
    deposit: impl FnOnce(&mut Scene) -> Result<Settled>,
) -> Result<Settled> {
    let key = cosim_util::hash::fnv1a(format!("bed v{BED_VERSION}\n{key_text}").as_bytes());
    let file = cfg
        .cache
        .then(|| cfg.cache_folder())
        .flatten()
        .map(|d| d.join(format!("ballast-bed-{key:016x}.bin")));
    if let Some(path) = &file
        && let Ok(bytes) = std::fs::read(path)
    {
        let own_damping = scene.damping;
        match scene.restore_state(&bytes) {
            Ok(()) => {
                scene.damping = own_damping;
                tracing::info!(path = %path.display(), stones = scene.bodies.len(), "ballast bed from the cache");
                return Ok(Settled {
                    steps: 0,
                    time: 0.0,
                    max_speed: max_speed(scene),
                    cached: true,
                });
            }
            Err(e) => {
                tracing::warn!(path = %path.display(), error = %e, "unreadable cached bed; depositing anew")
            }
        }
    }
    let s = deposit(scene)?;
    tracing::info!(
        steps = s.steps,
        time = s.time,
        max_speed = s.max_speed,
        "ballast bed deposited"
    );
    if let Some(path) = &file {
        let written = path
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|()| cosim_io::write_atomic(path, &scene.save_state()));
        // A cache that cannot be written costs only the next run's deposition: warn, do not fail.
        match written {
            Ok(()) => tracing::info!(path = %path.display(), "ballast bed cached"),
            Err(e) => {
                tracing::warn!(path = %path.display(), error = %e, "cannot cache the ballast bed")
            }
        }
    }
    Ok(s)
}

/// The fastest stone's speed (m/s).
pub fn max_speed(scene: &Scene) -> f64 {
    scene
        .bodies
        .iter()
        .map(|b| b.vel.norm())
        .fold(0.0, f64::max)
}

/// Moves the bed (stones, walls, container) vertically so that its highest vertex whose horizontal position lies
/// in the horizontal bounding box of `nodes` (m, world) is `gap` (m) below the lowest node. Returns the shift (m).
pub fn place_under(scene: &mut Scene, nodes: &[[f64; 3]], gap: f64) -> Result<f64> {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in nodes {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    if nodes.is_empty() {
        return Err(DemError::Config(
            "[dem.deposition] gap: the FEM interface has no nodes to place the bed under".into(),
        ));
    }
    let mut top = f64::NEG_INFINITY;
    for b in &scene.bodies {
        let r = b.rot();
        for v in &scene.shapes[b.shape as usize].vertices {
            let w = r * v + b.pos;
            if w.x >= lo[0] && w.x <= hi[0] && w.y >= lo[1] && w.y <= hi[1] {
                top = top.max(w.z);
            }
        }
    }
    if !top.is_finite() {
        return Err(DemError::Config(format!(
            "[dem.deposition] gap: no stone lies under the FEM interface (x {:.3}..{:.3} m, y {:.3}..{:.3} m)",
            lo[0], hi[0], lo[1], hi[1]
        )));
    }
    let dz = lo[2] - gap - top;
    scene.translate(nalgebra::Vector3::new(0.0, 0.0, dz));
    scene.rebuild_pairs();
    Ok(dz)
}

/// Canonical text of a file's content for a cache key (its path and bytes), or an error naming it.
pub fn key_of_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|source| DemError::Io {
        path: path.into(),
        source,
    })?;
    Ok(format!(
        "file {} {:016x}",
        path.display(),
        cosim_util::hash::fnv1a(&bytes)
    ))
}
