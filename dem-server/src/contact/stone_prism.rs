//! Stone–FEM-prism query: the part of a placed convex polyhedron inside the prism of a FEM triangle.

use super::geometry::{ContactGeom, NormalRule, Placed, Scratch, poly_planes};
use crate::fem_surface::{Prism, barycentric_clamped, triangle_normal};

/// A stone in a FEM prism.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrismContact {
    /// Volume, centroid, normal (the triangle's inward normal) and area of the overlap (world frame).
    pub geom: ContactGeom,
    /// Barycentric weights of the centroid projected on the triangle, clamped to it (≥ 0, Σ = 1): the point of
    /// action on the triangle.
    pub weights: [f64; 3],
}

/// Contact of stone A with `prism` (triangle corners c, outward normal n = (c₁−c₀)×(c₂−c₀)/|…|, thickness t):
/// A clipped by the prism's planes; the normal is fixed at −n (into the FEM body; the prism's only real face
/// is the triangle), the centroid's weights by [`barycentric_clamped`]. `None` when A misses the prism.
pub fn stone_prism(a: &Placed, prism: &Prism, scratch: &mut Scratch) -> Option<PrismContact> {
    let c = &prism.corners;
    let n = triangle_normal(c);
    // The prism's centre: half the thickness under the triangle's centroid.
    let inside = (c[0] + c[1] + c[2]) / 3.0 - 0.5 * prism.thickness * n;
    let geom = poly_planes(a, prism.planes(), inside, NormalRule::Fixed, -n, scratch)?;
    Some(PrismContact {
        weights: barycentric_clamped(c, &geom.centroid),
        geom,
    })
}
