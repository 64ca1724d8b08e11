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

/// Two ballast-like stones (nominal size 40 mm, I/L 0.7, S/I 0.65, seed 5) in random
/// orientations, placed with a 2 % overlap: the reference pair of the contact benchmark and the
/// profiling driver, so both measure exactly the same contact.
pub struct ReferencePair {
    pub a: Polyhedron,
    pub b: Polyhedron,
    pub rot_a: Matrix3<f64>,
    pub rot_b: Matrix3<f64>,
    /// Centroid positions (m, world frame).
    pub pos_a: Vector3<f64>,
    pub pos_b: Vector3<f64>,
}

impl ReferencePair {
    /// Builds the pair (deterministic).
    pub fn new() -> crate::Result<ReferencePair> {
        use crate::ballast::generator::random_stone;
        use rand::SeedableRng;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let (a, _) = random_stone(&mut rng, 0.04, 0.7, 0.65)?;
        let (b, _) = random_stone(&mut rng, 0.04, 0.7, 0.65)?;
        Ok(Self::placed_at_2_percent(a, b, &mut rng))
    }

    /// Two third-party-like stones (convex hulls of 27 random points on ellipsoids of length 45 mm,
    /// so 50 triangular faces each; [`crate::ballast::random_hull`], seed 5) in random orientations,
    /// placed with a 2 % overlap along the same direction as [`ReferencePair::new`].
    pub fn random_hulls() -> crate::Result<ReferencePair> {
        use crate::ballast::random_hull::{HullSpec, random_hulls};
        use rand::SeedableRng;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let spec = HullSpec {
            size: (0.045, 0.045),
            points: (27, 27),
            ..HullSpec::default()
        };
        let mut two = random_hulls(&mut rng, &spec, 2)?;
        let b = two
            .pop()
            .ok_or_else(|| crate::DemError::InvalidShape("no hull".into()))?;
        let a = two
            .pop()
            .ok_or_else(|| crate::DemError::InvalidShape("no hull".into()))?;
        Ok(Self::placed_at_2_percent(a, b, &mut rng))
    }

    fn placed_at_2_percent(
        a: Polyhedron,
        b: Polyhedron,
        rng: &mut rand_pcg::Pcg64,
    ) -> ReferencePair {
        use crate::ballast::generator::random_rotation;
        let rot_a = random_rotation(rng).to_rotation_matrix().into_inner();
        let rot_b = random_rotation(rng).to_rotation_matrix().into_inner();
        let dir = Vector3::new(0.3, 0.5, 0.8).normalize();
        let off = offset_for_overlap(&a, &b, rot_a, rot_b, dir, 0.02);
        let pos_a = Vector3::new(0.1, 0.2, 0.3);
        ReferencePair {
            pos_b: pos_a + off,
            a,
            b,
            rot_a,
            rot_b,
            pos_a,
        }
    }

    /// The two stones as placed bodies.
    pub fn placed(&self) -> (Placed<'_>, Placed<'_>) {
        (
            Placed {
                shape: &self.a,
                pos: self.pos_a,
                rot: self.rot_a,
            },
            Placed {
                shape: &self.b,
                pos: self.pos_b,
                rot: self.rot_b,
            },
        )
    }
}
