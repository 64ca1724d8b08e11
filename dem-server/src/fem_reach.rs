//! Whether any stone can reach the FEM surface: a check at setup for a misplaced mesh or bed,
//! where nothing would ever touch the FEM and the coupling would exchange zeros all run long.

use nalgebra::Vector3;

use crate::dynamics::Motion;
use crate::scene::Scene;

/// Number of free stones that can reach the FEM surface's bounding box [`lo`, `hi`] (m, world):
/// those whose bounding sphere, carried along gravity any distance, meets the box, or that lie
/// within one stone diameter of it. Each sphere is tested against the box grown by its radius,
/// a superset of the sphere's sweep, so a stone that can reach the surface is always counted.
pub fn stones_reaching(scene: &Scene, lo: Vector3<f64>, hi: Vector3<f64>) -> usize {
    let down = scene.gravity.try_normalize(0.0);
    scene
        .bodies
        .iter()
        .filter(|b| b.motion == Motion::Free)
        .filter(|b| {
            let r = scene.shapes[b.shape as usize].radius;
            let near = (0..3).all(|k| b.pos[k] >= lo[k] - 2.0 * r && b.pos[k] <= hi[k] + 2.0 * r);
            near || down
                .is_some_and(|d| ray_meets_box(b.pos, d, lo.add_scalar(-r), hi.add_scalar(r)))
        })
        .count()
}

/// Whether the ray {o + t·d : t ≥ 0} meets the box [lo, hi] (slab test).
fn ray_meets_box(o: Vector3<f64>, d: Vector3<f64>, lo: Vector3<f64>, hi: Vector3<f64>) -> bool {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < lo[k] || o[k] > hi[k] {
                return false;
            }
            continue;
        }
        let (a, b) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// The bounding box (lo, hi) of the FEM surface's nodes, `None` without nodes.
pub fn fem_box(scene: &Scene) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let p = &scene.fem.positions;
    let first = *p.first()?;
    Some(
        p.iter()
            .fold((first, first), |(lo, hi), x| (lo.inf(x), hi.sup(x))),
    )
}

/// When the scene has stones and an FEM surface but no stone can reach it ([`stones_reaching`]),
/// a description of where each lies; `None` otherwise.
pub fn out_of_reach(scene: &Scene) -> Option<String> {
    let (lo, hi) = fem_box(scene)?;
    let first = scene.bodies.first()?.pos;
    if stones_reaching(scene, lo, hi) > 0 {
        return None;
    }
    let (slo, shi) = scene
        .bodies
        .iter()
        .fold((first, first), |(a, b), s| (a.inf(&s.pos), b.sup(&s.pos)));
    let p = |v: Vector3<f64>| format!("[{:.4}, {:.4}, {:.4}]", v.x, v.y, v.z);
    Some(format!(
        "no stone can reach the FEM interface (fem.interface: {} triangles within {} .. {} m), neither below it along gravity nor next to it; the stones' centres lie within {} .. {} m: nothing will touch the FEM",
        scene.fem.triangles.len(),
        p(lo),
        p(hi),
        p(slo),
        p(shi)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_along_gravity_meet_the_box_below_only() {
        let (lo, hi) = (Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 1.0, 0.1));
        let down = -Vector3::z();
        assert!(ray_meets_box(Vector3::new(0.5, 0.5, 3.0), down, lo, hi));
        // Beside the box, or below it: gravity carries it away.
        assert!(!ray_meets_box(Vector3::new(1.5, 0.5, 3.0), down, lo, hi));
        assert!(!ray_meets_box(Vector3::new(0.5, 0.5, -1.0), down, lo, hi));
        // A slanted gravity still finds it.
        let slant = Vector3::new(1.0, 0.0, -1.0).normalize();
        assert!(ray_meets_box(Vector3::new(-1.5, 0.5, 2.0), slant, lo, hi));
    }
}
