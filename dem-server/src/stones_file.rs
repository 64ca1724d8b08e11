//! Save and load of particle states as JSON (format documented in FORMATS.md, "Stones file").

use std::path::Path;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::contact::geometry::{Placed, Scratch, poly_poly};
use crate::dynamics::Motion;
use crate::error::{DemError, Result};
use crate::geom::{Placement, Polyhedron};
use crate::scene::Scene;

/// Format name and version written in every stones file.
pub const FORMAT: &str = "dem-stones";
pub const VERSION: u32 = 1;

/// Largest overlap of two stones at the start that a stones file may hold, relative to the
/// smaller stone's volume. Stones at rest overlap by far less: the median contact of the
/// 5000-stone bench bed by 3.6e-6 of the smaller stone, the deepest (bottom stones under a full
/// column) a few times 1e-5. A thousandth is 30 times that and, at kn = 1e10 N/m³, pushes a
/// 40 mm stone away with some 400 times its weight: interpenetrating stones, not a bed.
pub const MAX_START_OVERLAP: f64 = 1e-3;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StonesFile {
    format: String,
    version: u32,
    stones: Vec<StoneRecord>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StoneRecord {
    material: String,
    /// Vertices in the stone's local frame (m).
    vertices: Vec<[f64; 3]>,
    /// Position of the local origin (m).
    position: [f64; 3],
    /// Orientation local → world as a unit quaternion [w, x, y, z].
    orientation: [f64; 4],
    velocity: [f64; 3],
    angular_velocity: [f64; 3],
    /// "free" or "fixed".
    motion: String,
}

/// Writes all stones of the scene.
pub fn save(scene: &Scene, path: &Path) -> Result<()> {
    let stones = scene
        .bodies
        .iter()
        .map(|b| {
            let q = b.ori.quaternion();
            StoneRecord {
                material: scene.materials[b.material as usize].name.clone(),
                vertices: scene.shapes[b.shape as usize]
                    .vertices
                    .iter()
                    .map(|v| [v.x, v.y, v.z])
                    .collect(),
                position: b.pos.into(),
                orientation: [q.w, q.i, q.j, q.k],
                velocity: b.vel.into(),
                angular_velocity: b.angvel.into(),
                motion: if b.motion == Motion::Fixed {
                    "fixed".into()
                } else {
                    "free".into()
                },
            }
        })
        .collect();
    let f = StonesFile {
        format: FORMAT.into(),
        version: VERSION,
        stones,
    };
    let text = serde_json::to_vec_pretty(&f).map_err(|e| DemError::Output(e.to_string()))?;
    cosim_io::write_atomic(path, &text).map_err(|source| DemError::Io {
        path: path.into(),
        source,
    })
}

/// Adds the stones of a file to the scene.
pub fn load(scene: &mut Scene, path: &Path) -> Result<()> {
    let text = std::fs::read(path).map_err(|source| DemError::Io {
        path: path.into(),
        source,
    })?;
    load_bytes(scene, path, &text)
}

/// Adds the stones of a stones file's content `text` to the scene; `path` names the file in
/// the messages.
pub fn load_bytes(scene: &mut Scene, path: &Path, text: &[u8]) -> Result<()> {
    let fmt = |message: String| DemError::Format {
        path: path.into(),
        message,
    };
    let f: StonesFile = serde_json::from_slice(text).map_err(|e| fmt(e.to_string()))?;
    let first = scene.bodies.len();
    if f.format != FORMAT || f.version != VERSION {
        return Err(fmt(format!(
            "expected format '{FORMAT}' version {VERSION}, found '{}' version {}",
            f.format, f.version
        )));
    }
    for (k, s) in f.stones.iter().enumerate() {
        let m = scene
            .material_index(&s.material)
            .ok_or_else(|| fmt(format!("stones[{k}]: unknown material '{}'", s.material)))?;
        let pts: Vec<Vector3<f64>> = s.vertices.iter().map(|v| Vector3::from(*v)).collect();
        let (poly, local) =
            Polyhedron::from_vertices(&pts).map_err(|e| fmt(format!("stones[{k}]: {e}")))?;
        // The stone is the convex hull of its vertices: a vertex strictly inside the hull means the
        // listed shape was not convex, and the hull would silently be another stone.
        let tol = 1e-9 * poly.radius;
        let r_inv = local.rotation.inverse();
        for (j, p) in pts.iter().enumerate() {
            let q = r_inv * (p - local.centroid);
            let outermost = poly
                .normals
                .iter()
                .zip(&poly.offsets)
                .map(|(n, d)| n.dot(&q) - d)
                .fold(f64::NEG_INFINITY, f64::max);
            if outermost < -tol {
                return Err(fmt(format!(
                    "stones[{k}]: vertex {j} lies {:.3e} m inside the convex hull of the others: a stone must be convex (its vertices the corners of a convex polyhedron)",
                    -outermost
                )));
            }
        }
        let [w, x, y, z] = s.orientation;
        let q = Quaternion::new(w, x, y, z);
        if !(q.norm() > 0.0) {
            return Err(fmt(format!("stones[{k}]: zero orientation quaternion")));
        }
        let ori = UnitQuaternion::from_quaternion(q);
        let place = Placement {
            centroid: Vector3::from(s.position) + ori * local.centroid,
            rotation: ori * local.rotation,
        };
        let i = scene.add_body(poly, place, m) as usize;
        let b = &mut scene.bodies[i];
        b.vel = Vector3::from(s.velocity);
        b.set_angvel(Vector3::from(s.angular_velocity));
        b.motion = match s.motion.as_str() {
            "free" => Motion::Free,
            "fixed" => Motion::Fixed,
            o => {
                return Err(fmt(format!(
                    "stones[{k}]: motion '{o}' is not 'free' or 'fixed'"
                )));
            }
        };
    }
    check_overlaps(scene, first).map_err(fmt)
}

/// Refuses stones from index `first` on that overlap each other or an earlier stone by more
/// than [`MAX_START_OVERLAP`] of the smaller one; the message names both (`stones[k]` of the
/// file, or an earlier stone of the scene).
fn check_overlaps(scene: &Scene, first: usize) -> std::result::Result<(), String> {
    let mut scratch = Scratch::default();
    let placed = |i: usize| {
        let b = &scene.bodies[i];
        Placed {
            shape: &scene.shapes[b.shape as usize],
            pos: b.pos,
            rot: b.rot(),
        }
    };
    let name = |i: usize| match i.checked_sub(first) {
        Some(k) => format!("stones[{k}]"),
        None => format!("stone {i} already in the scene"),
    };
    for i in first..scene.bodies.len() {
        let a = placed(i);
        for j in 0..i {
            let b = placed(j);
            if (a.pos - b.pos).norm() >= a.shape.radius + b.shape.radius {
                continue;
            }
            let Some(g) = poly_poly(&a, &b, &mut scratch) else {
                continue;
            };
            let smaller = a.shape.volume.min(b.shape.volume);
            if g.volume > MAX_START_OVERLAP * smaller {
                return Err(format!(
                    "{} and {} overlap by {:.3e} m³ at the start, {:.2e} of the smaller stone (at most {MAX_START_OVERLAP:e} is accepted; stones at rest overlap by about 1e-5): the stones must not interpenetrate",
                    name(i),
                    name(j),
                    g.volume,
                    g.volume / smaller
                ));
            }
        }
    }
    Ok(())
}
