//! Stone–wall query: the part of a placed convex polyhedron inside a wall's solid half-space.

use super::geometry::{ContactGeom, Placed, Scratch, WarmStart, poly_half_space_warm};
use crate::wall::Wall;

/// Contact geometry of stone A with the solid {x : n·(x − p) ≤ 0} of `wall` (unit normal n into the domain,
/// through p; world frame): volume, centroid and area of the part of A in the solid, normal fixed at −n (from
/// the stone into the wall); `None` when A is wholly in the domain. `warm` is what the pair kept of its last
/// overlap, used and updated ([`poly_half_space_warm`]).
pub fn stone_wall(
    a: &Placed,
    wall: &Wall,
    warm: &mut WarmStart,
    scratch: &mut Scratch,
) -> Option<ContactGeom> {
    // A point of the solid, one metre behind the wall's surface.
    let inside = wall.point - wall.normal;
    poly_half_space_warm(a, wall.plane(), inside, -wall.normal, warm, scratch)
}
