//! The ballast bay around a sleeper: the track bed of the half sleeper between its vertical centre plane
//! (y = 0) and the crib's mid-plane (y = `crib`), both frictionless symmetry walls, on a rough formation,
//! with ballast `depth` under the sleeper's base, crib ballast between the sleepers up to the sleeper's top
//! and a shoulder of width `shoulder_width` beyond each end, sloping down to the formation at
//! `shoulder_slope` (horizontal per vertical).
//!
//! Deposition, with the sleeper (the FEM interface) in place, as track is built:
//! 1. the lower bed: stones rained into the bay up to `overfill` × `depth`, settled at the deposition's
//!    masses and friction, levelled at the depth, and moved vertically so that its top under the sleeper is
//!    the deposition's `gap` below the base;
//! 2. the crib and shoulder, in lifts: stones rained onto the bed around the sleeper's surface (held fixed)
//!    up to `overfill` × the sleeper's height and settled against it at the deposition's masses and
//!    friction, lift after lift until the surface reaches the sleeper's top, within a quarter of the smallest
//!    stone size (a loose rained heap settles to about two thirds of its height; each lift settles for half
//!    the deposition's duration, the last for all of it); then the sleeper is let rest on the bay with its
//!    weight ([`RestingSurface`]), the masses are restored and the bay is levelled at the sleeper's top;
//! 3. the temporary walls that held the shoulder slopes while the stones settled at the deposition's low
//!    friction are taken away, and the bay relaxes at the real masses and friction: the slopes stand free.
//!    The whole bay is then shifted by the sleeper's rise, so that the sleeper is where the FEM has it and
//!    the bay carries it with its weight.
//!
//! Frame: x along the sleeper, y across it (the modelled half is y ≥ 0), z up; lengths in m.

use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use serde::Deserialize;

use crate::ballast::generator::{StoneSpec, random_stones};
use crate::ballast::packing::{Accept, Heap};
use crate::deposition::{
    Conditions, DepositionConfig, Settled, deposit_phase, level, place_under, relax, scale_masses,
    unscale,
};
use crate::dynamics::resting::RestingSurface;
use crate::error::{DemError, Result};
use crate::geom::Polyhedron;
use crate::scene::{Container, Scene};
use crate::wall::Wall;

/// `[dem.bay]`: the bay's shape (see the module doc).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BayConfig {
    /// Ballast depth under the sleeper's base, down to the formation (m). Default 0.3.
    #[serde(default = "default_depth")]
    pub depth: f64,
    /// y of the crib's mid-plane (m): half the sleeper spacing. Default 0.3.
    #[serde(default = "default_crib")]
    pub crib: f64,
    /// Width of the shoulder beyond each end of the sleeper, at the sleeper's top (m). Default 0.4.
    #[serde(default = "default_shoulder")]
    pub shoulder_width: f64,
    /// Horizontal run of the shoulder's slope per unit of height. Default 1.5 (a 1 : 1.5 slope).
    #[serde(default = "default_slope")]
    pub shoulder_slope: f64,
    /// Material of the symmetry walls y = 0 and y = crib and of the slopes' temporary walls (a frictionless
    /// one).
    pub wall_material: String,
    /// Material of the formation. Default: the ballast's.
    #[serde(default)]
    pub formation_material: Option<String>,
    /// Height of each rained layer relative to the layer it makes: the loose heap (solid fraction ≈ 0.4)
    /// compacts as it settles (to ≈ 0.6), and the layer is levelled from above. Default 1.8.
    #[serde(default = "default_overfill")]
    pub overfill: f64,
    /// The plane x = 0 is a symmetry plane too (a frictionless wall; the bay and the FEM mesh are the
    /// quarter x ≥ 0): for loads symmetric about the track's centre line, such as equal rail-seat loads,
    /// not for the lateral push. Default false.
    #[serde(default)]
    pub x_symmetry: bool,
}

fn default_depth() -> f64 {
    0.3
}
fn default_crib() -> f64 {
    0.3
}
fn default_shoulder() -> f64 {
    0.4
}
fn default_slope() -> f64 {
    1.5
}
fn default_overfill() -> f64 {
    1.8
}

