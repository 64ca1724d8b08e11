//! Persistent contact pairs and their evaluation (narrow phase + law) for one step.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::contact::geometry::{ContactGeom, Placed, Scratch, WarmStart};
use crate::contact::law::{ContactForce, RelKin, ShearState, volumetric};
use crate::contact::material::PairMaterial;
use crate::contact::sat::SepAxis;
use crate::contact::{stone_prism, stone_stone, stone_wall};
use crate::dynamics::{Body, Motion};
use crate::fem_surface::FemSurface;
use crate::geom::Polyhedron;
use crate::wall::Wall;

/// What a stone is paired with: the pair kind, each with its query in [`crate::contact`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Other {
    Body(u32),
    Wall(u32),
    Tri(u32),
}

/// Result of evaluating a pair in overlap.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairResult {
    pub volume: f64,
    pub centroid: Vector3<f64>,
    /// Unit normal from the stone (A) to the other (B).
    pub normal: Vector3<f64>,
    /// Normal force on B (N).
    pub fn_: Vector3<f64>,
    /// Shear force on B (N).
    pub fs: Vector3<f64>,
    /// Twisting moment on B about the normal (N·m); A gets the opposite.
    pub torque: Vector3<f64>,
    /// Barycentric weights of the point of action (FEM triangles only).
    pub weights: [f64; 3],
}

/// A persistent broad-phase pair: stone `a` with `other`, with its own shear history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pair {
    pub a: u32,
    pub other: Other,
    pub sep: SepAxis,
    /// What the pair kept of its last overlap (stone pairs), for the next step's query.
    pub warm: WarmStart,
    pub shear: ShearState,
    pub result: Option<PairResult>,
}

impl Pair {
    pub fn new(a: u32, other: Other) -> Pair {
        Pair {
            a,
            other,
            sep: SepAxis::None,
            warm: WarmStart::default(),
            shear: ShearState::default(),
            result: None,
        }
    }
    pub fn key(&self) -> (u32, Other) {
        (self.a, self.other)
    }
}

/// Read-only view of the scene needed to evaluate pairs.
pub struct World<'a> {
    pub shapes: &'a [Polyhedron],
    pub bodies: &'a [Body],
    /// Each body's rotation matrix (`Body::rot`).
    pub rots: &'a [Matrix3<f64>],
    pub walls: &'a [Wall],
    pub fem: &'a FemSurface,
    /// Combined material of groups (i, j): `pair_mat[i * n + j]`.
    pub pair_mat: &'a [PairMaterial],
    pub n_mat: usize,
    pub dt: f64,
}

fn placed<'a>(w: &World<'a>, i: u32) -> Placed<'a> {
    let b = &w.bodies[i as usize];
    Placed {
        shape: &w.shapes[b.shape as usize],
        pos: b.pos,
        rot: w.rots[i as usize],
    }
}

/// What the law needs of the other side (B) of a contact besides the geometry.
struct Counterpart {
    /// Material group of B.
    material: u32,
    /// Velocity of B's material point at the contact centroid (m/s).
    velocity: Vector3<f64>,
    /// Angular velocity of B (rad/s).
    angvel: Vector3<f64>,
    /// Reduced mass of the pair for the dashpot (kg).
    m_eff: f64,
    /// Barycentric weights of the point of action (FEM triangles only).
    weights: [f64; 3],
}

/// The contact of pair `p` by the query of its kind, and its other side; `None` when not in overlap.
fn contact(w: &World, p: &mut Pair, s: &mut Scratch) -> Option<(ContactGeom, Counterpart)> {
    let ba = &w.bodies[p.a as usize];
    let pa = placed(w, p.a);
    match p.other {
        Other::Body(j) => {
            let bb = &w.bodies[j as usize];
            let g = stone_stone(
                &pa,
                &placed(w, j),
                p.shear.active,
                &mut p.sep,
                &mut p.warm,
                s,
            )?;
            let m_eff = match (ba.motion, bb.motion) {
                (Motion::Free, Motion::Free) => ba.mass * bb.mass / (ba.mass + bb.mass),
                (Motion::Free, _) => ba.mass,
                _ => bb.mass,
            };
            let b = Counterpart {
                material: bb.material,
                velocity: bb.point_velocity(&g.centroid),
                angvel: bb.angvel,
                m_eff,
                weights: [0.0; 3],
            };
            Some((g, b))
        }
        Other::Wall(k) => {
            let wall = &w.walls[k as usize];
            let g = stone_wall(&pa, wall, &mut p.warm, s)?;
            let b = Counterpart {
                material: wall.material,
                velocity: Vector3::zeros(),
                angvel: Vector3::zeros(),
                m_eff: ba.mass,
                weights: [0.0; 3],
            };
            Some((g, b))
        }
        Other::Tri(k) => {
            let c = stone_prism(&pa, &w.fem.prism(k as usize), s)?;
            let b = Counterpart {
                material: w.fem.material,
                velocity: w.fem.velocity_at(k as usize, &c.weights),
                angvel: Vector3::zeros(),
                m_eff: ba.mass,
                weights: c.weights,
            };
            Some((c.geom, b))
        }
    }
}

/// Evaluates one pair: the geometry by the query of its kind, then the law with the pair's own shear history.
pub fn evaluate(w: &World, p: &mut Pair, s: &mut Scratch) {
    let Some((g, b)) = contact(w, p, s) else {
        p.shear.active = false;
        p.result = None;
        return;
    };
    let ba = &w.bodies[p.a as usize];
    let pm = &w.pair_mat[ba.material as usize * w.n_mat + b.material as usize];
    let kin = RelKin {
        v_rel: b.velocity - ba.point_velocity(&g.centroid),
        omega_sum: ba.angvel + b.angvel,
        omega_rel: b.angvel - ba.angvel,
    };
    let ContactForce {
        normal,
        shear,
        torque,
    } = volumetric(&g, pm, &kin, b.m_eff, w.dt, &mut p.shear);
    p.result = Some(PairResult {
        volume: g.volume,
        centroid: g.centroid,
        normal: g.normal,
        fn_: normal,
        fs: shear,
        torque,
        weights: b.weights,
    });
}

/// Merges a new sorted key list with the old pairs, keeping the state of pairs present in both.
pub fn merge_pairs(old: Vec<Pair>, keys: &[(u32, Other)]) -> Vec<Pair> {
    let mut out = Vec::with_capacity(keys.len());
    let mut it = old.into_iter().peekable();
    for &(a, o) in keys {
        while it.peek().is_some_and(|p| p.key() < (a, o)) {
            it.next();
        }
        match it.peek() {
            Some(p) if p.key() == (a, o) => out.push(it.next().unwrap_or_else(|| Pair::new(a, o))),
            _ => out.push(Pair::new(a, o)),
        }
    }
    out
}
