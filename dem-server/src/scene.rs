//! The DEM scene: bodies, walls, FEM particles, persistent pairs, and the time step.

use std::cell::RefCell;

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::broad::{Aabb, sweep_and_prune};
use crate::contact::geometry::Scratch;
use crate::contact::law::twist_stiffness;
use crate::contact::material::{Material, PairMaterial, combine};
use crate::dynamics::integrator::advance;
use crate::dynamics::resting::RestingSurface;
use crate::dynamics::{Body, Motion};
use crate::error::{DemError, Result};
use crate::fem_surface::{DEFAULT_THICKNESS_FACTOR, FemSurface};
use crate::geom::{Placement, Polyhedron};
use crate::interaction::{Other, Pair, World, evaluate, merge_pairs};
use crate::wall::Wall;

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// Axis-aligned container used for the "stones outside" monitor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Container {
    pub lo: Vector3<f64>,
    pub hi: Vector3<f64>,
    pub open_top: bool,
}

/// Safety factor of [`Scene::critical_dt`] on the leap-frog limit ω·dt = 2 of the stiffest contact a
/// stone can make: 0.5 leaves room for four such contacts on one stone at once (the frequency of a
/// stone between c equal springs grows as √c).
pub const DT_SAFETY: f64 = 0.5;

/// The complete state of a DEM simulation (everything a checkpoint needs).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Scene {
    pub shapes: Vec<Polyhedron>,
    pub bodies: Vec<Body>,
    pub materials: Vec<Material>,
    pub walls: Vec<Wall>,
    pub fem: FemSurface,
    /// Thickness of FEM prisms relative to √(2·area).
    pub fem_thickness_factor: f64,
    /// Material group of the FEM particles.
    pub fem_material: u32,
    /// Gravity (m/s²).
    pub gravity: Vector3<f64>,
    /// Cundall local damping λ (0 = none).
    pub damping: f64,
    /// Broad-phase margin (m).
    pub margin: f64,
    pub container: Option<Container>,
    /// Current time (s) and step count.
    pub time: f64,
    pub step_count: u64,
    pub pairs: Vec<Pair>,
    pair_mat: Vec<PairMaterial>,
    build_pos: Vec<Vector3<f64>>,
    build_ori: Vec<UnitQuaternion<f64>>,
    fem_build_pos: Vec<Vector3<f64>>,
    built: bool,
    /// Contact force and torque on each body during the last step (N, N·m).
    pub forces: Vec<Vector3<f64>>,
    pub torques: Vec<Vector3<f64>>,
    /// Number of broad-phase rebuilds so far.
    pub rebuilds: u64,
    /// Each body's rotation matrix at the current step, computed once for all its pairs (not state).
    #[serde(skip)]
    rots: Vec<Matrix3<f64>>,
    /// The pairs of each body, derived from `pairs` (not state).
    #[serde(skip)]
    incidence: Incidence,
    /// The FEM surface resting on the stones while a bay is deposited around it (advanced with them at every
    /// step); `None` when the FEM surface moves only as it is told.
    #[serde(skip)]
    pub resting: Option<RestingSurface>,
}

/// The pairs incident to each body, in pair order (compressed rows): each body's contact force is summed
/// over them in parallel, in exactly the order, and so to exactly the bits, of one pass over all pairs.
#[derive(Clone, Debug, Default)]
struct Incidence {
    /// Body i's pairs are `pairs[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    pairs: Vec<u32>,
    /// (broad-phase rebuilds, pair count, body count) it was built for.
    key: (u64, usize, usize),
}

