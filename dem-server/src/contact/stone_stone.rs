//! Stone–stone query: the overlap of two placed convex polyhedra.

use super::geometry::{ContactGeom, Placed, Scratch, WarmStart, poly_poly_warm};
use super::sat::{SepAxis, separated};

/// Contact geometry of stones A and B (world frame): volume, centroid and area of the polyhedron A ∩ B, normal
/// from A to B by the visible-edge rule ([`super::geometry::poly_poly`]); `None` when they do not overlap.
///
/// A pair in overlap at the previous step (`was_in_contact`) is clipped directly (the clip finds separation
/// itself); a pair that was apart first tries the separating-axis test with its cached axis `sep` (updated),
/// which is cheap when the pair stays apart. `warm` is what the pair kept of its last overlap, used and
/// updated ([`poly_poly_warm`]).
pub fn stone_stone(
    a: &Placed,
    b: &Placed,
    was_in_contact: bool,
    sep: &mut SepAxis,
    warm: &mut WarmStart,
    scratch: &mut Scratch,
) -> Option<ContactGeom> {
    if !was_in_contact && separated(a, b, sep) {
        None
    } else {
        poly_poly_warm(a, b, warm, scratch)
    }
}
