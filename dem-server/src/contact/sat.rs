//! Separating-axis test over the face normals of two polyhedra, with a per-pair cache of the last separating
//! axis. Face axes are exact separators when they succeed. A pair that no face axis separates may still be
//! apart along an edge–edge axis: GJK (parry's, over the vertices) then finds the closest points, whose
//! direction is a separating axis; it is checked exactly (every vertex of each body on its side) before it is
//! trusted, and cached like a face. Pairs left over overlap, or nearly, and go to the clipper.

use nalgebra::{Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};
use parry3d_f64::math::Isometry;
use parry3d_f64::query::gjk::{CSOPoint, GJKResult, VoronoiSimplex, closest_points};
use parry3d_f64::shape::SupportMap;
use serde::{Deserialize, Serialize};

use super::geometry::Placed;

/// The axis that separated the pair last time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum SepAxis {
    #[default]
    None,
    FaceA(u32),
    FaceB(u32),
    /// A direction from A to B in A's local frame (unit), found by GJK.
    Direction([f64; 3]),
}

/// Face `f`'s plane in `q`'s frame: (n_q, base) with n_q·v + base the signed distance of q's local vertex v.
fn plane_in(p: &Placed, f: usize, q: &Placed) -> (nalgebra::Vector3<f64>, f64) {
    let n = p.rot * p.shape.normals[f];
    let d = p.shape.offsets[f] + n.dot(&p.pos);
    // Vertices of q in world: q.rot·v + q.pos.
    (q.rot.transpose() * n, n.dot(&q.pos) - d)
}

/// Whether face `f` of `p` has every vertex of `q` strictly outside its plane. `base` is the distance of
/// q's centroid (its local origin) to the plane: beyond q's circumscribed radius, no vertex can be nearer.
fn face_separates(p: &Placed, f: usize, q: &Placed) -> bool {
    let (nq, base) = plane_in(p, f, q);
    base > q.shape.radius || q.shape.vertices.iter().all(|v| nq.dot(v) + base > 0.0)
}

/// True if the pair is separated by a face axis or a GJK direction; updates the cache. Tries the cached axis
/// first.
pub fn separated(a: &Placed, b: &Placed, cache: &mut SepAxis) -> bool {
    match *cache {
        SepAxis::FaceA(f)
            if (f as usize) < a.shape.n_faces() && face_separates(a, f as usize, b) =>
        {
            return true;
        }
        SepAxis::FaceB(f)
            if (f as usize) < b.shape.n_faces() && face_separates(b, f as usize, a) =>
        {
            return true;
        }
        SepAxis::Direction(n) if direction_separates(a, b, &Vector3::from(n)) => return true,
        _ => {}
    }
    for f in 0..a.shape.n_faces() {
        if face_separates(a, f, b) {
            *cache = SepAxis::FaceA(f as u32);
            return true;
        }
    }
    for f in 0..b.shape.n_faces() {
        if face_separates(b, f, a) {
            *cache = SepAxis::FaceB(f as u32);
            return true;
        }
    }
    if let Some(n) = gjk_axis(a, b)
        && direction_separates(a, b, &n)
    {
        *cache = SepAxis::Direction(n.into());
        return true;
    }
    *cache = SepAxis::None;
    false
}

/// Whether the direction n (A's local frame) separates the pair: every vertex of A lies strictly below
/// every vertex of B along it. Branch-free passes over the vertices.
fn direction_separates(a: &Placed, b: &Placed, n: &Vector3<f64>) -> bool {
    let nw = a.rot * n;
    let nb = b.rot.tr_mul(&nw);
    let mut top_a = f64::NEG_INFINITY;
    for v in &a.shape.vertices {
        let s = n.dot(v);
        top_a = if s > top_a { s } else { top_a };
    }
    let mut bottom_b = f64::INFINITY;
    for v in &b.shape.vertices {
        let s = nb.dot(v);
        bottom_b = if s < bottom_b { s } else { bottom_b };
    }
    top_a + nw.dot(&a.pos) < bottom_b + nw.dot(&b.pos)
}

/// A polyhedron's vertices as a support map (its local frame).
struct Hull<'a>(&'a [Vector3<f64>]);