impl Incidence {
    fn of(pairs: &[Pair], nb: usize, key: (u64, usize, usize)) -> Incidence {
        let other = |p: &Pair| match p.other {
            Other::Body(j) => Some(j as usize),
            _ => None,
        };
        let mut start = vec![0u32; nb + 1];
        for p in pairs {
            start[p.a as usize + 1] += 1;
            if let Some(j) = other(p) {
                start[j + 1] += 1;
            }
        }
        for i in 0..nb {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut list = vec![0u32; start[nb] as usize];
        for (k, p) in pairs.iter().enumerate() {
            for i in std::iter::once(p.a as usize).chain(other(p)) {
                list[fill[i] as usize] = k as u32;
                fill[i] += 1;
            }
        }
        Incidence {
            start,
            pairs: list,
            key,
        }
    }

    /// Contact force (N) and torque about `pos` (N·m, world) on body i from its evaluated pairs.
    fn load(&self, pairs: &[Pair], i: usize, pos: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let (mut f, mut t) = (Vector3::zeros(), Vector3::zeros());
        for &k in &self.pairs[self.start[i] as usize..self.start[i + 1] as usize] {
            let p = &pairs[k as usize];
            let Some(r) = &p.result else { continue };
            let fk = r.fn_ + r.fs;
            let moment = (r.centroid - pos).cross(&fk) + r.torque;
            // Stone a receives the reaction, the other stone the force.
            if p.a as usize == i {
                f -= fk;
                t -= moment;
            } else {
                f += fk;
                t += moment;
            }
        }
        (f, t)
    }
}

impl Scene {
    /// An empty scene with the given materials (at least one).
    pub fn new(
        materials: Vec<Material>,
        gravity: Vector3<f64>,
        damping: f64,
        margin: f64,
    ) -> Result<Scene> {
        if materials.is_empty() {
            return Err(DemError::Config("at least one material is needed".into()));
        }
        for m in &materials {
            m.validate("materials").map_err(DemError::Config)?;
        }
        let mut s = Scene {
            shapes: Vec::new(),
            bodies: Vec::new(),
            materials,
            walls: Vec::new(),
            fem: FemSurface::default(),
            fem_thickness_factor: DEFAULT_THICKNESS_FACTOR,
            fem_material: 0,
            gravity,
            damping,
            margin,
            container: None,
            time: 0.0,
            step_count: 0,
            pairs: Vec::new(),
            pair_mat: Vec::new(),
            build_pos: Vec::new(),
            build_ori: Vec::new(),
            fem_build_pos: Vec::new(),
            built: false,
            forces: Vec::new(),
            torques: Vec::new(),
            rebuilds: 0,
            rots: Vec::new(),
            incidence: Incidence::default(),
            resting: None,
        };
        s.update_pair_materials();
        Ok(s)
    }

    fn update_pair_materials(&mut self) {
        let n = self.materials.len();
        self.pair_mat = (0..n * n)
            .map(|k| combine(&self.materials[k / n], &self.materials[k % n]))
            .collect();
    }

    /// Replaces the material groups (same count and order: bodies keep their group indices).
    pub fn set_materials(&mut self, materials: Vec<Material>) -> Result<()> {
        if materials.len() != self.materials.len() {
            return Err(DemError::Config(format!(
                "{} materials given for {} groups",
                materials.len(),
                self.materials.len()
            )));
        }
        self.materials = materials;
        self.update_pair_materials();
        Ok(())
    }

    /// Keeps only the bodies for which `keep` is true (and their shapes); contacts start anew.
    pub fn retain_bodies(&mut self, keep: impl Fn(&Body) -> bool) {
        let kept: Vec<Body> = self.bodies.iter().filter(|b| keep(b)).cloned().collect();
        let mut shapes = Vec::with_capacity(kept.len());
        let mut map = vec![u32::MAX; self.shapes.len()];
        self.bodies = kept
            .into_iter()
            .map(|mut b| {
                let old = b.shape as usize;
                if map[old] == u32::MAX {
                    map[old] = shapes.len() as u32;
                    shapes.push(self.shapes[old].clone());
                }
                b.shape = map[old];
                b
            })
            .collect();
        self.shapes = shapes;
        self.pairs.clear();
        self.built = false;
    }

    /// Removes the walls with indices in `range` (the later ones move down); contacts with walls start anew.
    pub fn remove_walls(&mut self, range: std::ops::Range<usize>) {
        self.walls.drain(range);
        self.pairs.retain(|p| !matches!(p.other, Other::Wall(_)));
        self.built = false;
    }

    /// Index of the material called `name`.
    pub fn material_index(&self, name: &str) -> Option<u32> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .map(|i| i as u32)
    }