/// Consecutive stones that find no accepted resting place before a layer counts as full.
const FULL_AFTER: usize = 30;
/// Drops per stone, the lowest accepted kept: more than the box rain's [`TRIES`](crate::ballast::packing::TRIES), for a denser heap that
/// has less to settle (the bay's deposition is most of its cost).
const BAY_TRIES: usize = 16;
/// Rounds of [`BAY_TRIES`] drops per stone before it counts as not placed.
const ROUNDS: usize = 2;
/// Gap kept between a rained stone and the walls and bodies it rests on (m), as the box rain does.
const CLEARANCE: f64 = 1e-4;
/// Upper bound on the stones of one layer, against a configuration that would never fill.
const MAX_STONES: usize = 200_000;

impl BayConfig {
    /// Material indices in `scene` of the symmetry walls and of the formation (`ballast` when not
    /// given); fails naming the key when a name is unknown.
    pub fn materials(&self, scene: &Scene, ballast: u32) -> Result<(u32, u32)> {
        let wall = scene.material_index(&self.wall_material).ok_or_else(|| {
            DemError::Config(format!(
                "[dem.bay] wall_material: unknown material '{}'",
                self.wall_material
            ))
        })?;
        let floor = match &self.formation_material {
            None => ballast,
            Some(n) => scene.material_index(n).ok_or_else(|| {
                DemError::Config(format!(
                    "[dem.bay] formation_material: unknown material '{n}'"
                ))
            })?,
        };
        Ok((wall, floor))
    }

    /// Checks the values; messages name the key.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("depth", self.depth),
            ("crib", self.crib),
            ("shoulder_slope", self.shoulder_slope),
        ];
        for (k, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(DemError::Config(format!("[dem.bay] {k} = {v} must be > 0")));
            }
        }
        if !(self.shoulder_width >= 0.0 && self.shoulder_width.is_finite()) {
            return Err(DemError::Config(format!(
                "[dem.bay] shoulder_width = {} must be >= 0",
                self.shoulder_width
            )));
        }
        if !(self.overfill >= 1.0 && self.overfill <= 5.0) {
            return Err(DemError::Config(format!(
                "[dem.bay] overfill = {} must be in [1, 5]",
                self.overfill
            )));
        }
        Ok(())
    }
}

/// The sleeper as the bay sees it: the FEM interface (nodes in m, world frame; triangles with outward
/// normals), its bounding box and the triangles that face up, for the test of what lies over it.
pub struct SleeperSurface {
    pub lo: Vector3<f64>,
    pub hi: Vector3<f64>,
    /// The triangles' corners projected on the horizontal plane, those with a non-zero projected area.
    shadows: Vec<[[f64; 2]; 3]>,
}

impl SleeperSurface {
    /// The surface of `nodes` and `triangles`; fails when it is empty.
    pub fn new(nodes: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<SleeperSurface> {
        if nodes.is_empty() || triangles.is_empty() {
            return Err(DemError::Config(
                "[dem.bay] the FEM interface is empty: the bay is built around the sleeper's surface".into(),
            ));
        }
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in nodes {
            let p = Vector3::from(*p);
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        let mut shadows = Vec::new();
        for t in triangles {
            let c = t.map(|i| nodes.get(i as usize).map(|p| [p[0], p[1]]));
            let [Some(a), Some(b), Some(c)] = c else {
                return Err(DemError::Size(format!(
                    "a FEM interface triangle refers to a node beyond {}",
                    nodes.len()
                )));
            };
            let area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            if area2.abs() > 1e-12 {
                shadows.push([a, b, c]);
            }
        }
        Ok(SleeperSurface { lo, hi, shadows })
    }

    /// Whether the sleeper lies over or under the horizontal point (x, y) (m): inside the projection of one
    /// of its triangles.
    pub fn covers(&self, x: f64, y: f64) -> bool {
        if x < self.lo.x || x > self.hi.x || y < self.lo.y || y > self.hi.y {
            return false;
        }
        self.shadows.iter().any(|[a, b, c]| {
            let side = |p: &[f64; 2], q: &[f64; 2]| {
                (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0])
            };
            let (s0, s1, s2) = (side(a, b), side(b, c), side(c, a));
            (s0 >= 0.0 && s1 >= 0.0 && s2 >= 0.0) || (s0 <= 0.0 && s1 <= 0.0 && s2 <= 0.0)
        })
    }
}

/// What the deposition of a bay made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BayBed {
    /// Stones of the lower bed and of the crib and shoulder, after levelling.
    pub lower: usize,
    pub upper: usize,
    /// Height of the formation (m, world z).
    pub formation: f64,
    pub settled: Settled,
}

