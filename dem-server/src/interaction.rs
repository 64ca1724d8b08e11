//! Persistent contact pairs and their evaluation (narrow phase + law) for one step.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::contact::ContactGeom;
use crate::contact::geometry::{NormalRule, Placed, Scratch, poly_planes, poly_poly};
use crate::contact::law::{ContactForce, RelKin, ShearState, volumetric};
use crate::contact::material::PairMaterial;
use crate::contact::sat::{SepAxis, separated};
use crate::dynamics::{Body, Motion};
use crate::fem_surface::{FemSurface, barycentric_clamped, triangle_normal};
use crate::geom::Polyhedron;
use crate::wall::Wall;

/// What a stone is paired with.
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
    /// Barycentric weights of the point of action (FEM triangles only).
    pub weights: [f64; 3],
}

/// A persistent broad-phase pair: stone `a` with `other`, with its own shear history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pair {
    pub a: u32,
    pub other: Other,
    pub sep: SepAxis,
    pub shear: ShearState,
    pub result: Option<PairResult>,
}

impl Pair {
    pub fn new(a: u32, other: Other) -> Pair {
        Pair {
            a,
            other,
            sep: SepAxis::None,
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
        rot: b.rot(),
    }
}

/// Evaluates one pair: geometry, then the law with the pair's own shear history.
pub fn evaluate(w: &World, p: &mut Pair, s: &mut Scratch) {
    let ba = &w.bodies[p.a as usize];
    let pa = placed(w, p.a);
    let (geom, mat_b, v_b, omega_b, m_eff, weights): (
        Option<ContactGeom>,
        u32,
        _,
        _,
        f64,
        [f64; 3],
    ) = match p.other {
        Other::Body(j) => {
            let bb = &w.bodies[j as usize];
            let pb = placed(w, j);
            // A pair in overlap last step is clipped directly (the clip finds separation itself); only pairs
            // that were apart pay for the separating-axis test, which is cheap with the cached axis.
            let g = if !p.shear.active && separated(&pa, &pb, &mut p.sep) {
                None
            } else {
                poly_poly(&pa, &pb, s)
            };
            let m = match (ba.motion, bb.motion) {
                (Motion::Free, Motion::Free) => ba.mass * bb.mass / (ba.mass + bb.mass),
                (Motion::Free, _) => ba.mass,
                _ => bb.mass,
            };
            let vb = g
                .map(|g| bb.point_velocity(&g.centroid))
                .unwrap_or_default();
            (g, bb.material, vb, bb.angvel, m, [0.0; 3])
        }
        Other::Wall(k) => {
            let wall = &w.walls[k as usize];
            let inside = wall.point - wall.normal;
            let g = poly_planes(
                &pa,
                &[wall.plane()],
                inside,
                NormalRule::Fixed,
                -wall.normal,
                s,
            );
            (
                g,
                wall.material,
                Vector3::zeros(),
                Vector3::zeros(),
                ba.mass,
                [0.0; 3],
            )
        }
        Other::Tri(k) => {
            let c = w.fem.corners(k as usize);
            let t = w.fem.thickness[k as usize];
            let n = triangle_normal(&c);
            let inside = (c[0] + c[1] + c[2]) / 3.0 - 0.5 * t * n;
            let (planes, used) = w.fem.clip_planes(k as usize);
            let g = poly_planes(&pa, &planes[..used], inside, NormalRule::Fixed, -n, s);
            let (vb, wts) = match g {
                Some(g) => {
                    let wts = barycentric_clamped(&c, &g.centroid);
                    let tri = w.fem.triangles[k as usize];
                    let v = (0..3)
                        .map(|i| w.fem.velocities[tri[i] as usize] * wts[i])
                        .sum::<Vector3<f64>>();
                    (v, wts)
                }
                None => (Vector3::zeros(), [0.0; 3]),
            };
            (g, w.fem.material, vb, Vector3::zeros(), ba.mass, wts)
        }
    };
    let Some(g) = geom else {
        p.shear.active = false;
        p.result = None;
        return;
    };
    let pm = &w.pair_mat[ba.material as usize * w.n_mat + mat_b as usize];
    let kin = RelKin {
        v_rel: v_b - ba.point_velocity(&g.centroid),
        omega_sum: ba.angvel + omega_b,
    };
    let ContactForce { normal, shear } = volumetric(&g, pm, &kin, m_eff, w.dt, &mut p.shear);
    p.result = Some(PairResult {
        volume: g.volume,
        centroid: g.centroid,
        normal: g.normal,
        fn_: normal,
        fs: shear,
        weights,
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