    /// Adds a stone with the given shape (principal frame), placement and material; returns its index.
    pub fn add_body(&mut self, shape: Polyhedron, place: Placement, material: u32) -> u32 {
        let rho = self.materials[material as usize].density;
        let mut b = Body::new(
            self.shapes.len() as u32,
            material,
            rho,
            shape.volume,
            shape.inertia,
        );
        b.pos = place.centroid;
        b.ori = place.rotation;
        self.shapes.push(shape);
        self.bodies.push(b);
        self.built = false;
        (self.bodies.len() - 1) as u32
    }

    /// Adds a wall.
    pub fn add_wall(&mut self, w: Wall) {
        self.walls.push(w);
        self.built = false;
    }

    /// Creates the FEM particles from the interface (see [`FemSurface`]).
    pub fn set_fem_surface(
        &mut self,
        reference_positions: &[[f64; 3]],
        triangles: &[[u32; 3]],
    ) -> Result<()> {
        self.fem = FemSurface::new(
            reference_positions,
            triangles,
            self.fem_thickness_factor,
            self.fem_material,
        )?;
        self.pairs.retain(|p| !matches!(p.other, Other::Tri(_)));
        self.built = false;
        Ok(())
    }

    /// Moves and reshapes the FEM particles: `[position (m), velocity (m/s)]` of each FEM node,
    /// world frame, in the order of [`Scene::set_fem_surface`]'s nodes.
    pub fn set_fem_kinematics(&mut self, kinematics: &[[[f64; 3]; 2]]) -> Result<()> {
        self.fem.set_kinematics(kinematics)
    }

    /// Force by the stones on each FEM node during the last step (N, world frame).
    pub fn fem_nodal_forces(&self, out: &mut [[f64; 3]]) -> Result<()> {
        if out.len() != self.fem.nodal_forces.len() {
            return Err(DemError::Size(format!(
                "{} slots for {} FEM nodes",
                out.len(),
                self.fem.nodal_forces.len()
            )));
        }
        for (o, f) in out.iter_mut().zip(&self.fem.nodal_forces) {
            *o = [f.x, f.y, f.z];
        }
        Ok(())
    }

    /// Largest stable step (s): `DT_SAFETY` × min over free stones of 2/ω, the leap-frog limit of the
    /// stiffest single contact the stone can make (`f64::INFINITY` when no stone is free).
    ///
    /// The volumetric law's normal stiffness is dFn/dδ = kn·A, A the overlap's area projected on the
    /// normal. For the small overlaps of a bed A is at most the area of a face lying flat on the partner,
    /// so each face f is taken in turn, flat on the stiffest partner material: K_f = kn·A_f, acting
    /// along the face normal n at a point p of the face. The point
    /// of action moves under that force as a mass 1/w with w = 1/m + (p×n)ᵀ I⁻¹ (p×n) (translation plus
    /// rotation about the centroid, I the principal inertia), largest at a corner of the face; a partner
    /// at most as mobile doubles w: ω_f² = 2·K_f·w_f. The shear spring (ks in N/m) the same way with the
    /// lever arm bounded by the circumscribed radius r about the weakest axis, plus the twisting spring
    /// k_t = ks·A_f/(2π) of the largest face: ω_s² = 2·(ks·(1/m + r²/I_min) + k_t/I_min).
    pub fn critical_dt(&self) -> f64 {
        let n = self.materials.len();
        let mut dt = f64::INFINITY;
        for b in self.bodies.iter().filter(|b| b.motion == Motion::Free) {
            let i = b.material as usize;
            let (kn, ks) = (0..n).fold((0.0f64, 0.0f64), |(a, c), j| {
                let p = &self.pair_mat[i * n + j];
                (a.max(p.kn), c.max(p.ks))
            });
            let shape = &self.shapes[b.shape as usize];
            let inv_m = 1.0 / b.mass;
            let inv_i = b.inertia.map(|x| 1.0 / x);
            let mut w2: f64 = 0.0;
            for f in 0..shape.n_faces() {
                let nf = shape.normals[f];
                let corners = &shape.face_verts[shape.face_range(f)];
                let rot = corners
                    .iter()
                    .map(|&v| {
                        let l = shape.vertices[v as usize].cross(&nf);
                        l.component_mul(&l).dot(&inv_i)
                    })
                    .fold(0.0, f64::max);
                w2 = w2.max(2.0 * kn * shape.face_area(f) * (inv_m + rot));
            }
            // The twisting spring of a contact on face f, ks·A_f/(2π) (see `contact::law`), turns the
            // stone about the same weakest axis at worst; the two moments add.
            let r = shape.radius;
            let twist = (0..shape.n_faces())
                .map(|f| twist_stiffness(ks, shape.face_area(f)))
                .fold(0.0, f64::max);
            w2 = w2.max(2.0 * (ks * (inv_m + r * r * inv_i.max()) + twist * inv_i.max()));
            if w2 > 0.0 {
                dt = dt.min(2.0 / w2.sqrt());
            }
        }
        DT_SAFETY * dt
    }