impl SupportMap for Hull<'_> {
    fn local_support_point(&self, dir: &Vector3<f64>) -> Point3<f64> {
        let mut best = (f64::NEG_INFINITY, Vector3::zeros());
        for v in self.0 {
            let s = v.dot(dir);
            if s > best.0 {
                best = (s, *v);
            }
        }
        Point3::from(best.1)
    }
}

/// The direction (A's local frame, unit, from A to B) of the closest points of two disjoint polyhedra by
/// GJK; `None` when GJK finds them intersecting.
fn gjk_axis(a: &Placed, b: &Placed) -> Option<Vector3<f64>> {
    let r_ab: Matrix3<f64> = a.rot.tr_mul(&b.rot);
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r_ab));
    let pos12 = Isometry::from_parts(a.rot.tr_mul(&(b.pos - a.pos)).into(), rot);
    let (ga, gb) = (Hull(&a.shape.vertices), Hull(&b.shape.vertices));
    let start = pos12.translation.vector;
    let mut simplex = VoronoiSimplex::new();
    simplex.reset(CSOPoint::from_shapes(&pos12, &ga, &gb, &start));
    match closest_points(&pos12, &ga, &gb, f64::MAX, true, &mut simplex) {
        GJKResult::ClosestPoints(_, _, n) => Some(n.into_inner()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ballast::generator::{random_rotation, unit_vector};
    use crate::ballast::random_hull::{HullSpec, random_hulls};
    use crate::contact::geometry::{Scratch, poly_poly};
    use crate::contact::overlap_search::offset_for_overlap;
    use rand::{Rng, SeedableRng};

    /// Pairs of random hulls pushed apart from first touch by 1e-6 to 1e-2 of their size along random
    /// directions. Wherever the test says "separated" the clipper must find no overlap (a separating plane
    /// is a proof, so there is no tolerance), and a cached axis must hold again at the same pose. Some of
    /// these pairs are separated along an edge–edge axis only: for them the face axes fail and the GJK
    /// direction must be what proves the separation (checked: such pairs occur, and are all found).
    #[test]
    fn separations_along_edges_are_found_by_gjk_and_are_sound() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(21);
        let shapes = random_hulls(&mut rng, &HullSpec::default(), 6).unwrap();
        let mut s = Scratch::default();
        let (mut by_direction, mut apart) = (0, 0);
        for it in 0..600 {
            let a = &shapes[rng.random_range(0..shapes.len())];
            let b = &shapes[rng.random_range(0..shapes.len())];
            let ra = random_rotation(&mut rng).to_rotation_matrix().into_inner();
            let rb = random_rotation(&mut rng).to_rotation_matrix().into_inner();
            let dir = unit_vector(&mut rng);
            // First touch: the smallest overlap the bisection resolves, then a gap beyond it.
            let touch = offset_for_overlap(a, b, ra, rb, dir, 1e-12);
            let gap = 10f64.powf(rng.random_range(-6.0..-2.0)) * a.radius;
            let pa = Placed {
                shape: a,
                pos: Vector3::new(0.2, 0.1, 0.3),
                rot: ra,
            };
            let pb = Placed {
                shape: b,
                pos: pa.pos + touch + dir * gap,
                rot: rb,
            };
            let mut cache = SepAxis::None;
            let sep = separated(&pa, &pb, &mut cache);
            let overlap = poly_poly(&pa, &pb, &mut s);
            if sep {
                assert!(overlap.is_none(), "it {it}: separated, yet overlapping");
                let mut again = cache;
                assert!(
                    separated(&pa, &pb, &mut again),
                    "it {it}: cached axis fails"
                );
                assert_eq!(again, cache, "it {it}");
                apart += 1;
                if matches!(cache, SepAxis::Direction(_)) {
                    by_direction += 1;
                }
            } else {
                assert!(
                    overlap.is_some(),
                    "it {it}: apart by {gap:e} m, not found separated"
                );
            }
        }
        eprintln!("{apart} pairs apart, {by_direction} of them along no face axis");
        assert!(by_direction > 0, "no edge–edge separation among {apart}");
    }
}