/// The bay's walls: the formation, the symmetry planes (y = 0, y = crib, and x = 0 with `x_symmetry`), and
/// the slopes' temporary walls, last so that taking them away leaves the others' indices; with the number of
/// slope walls.
fn bay_walls(
    bay: &BayConfig,
    s: &SleeperSurface,
    formation: f64,
    wall: u32,
    floor: u32,
) -> (Vec<Wall>, usize) {
    let crest = s.hi.z;
    let slope = bay.shoulder_slope;
    let mut walls = vec![
        Wall::new(Vector3::new(0.0, 0.0, formation), Vector3::z(), floor),
        Wall::new(Vector3::zeros(), Vector3::y(), wall),
        Wall::new(Vector3::new(0.0, bay.crib, 0.0), -Vector3::y(), wall),
    ];
    if bay.x_symmetry {
        walls.push(Wall::new(Vector3::zeros(), Vector3::x(), wall));
    }
    let first_slope = walls.len();
    // Inside the right slope: (x − x_c) + slope·(z − crest) < 0, x_c the crest's abscissa; the left one
    // mirrors it.
    if !bay.x_symmetry {
        walls.push(Wall::new(
            Vector3::new(s.lo.x - bay.shoulder_width, 0.0, crest),
            Vector3::new(1.0, 0.0, -slope),
            wall,
        ));
    }
    walls.push(Wall::new(
        Vector3::new(s.hi.x + bay.shoulder_width, 0.0, crest),
        Vector3::new(-1.0, 0.0, -slope),
        wall,
    ));
    let n = walls.len() - first_slope;
    (walls, n)
}

/// Lifts of crib and shoulder ballast rained and settled at most: each lift's rain fills the free space up
/// to `overfill` × the sleeper's height, and five filled the quick bay (a lift holds about two thirds of
/// the one before, so the count grows slowly with the bay).
const MAX_LIFTS: usize = 8;

/// Median height (m, world z) of the ballast's surface over the crib beside the sleeper and the shoulders'
/// level tops beyond its ends: the horizontal extent is cut into square columns of side 2·`r` (m, about a
/// stone across), each column's surface is the highest vertex of the stones whose centroid lies in it (an
/// empty column is below any surface). Columns the sleeper covers do not count.
fn upper_surface(scene: &Scene, sleeper: &SleeperSurface, bay: &BayConfig, r: f64) -> f64 {
    let side = (2.0 * r).max(1e-3);
    let x_lo = if bay.x_symmetry {
        0.0
    } else {
        sleeper.lo.x - bay.shoulder_width
    };
    let x_hi = sleeper.hi.x + bay.shoulder_width;
    let (nx, ny) = (
        ((x_hi - x_lo) / side).ceil().max(1.0) as usize,
        (bay.crib / side).ceil().max(1.0) as usize,
    );
    let mut tops = vec![f64::NEG_INFINITY; nx * ny];
    for b in &scene.bodies {
        let (i, j) = (((b.pos.x - x_lo) / side).floor(), (b.pos.y / side).floor());
        if i < 0.0 || j < 0.0 || i >= nx as f64 || j >= ny as f64 {
            continue;
        }
        let rot = b.rot();
        let top = scene.shapes[b.shape as usize]
            .vertices
            .iter()
            .map(|v| (rot * v).z + b.pos.z)
            .fold(f64::NEG_INFINITY, f64::max);
        let cell = &mut tops[j as usize * nx + i as usize];
        *cell = cell.max(top);
    }
    // Columns whose centre the sleeper covers hold no ballast above it.
    let mut open: Vec<f64> = (0..nx * ny)
        .filter(|&c| {
            let (i, j) = (c % nx, c / nx);
            let (x, y) = (x_lo + (i as f64 + 0.5) * side, (j as f64 + 0.5) * side);
            !sleeper.covers(x, y)
        })
        .map(|c| tops[c])
        .collect();
    if open.is_empty() {
        return f64::INFINITY;
    }
    open.sort_by(f64::total_cmp);
    open[open.len() / 2]
}