    fn needs_rebuild(&self) -> bool {
        if !self.built
            || self.build_pos.len() != self.bodies.len()
            || self.fem_build_pos.len() != self.fem.positions.len()
        {
            return true;
        }
        let half = 0.5 * self.margin;
        let bodies_moved = self.bodies.iter().enumerate().any(|(i, b)| {
            let r = self.shapes[b.shape as usize].radius;
            let shift = (b.pos - self.build_pos[i]).norm();
            // The turn θ = 2·acos|w| (w the quaternions' dot product) is at most π·sin(θ/2) = π·√(1 − w²):
            // a bound without the arc cosine decides for nearly every body.
            let w = b.ori.coords.dot(&self.build_ori[i].coords).abs().min(1.0);
            shift + r * std::f64::consts::PI * (1.0 - w * w).sqrt() > half
                && shift + r * b.ori.angle_to(&self.build_ori[i]) > half
        });
        bodies_moved
            || self
                .fem
                .positions
                .iter()
                .zip(&self.fem_build_pos)
                .any(|(p, q)| (p - q).norm() > half)
    }

    /// Rebuilds the pair list (keeping the state of surviving pairs).
    pub fn rebuild_pairs(&mut self) {
        let nb = self.bodies.len();
        let m = self.margin;
        let mut boxes: Vec<Aabb> = self
            .bodies
            .par_iter()
            .map(|b| {
                let r = b.rot();
                Aabb::of_points(
                    self.shapes[b.shape as usize]
                        .vertices
                        .iter()
                        .map(|v| r * v + b.pos),
                )
                .grown(m)
            })
            .collect();
        for k in 0..self.fem.triangles.len() {
            boxes.push(Aabb::of_points(self.fem.prism_vertices(k).into_iter()).grown(m));
        }
        let bodies = &self.bodies;
        let not_free = |i: usize| i >= nb || bodies[i].motion != Motion::Free;
        let mut order = Vec::new();
        let raw = sweep_and_prune(
            &boxes,
            |i, j| (i >= nb && j >= nb) || (not_free(i) && not_free(j)),
            &mut order,
        );
        let mut keys: Vec<(u32, Other)> = raw
            .into_iter()
            .map(|(i, j)| {
                if (j as usize) < nb {
                    (i, Other::Body(j))
                } else {
                    (i, Other::Tri(j - nb as u32))
                }
            })
            .collect();
        for (i, b) in self
            .bodies
            .iter()
            .enumerate()
            .filter(|(_, b)| b.motion == Motion::Free)
        {
            let r = self.shapes[b.shape as usize].radius;
            for (k, w) in self.walls.iter().enumerate() {
                if w.normal.dot(&(b.pos - w.point)) < r + m {
                    keys.push((i as u32, Other::Wall(k as u32)));
                }
            }
        }
        keys.sort_unstable();
        self.pairs = merge_pairs(std::mem::take(&mut self.pairs), &keys);
        self.build_pos = self.bodies.iter().map(|b| b.pos).collect();
        self.build_ori = self.bodies.iter().map(|b| b.ori).collect();
        self.fem_build_pos = self.fem.positions.clone();
        self.built = true;
        self.rebuilds += 1;
    }

