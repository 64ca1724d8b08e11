//! Stone–wall query: the part of a placed convex polyhedron inside a wall's solid half-space.

use super::geometry::{ContactGeom, NormalRule, Placed, Scratch, poly_planes};
use crate::wall::Wall;

/// Contact geometry of stone A with the solid {x : n·(x − p) ≤ 0} of `wall` (unit normal n into the domain,
/// through p; world frame): volume, centroid and area of the part of A in the solid, normal fixed at −n (from
/// the stone into the wall); `None` when A is wholly in the domain.
pub fn stone_wall(a: &Placed, wall: &Wall, scratch: &mut Scratch) -> Option<ContactGeom> {
    // A point of the solid, one metre behind the wall's surface.
    let inside = wall.point - wall.normal;
    poly_planes(
        a,
        &[wall.plane()],
        inside,
        NormalRule::Fixed,
        -wall.normal,
        scratch,
    )
}
