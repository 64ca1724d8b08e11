//! Placing a pair at a prescribed overlap: for benchmarks, profiling drivers and tests that need
//! a contact of a given size between two arbitrary stones.

use nalgebra::{Matrix3, Vector3};

use crate::contact::geometry::{Placed, Scratch, poly_poly};
use crate::geom::Polyhedron;

/// The offset (m, world frame) of B's centroid from A's, along `dir` (unit), at which the
/// intersection of A (at the origin, rotation `ra`) and B (rotation `rb`) has volume `frac` x the
/// smaller volume. Bisection on the centre distance (60 halvings of [0, r_A + r_B]); the overlap
/// volume decreases monotonically with the distance along a fixed direction for convex bodies.
pub fn offset_for_overlap(
    a: &Polyhedron,
    b: &Polyhedron,
    ra: Matrix3<f64>,
    rb: Matrix3<f64>,
    dir: Vector3<f64>,
    frac: f64,
) -> Vector3<f64> {
    let mut s = Scratch::default();
    let target = frac * a.volume.min(b.volume);
    let (mut lo, mut hi) = (0.0, a.radius + b.radius);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        let pa = Placed {
            shape: a,
            pos: Vector3::zeros(),
            rot: ra,
        };
        let pb = Placed {
            shape: b,
            pos: dir * mid,
            rot: rb,
        };
        let v = poly_poly(&pa, &pb, &mut s).map_or(0.0, |g| g.volume);
        if v > target { lo = mid } else { hi = mid }
    }
    dir * lo
}