    /// Evaluates all pairs for step size dt (geometry + law), in parallel, and sums each body's contact force
    /// and torque (`forces`, `torques`) and the FEM's nodal forces; deterministic for any thread count
    /// because each pair is evaluated independently and every sum runs in pair order.
    pub fn compute_contacts(&mut self, dt: f64) {
        self.evaluate_pairs(dt);
        self.fem_loads();
        let nb = self.bodies.len();
        self.forces.resize(nb, Vector3::zeros());
        self.torques.resize(nb, Vector3::zeros());
        let (pairs, incidence, bodies) = (&self.pairs, &self.incidence, &self.bodies);
        self.forces
            .par_iter_mut()
            .zip(self.torques.par_iter_mut())
            .enumerate()
            .with_min_len(64)
            .for_each(|(i, (f, t))| (*f, *t) = incidence.load(pairs, i, bodies[i].pos));
    }

    /// The broad phase when due, then every pair's geometry and law for step size dt, in parallel.
    fn evaluate_pairs(&mut self, dt: f64) {
        if self.needs_rebuild() {
            self.rebuild_pairs();
        }
        if self.pair_mat.len() != self.materials.len().pow(2) {
            self.update_pair_materials();
        }
        self.rots.clear();
        self.rots.extend(self.bodies.iter().map(|b| b.rot()));
        let world = World {
            shapes: &self.shapes,
            bodies: &self.bodies,
            rots: &self.rots,
            walls: &self.walls,
            fem: &self.fem,
            pair_mat: &self.pair_mat,
            n_mat: self.materials.len(),
            dt,
        };
        self.pairs.par_iter_mut().with_min_len(64).for_each(|p| {
            SCRATCH.with(|s| evaluate(&world, p, &mut s.borrow_mut()));
        });
        let key = (self.rebuilds, self.pairs.len(), self.bodies.len());
        if self.incidence.key != key {
            self.incidence = Incidence::of(&self.pairs, self.bodies.len(), key);
        }
    }

    /// The FEM's nodal forces from the evaluated stone–triangle pairs, in pair order.
    fn fem_loads(&mut self) {
        self.fem
            .nodal_forces
            .iter_mut()
            .for_each(|f| *f = Vector3::zeros());
        for p in &self.pairs {
            let (Some(r), Other::Tri(k)) = (&p.result, p.other) else {
                continue;
            };
            let f = r.fn_ + r.fs;
            let tri = self.fem.triangles[k as usize];
            let couple = self.fem.couple(k as usize, &r.torque);
            for ((node, w), c) in tri.iter().zip(r.weights).zip(couple) {
                self.fem.nodal_forces[*node as usize] += f * w + c;
            }
        }
    }

    /// One DEM step of size dt (s) with the FEM particles held at their current kinematics. Each body's
    /// contact force is summed and the body advanced in the same parallel pass (one wake-up of the workers
    /// fewer than summing first).
    pub fn step(&mut self, dt: f64) {
        self.evaluate_pairs(dt);
        self.fem_loads();
        let nb = self.bodies.len();
        self.forces.resize(nb, Vector3::zeros());
        self.torques.resize(nb, Vector3::zeros());
        let (g, lambda) = (self.gravity, self.damping);
        let (pairs, incidence) = (&self.pairs, &self.incidence);
        self.bodies
            .par_iter_mut()
            .zip(self.forces.par_iter_mut().zip(self.torques.par_iter_mut()))
            .enumerate()
            .with_min_len(64)
            .for_each(|(i, (b, (f, t)))| {
                (*f, *t) = incidence.load(pairs, i, b.pos);
                advance(b, *f, *t, g, lambda, dt);
            });
        if let Some(r) = self.resting.as_mut() {
            r.advance(&mut self.fem, g, lambda, dt);
        }
        self.time += dt;
        self.step_count += 1;
    }

    /// Moves the stones, the walls and the container by `d` (m, world frame), FEM surface excepted: a rigid
    /// shift of the whole bed, under which every contact (and its history) is unchanged.
    pub fn translate(&mut self, d: Vector3<f64>) {
        self.bodies.iter_mut().for_each(|b| b.pos += d);
        self.walls.iter_mut().for_each(|w| w.point += d);
        if let Some(c) = self.container.as_mut() {
            c.lo += d;
            c.hi += d;
        }
        self.built = false;
    }