/// Whether every vertex of `shape` at `pos` turned by `rot` is at least `clearance` (m) inside every wall.
fn inside_walls(
    walls: &[Wall],
    shape: &Polyhedron,
    rot: &Matrix3<f64>,
    pos: &Vector3<f64>,
) -> bool {
    shape.vertices.iter().all(|v| {
        let w = rot * v + pos;
        walls
            .iter()
            .all(|wall| wall.normal.dot(&(w - wall.point)) >= CLEARANCE)
    })
}

/// Rains stones drawn from `spec` into `heap` until [`FULL_AFTER`] stones in a row find no resting place
/// that `accept` takes; returns the stones with their placements.
fn fill<R: rand::Rng>(
    heap: &mut Heap,
    rng: &mut R,
    spec: &StoneSpec,
    accept: &Accept,
    what: &str,
) -> Result<Vec<(Polyhedron, crate::geom::Placement)>> {
    let mut out = Vec::new();
    let mut misses = 0;
    while misses < FULL_AFTER {
        if out.len() >= MAX_STONES {
            return Err(DemError::Config(format!(
                "[dem.bay] the {what} takes more than {MAX_STONES} stones: is the bay far larger than meant?"
            )));
        }
        let Some(shape) = random_stones(rng, spec, 1)?.pop() else {
            break;
        };
        let mut placed = None;
        for _ in 0..ROUNDS {
            placed = heap.drop_stone(rng, out.len(), &shape, BAY_TRIES, accept)?;
            if placed.is_some() {
                break;
            }
        }
        match placed {
            Some(p) => {
                out.push((shape, p));
                misses = 0;
            }
            None => misses += 1,
        }
    }
    tracing::info!(stones = out.len(), "{what} rained");
    Ok(out)
}

/// What a bay is made of: its shape, the settling, the stones (drawn from `spec` with `seed`, of material
/// index `material`).
pub struct Bay<'a> {
    pub config: &'a BayConfig,
    pub deposition: &'a DepositionConfig,
    pub spec: &'a StoneSpec,
    pub seed: u64,
    pub material: u32,
}