    /// Monitors of the current state.
    pub fn monitors(&self) -> Monitors {
        let fem_force = self.fem.nodal_forces.iter().sum();
        let n_contacts = self.pairs.iter().filter(|p| p.result.is_some()).count();
        let kinetic_energy = self.bodies.iter().map(Body::kinetic_energy).sum();
        let max_speed = self.bodies.iter().map(|b| b.vel.norm()).fold(0.0, f64::max);
        let momentum = self
            .bodies
            .iter()
            .filter(|b| b.motion == Motion::Free)
            .map(|b| b.mass * b.vel)
            .sum();
        let outside = self.container.map_or(0, |c| {
            self.bodies
                .iter()
                .filter(|b| {
                    let p = b.pos;
                    p.x < c.lo.x
                        || p.y < c.lo.y
                        || p.z < c.lo.z
                        || p.x > c.hi.x
                        || p.y > c.hi.y
                        || (!c.open_top && p.z > c.hi.z)
                })
                .count()
        });
        Monitors {
            time: self.time,
            step: self.step_count,
            fem_force,
            n_contacts,
            kinetic_energy,
            max_speed,
            outside,
            momentum,
        }
    }
}

/// Scalar monitors of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Monitors {
    pub time: f64,
    pub step: u64,
    /// Total force by the stones on the FEM particles (N).
    pub fem_force: Vector3<f64>,
    /// Pairs in overlap.
    pub n_contacts: usize,
    /// Kinetic energy of the stones (J).
    pub kinetic_energy: f64,
    /// Largest stone speed (m/s).
    pub max_speed: f64,
    /// Stones whose centroid is outside the container.
    pub outside: usize,
    /// Linear momentum of the free stones, Σ m·v (kg·m/s): with the forces on the FEM, the
    /// impulse balance of a coupled run.
    pub momentum: Vector3<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ballast::generator::lattice_placements;
    use crate::ballast::random_hull::{HullSpec, random_hulls};
    use crate::wall::box_walls;
    use rand::SeedableRng;

    /// Each body's force and torque summed over its own pairs in parallel ([`Incidence`]) are bit for bit
    /// those of one sequential pass over all pairs in pair order (the summation this replaced), on a
    /// heap of 60 random hulls dropping into a box, checked at every step for 12 000 steps (0.27 s), across
    /// broad-phase rebuilds. Exact equality: the two perform the same floating-point operations in the
    /// same order.
    #[test]
    fn per_body_sums_equal_the_sequential_pass_bit_for_bit() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let stones = random_hulls(&mut rng, &HullSpec::default(), 60).unwrap();
        let (lo, hi) = (Vector3::zeros(), Vector3::new(0.15, 0.15, 1.0));
        let places = lattice_placements(&mut rng, &stones, lo, hi);
        let mats = vec![Material::new("ballast", 1e10, 1e-4, 0.6, 2700.0)];
        let mut s = Scene::new(mats, Vector3::new(0.0, 0.0, -9.81), 0.3, 0.002).unwrap();
        for w in box_walls(lo, hi, true, 0) {
            s.add_wall(w);
        }
        for (p, pl) in stones.into_iter().zip(places) {
            s.add_body(p, pl, 0);
        }
        let dt = s.critical_dt();
        let mut contacts = 0;
        for _ in 0..12_000 {
            let before: Vec<Vector3<f64>> = s.bodies.iter().map(|b| b.pos).collect();
            s.step(dt);
            let nb = s.bodies.len();
            let (mut f, mut t) = (vec![Vector3::zeros(); nb], vec![Vector3::zeros(); nb]);
            for p in &s.pairs {
                let Some(r) = &p.result else { continue };
                contacts += 1;
                let fk = r.fn_ + r.fs;
                let a = p.a as usize;
                f[a] -= fk;
                t[a] -= (r.centroid - before[a]).cross(&fk) + r.torque;
                if let Other::Body(j) = p.other {
                    let j = j as usize;
                    f[j] += fk;
                    t[j] += (r.centroid - before[j]).cross(&fk) + r.torque;
                }
            }
            assert_eq!(f, s.forces);
            assert_eq!(t, s.torques);
        }
        assert!(
            s.rebuilds > 1 && contacts > 100_000,
            "{} rebuilds, {contacts} contacts",
            s.rebuilds
        );
    }
}