impl Bay<'_> {
    /// Deposits the bay around the sleeper into `scene` (which holds the materials and no stones yet): walls,
    /// container, the lower bed, the crib and shoulder, settled by the deposition (its `gap` between the lower
    /// bed and the sleeper's base; its `keep_below` is not used: the bay levels each layer itself). `nodes` and
    /// `triangles` are the FEM interface (m, world frame); they become the scene's FEM surface. `margin` gives
    /// the broad-phase margin for the stones once they exist.
    pub fn deposit(
        &self,
        scene: &mut Scene,
        nodes: &[[f64; 3]],
        triangles: &[[u32; 3]],
        margin: &dyn Fn(&Scene) -> Result<f64>,
    ) -> Result<BayBed> {
        let (bay, dep, spec, material) = (self.config, self.deposition, self.spec, self.material);
        bay.validate()?;
        // Each layer is levelled here and relaxed once, after the walls it needed are gone.
        let settling = DepositionConfig {
            keep_below: None,
            relax_duration: 0.0,
            ..dep.clone()
        };
        let sleeper = SleeperSurface::new(nodes, triangles)?;
        if sleeper.lo.y < -1e-9 || sleeper.hi.y >= bay.crib {
            return Err(DemError::Config(format!(
                "[dem.bay] the sleeper's surface spans y = {:.3}..{:.3} m: the bay models y in [0, crib = {} m)",
                sleeper.lo.y, sleeper.hi.y, bay.crib
            )));
        }
        if bay.x_symmetry && sleeper.lo.x < -1e-9 {
            return Err(DemError::Config(format!(
                "[dem.bay] x_symmetry: the sleeper's surface reaches x = {:.3} m: the quarter model needs the FEM mesh's part x >= 0",
                sleeper.lo.x
            )));
        }
        let (wall, floor) = bay.materials(scene, material)?;
        let gap = dep.gap.unwrap_or(0.0);
        let base = sleeper.lo.z;
        let height = sleeper.hi.z - base;
        let formation = base - gap - bay.depth;
        let (walls, n_slopes) = bay_walls(bay, &sleeper, formation, wall, floor);
        for w in walls {
            scene.add_wall(w);
        }
        let slopes = scene.walls.len() - n_slopes..scene.walls.len();
        // The bay's horizontal extent at the formation (the slopes' toes).
        let run = bay.shoulder_slope * (sleeper.hi.z - formation);
        let x_hi = sleeper.hi.x + bay.shoulder_width + run;
        let x_lo = if bay.x_symmetry {
            0.0
        } else {
            sleeper.lo.x - bay.shoulder_width - run
        };
        // The formation goes on beyond the slopes' toes, and a stone that rolls off a slope's foot is still in
        // the model: sliding, it stops within the slope's height H over its friction with the formation,
        // H / tan φ (its potential energy m·g·H against friction m·g·tan φ per metre). The "outside"
        // monitor counts the stones beyond that apron (or through a symmetry wall or the formation).
        let phi = scene.materials[floor as usize]
            .friction_angle
            .min(scene.materials[material as usize].friction_angle);
        let apron = if phi.tan() > 1e-3 {
            (sleeper.hi.z - formation) / phi.tan()
        } else {
            f64::INFINITY
        };
        let x_out = if bay.x_symmetry { x_lo } else { x_lo - apron };
        scene.container = Some(Container {
            lo: Vector3::new(x_out, 0.0, formation),
            hi: Vector3::new(x_hi + apron, bay.crib, sleeper.hi.z + bay.overfill * height),
            open_top: true,
        });
        let r_max = spec.grading.points.last().map_or(0.1, |p| p.0);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(self.seed);

        // 1. The lower bed.
        let box_lo = Vector3::new(x_lo, 0.0, formation);
        let box_hi = Vector3::new(x_hi, bay.crib, sleeper.hi.z + 1.0);
        let mut heap = Heap::new(box_lo, box_hi, r_max, CLEARANCE);
        let lower_top = formation + bay.overfill * bay.depth;
        let slope_walls = scene.walls[slopes.clone()].to_vec();
        let stones = fill(
            &mut heap,
            &mut rng,
            spec,
            &|shape, rot, pos| pos.z <= lower_top && inside_walls(&slope_walls, shape, rot, pos),
            "lower bed",
        )?;
        for (shape, p) in stones {
            scene.add_body(shape, p, material);
        }
        scene.margin = margin(scene)?;
        // The whole bay settles at the deposition's masses and friction, the lifts on the lower bed as it is
        // (restoring its masses and relaxing it before the first lift, which scales them again, took 3.2 of
        // the B70 quarter bay's 27 minutes), and its masses are restored once at the end.
        let conditions = Conditions::set(scene, &settling);
        scale_masses(scene, 0, settling.density_scale);
        let mut steps = deposit_phase(scene, &settling, "depositing the lower bed")?;
        // Level where the stones' tops reach about the nominal depth: a stone lying flat reaches about half its
        // circumscribed radius above its centroid.
        let r_mean =
            scene.shapes.iter().map(|s| s.radius).sum::<f64>() / scene.shapes.len().max(1) as f64;
        level(scene, formation + bay.depth - 0.5 * r_mean);
        let dz = place_under(scene, nodes, gap)?;
        let formation = formation + dz;
        let lower = scene.bodies.len();
        let depth = base - formation;
        tracing::info!(
            stones = lower,
            shift = dz,
            formation,
            depth,
            "lower bed levelled under the sleeper"
        );
        // Raised by more than a stone's half size: the settled heap did not reach the level, and the bed
        // under the sleeper is thinner than asked.
        if dz > 0.5 * r_mean {
            tracing::warn!(
                depth,
                asked = bay.depth,
                "the settled lower bed stayed below its level: raise [dem.bay] overfill for the full depth"
            );
        }

        // 2. The crib and the shoulders, around the sleeper held fixed, in lifts: a rained heap is loose (solid
        // fraction about 0.4) and settles to well below the height it was rained to, so each lift is rained onto
        // the settled one until the surface of the crib and of the shoulders' tops reaches the sleeper's top
        // (one lift left the quick bay's crib filled to 0.08 m of the sleeper's 0.20 m). The lifts settle at
        // the deposition's masses and friction, within the slopes' walls, and the masses are restored once at
        // the end: dense, as tamped and consolidated (settled at the real friction instead, the shoulders
        // stayed loose and slumped to about 1 : 2.5 once their walls were gone).
        scene.set_fem_surface(nodes, triangles)?;
        let upper_top = sleeper.hi.z + (bay.overfill - 1.0) * height;
        let slope_walls = scene.walls[slopes.clone()].to_vec();
        // The sleeper's prisms, obstacles to every lift's rain: built once.
        let mut prisms = Vec::with_capacity(scene.fem.triangles.len());
        for k in 0..scene.fem.triangles.len() {
            let (prism, at) = Polyhedron::from_vertices(&scene.fem.prism_vertices(k))?;
            prisms.push((
                prism,
                at.centroid,
                at.rotation.to_rotation_matrix().into_inner(),
            ));
        }
        // A lift is rained onto the one before after half the settling time, once its stones have landed (the
        // heap's kinetic energy peaks at about a quarter of it): the heap goes on compacting under the next
        // lift, and the last lift settles for the whole time. Settling every lift for the whole time (its
        // fastest stones never fall below the rest speed at the deposition's low friction) made the same
        // number of stones in 2.3x the time on the quick bay.
        let lift = DepositionConfig {
            duration: 0.5 * settling.duration,
            ..settling.clone()
        };
        // Full once the surface is within a quarter of the smallest stone size of the top: the surface is a
        // median of stones' highest vertices, which scatter by a stone's size, and the bay is levelled at the
        // top after the last lift. On the B70 quarter bay a lift sank to 1.6 mm below the top, and the lift
        // that followed took 4.5 of the deposition's 27 minutes.
        let d_min = spec.grading.points.first().map_or(0.0, |p| p.0);
        let full = sleeper.hi.z - 0.25 * d_min;
        let mut lifts = 0;
        // Stones from this index on are at their real masses: the step is the lightest stone's.
        let mut real_from = scene.bodies.len();
        loop {
            let mut heap = Heap::new(box_lo, box_hi, r_max, CLEARANCE);
            for b in &scene.bodies {
                heap.add_fixed(scene.shapes[b.shape as usize].clone(), b.pos, b.rot());
            }
            for (prism, centroid, rot) in &prisms {
                heap.add_fixed(prism.clone(), *centroid, *rot);
            }
            let stones = fill(
                &mut heap,
                &mut rng,
                spec,
                &|shape, rot, pos| {
                    pos.z <= upper_top
                        && !sleeper.covers(pos.x, pos.y)
                        && inside_walls(&slope_walls, shape, rot, pos)
                },
                "crib and shoulder",
            )?;
            let added = stones.len();
            for (shape, p) in stones {
                scene.add_body(shape, p, material);
            }
            scale_masses(scene, real_from, settling.density_scale);
            real_from = scene.bodies.len();
            steps += deposit_phase(scene, &lift, "depositing a crib and shoulder lift")?;
            lifts += 1;
            let mut surface = upper_surface(scene, &sleeper, bay, r_mean);
            if surface >= full {
                // Full, as far as a lift's settle shows: the rest of the settling time, ending at rest, and the
                // surface again (it may sink below the top, and take another lift).
                steps += deposit_phase(scene, &lift, "settling the last lift")?;
                surface = upper_surface(scene, &sleeper, bay, r_mean);
            }
            tracing::info!(
                lift = lifts,
                stones = added,
                surface,
                top = sleeper.hi.z,
                "crib and shoulder lift settled"
            );
            if surface >= full {
                break;
            }
            if lifts == MAX_LIFTS || added == 0 {
                tracing::warn!(
                    lifts,
                    surface,
                    top = sleeper.hi.z,
                    "the crib and shoulders stay below the sleeper's top: raise [dem.bay] overfill"
                );
                break;
            }
        }
        // Restored to their real masses, the layers settled under `density_scale` times their weight spring
        // back, and against the sleeper held fixed they press on it with many times its weight (the B70
        // quarter bay: 10.9 kN upwards on a 0.70 kN quarter sleeper, which threw it up at the coupled run's
        // first window). So from here on the sleeper rests on the bay with its real weight (its enclosed volume
        // at the density of `fem_material`) and its mass scaled with the stones' (for the step), and the bay is
        // shifted at the end to put the sleeper back where the FEM has it. Its weight stays the real one: at
        // the deposition's scale and low friction the lower bed has little bearing capacity, and a sleeper
        // resting on it with 50 times its weight sank 35 mm into the quick bay's.
        let density = scene.materials[scene.fem_material as usize].density;
        scene.resting = RestingSurface::new(&scene.fem, density);
        match scene.resting.as_mut() {
            Some(r) => {
                r.scale_mass(settling.density_scale);
                tracing::info!(
                    mass = r.mass(),
                    density,
                    "the sleeper rests on the bay from here on"
                );
            }
            None => tracing::warn!(
                "the FEM interface does not enclose the sleeper (it lacks faces that are not vertical, its top \
                 say): the sleeper stays fixed, and the bay may press on it with more than its weight"
            ),
        }
        steps += unscale(scene, &settling)?;
        conditions.restore(scene);
        let rise = scene.resting.as_ref().map_or(0.0, |r| r.rise());
        level(scene, sleeper.hi.z + rise);

        // 3. The slopes stand free; the bay relaxes at the real masses and friction.
        scene.remove_walls(slopes);
        steps += relax(scene, dep, "relaxing the bay")?;
        // The stones' force on the sleeper at the end: its weight when it rests (the rest of the force on it
        // is the relaxation's last motion), else what the bay presses on it with.
        let force: Vector3<f64> = scene.fem.nodal_forces.iter().sum();
        let mut formation = formation;
        if let Some(r) = scene.resting.take() {
            let (mass, speed) = (r.mass(), r.velocity());
            let rise = r.release(&mut scene.fem);
            scene.translate(Vector3::new(0.0, 0.0, -rise));
            formation -= rise;
            tracing::info!(
                rise,
                speed,
                weight = mass * scene.gravity.norm(),
                force = ?[force.x, force.y, force.z],
                "the sleeper rested on the bay: the bay shifted by its rise, the sleeper back where it was placed"
            );
        } else {
            tracing::info!(force = ?[force.x, force.y, force.z], "the bay's force on the sleeper held fixed");
        }
        let upper = scene.bodies.len() - lower;
        let settled = Settled {
            steps,
            time: 0.0,
            max_speed: crate::deposition::max_speed(scene),
            cached: false,
        };
        scene.time = 0.0;
        scene.step_count = 0;
        // The surface once the slopes stand free: what the crib and the shoulders' tops were filled to.
        let surface = upper_surface(scene, &sleeper, bay, r_mean);
        tracing::info!(
            lower,
            upper,
            formation,
            surface,
            top = sleeper.hi.z,
            max_speed = settled.max_speed,
            "ballast bay deposited"
        );
        Ok(BayBed {
            lower,
            upper,
            formation,
            settled,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shadow test on a unit square made of two triangles: inside, on an edge, and outside.
    #[test]
    fn covers_is_the_union_of_the_triangles_shadows() {
        let nodes = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.2],
        ];
        let s = SleeperSurface::new(&nodes, &[[0, 1, 2], [0, 2, 3]]).unwrap();
        assert!(s.covers(0.5, 0.2) && s.covers(0.2, 0.7) && s.covers(1.0, 0.5));
        assert!(!s.covers(1.01, 0.5) && !s.covers(0.5, -0.01));
    }

    /// The slopes' walls hold the bay's trapezoid: the crest (sleeper end + shoulder width, sleeper top) and
    /// the toe (crest + slope × height, formation) lie on them, and a point inside the bay is inside both.
    #[test]
    fn slope_walls_pass_through_crest_and_toe() {
        let bay: BayConfig = toml::from_str("wall_material = \"w\"").unwrap();
        let nodes = [[-1.3, 0.0, 0.0], [1.3, 0.15, 0.2], [1.3, 0.0, 0.0]];
        let s = SleeperSurface::new(&nodes, &[[0, 1, 2]]).unwrap();
        let (walls, n_slopes) = bay_walls(&bay, &s, -0.3, 0, 0);
        assert_eq!((walls.len(), n_slopes), (5, 2));
        let right = &walls[4];
        let crest = Vector3::new(1.7, 0.1, 0.2);
        let toe = Vector3::new(1.7 + 1.5 * 0.5, 0.1, -0.3);
        for p in [crest, toe] {
            assert!(right.normal.dot(&(p - right.point)).abs() < 1e-12);
        }
        let left = &walls[3];
        assert!(
            left.normal
                .dot(&(Vector3::new(-1.7 - 0.75, 0.0, -0.3) - left.point))
                .abs()
                < 1e-12
        );
        let inside = Vector3::new(0.0, 0.1, 0.0);
        assert!(
            walls
                .iter()
                .all(|w| w.normal.dot(&(inside - w.point)) > 0.0)
        );
    }
}
