//! Third-party-like stones: convex hulls of random points on an ellipsoid.
//!
//! These stones are built the way another code or a scanned-stone library would hand them over: a raw
//! vertex list, triangulated faces, nothing coplanar to merge (36–56 triangles for 20–30 points). They are
//! not cut by our own half-space generator ([`super::generator`]), so benchmarks and validation on them
//! show what stones from elsewhere cost.
//!
//! A stone of size L has its points at (L/2)·(1, 0.8, 0.6)ᵢ·uᵢ with u uniform on the unit sphere, i.e.
//! on an ellipsoid of axes L : 0.8 L : 0.6 L (L is the longest axis of the ellipsoid, not the sieve
//! size). The hull is returned in its principal frame.

use nalgebra::Vector3;
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::generator::unit_vector;
use crate::error::{DemError, Result};
use crate::geom::Polyhedron;

/// Parameters of a sample of random-hull stones.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HullSpec {
    /// Smallest and largest ellipsoid length L (m), drawn uniformly.
    pub size: (f64, f64),
    /// Smallest and largest number of points per stone (inclusive), drawn uniformly.
    pub points: (usize, usize),
    /// Ellipsoid axes relative to L (longest first).
    pub axes: [f64; 3],
}

impl Default for HullSpec {
    /// 20–30 points on ellipsoids 1 : 0.8 : 0.6 of length 31.5–50 mm.
    fn default() -> Self {
        HullSpec {
            size: (0.0315, 0.050),
            points: (20, 30),
            axes: [1.0, 0.8, 0.6],
        }
    }
}

/// The points of one stone of ellipsoid length `size` (m) and `n` points, centred at the origin.
pub fn hull_points<R: Rng>(rng: &mut R, size: f64, n: usize, axes: [f64; 3]) -> Vec<Vector3<f64>> {
    let half = 0.5 * size;
    (0..n)
        .map(|_| {
            let u = unit_vector(rng);
            Vector3::new(
                half * axes[0] * u.x,
                half * axes[1] * u.y,
                half * axes[2] * u.z,
            )
        })
        .collect()
}

/// `count` stones drawn from `spec`, each the convex hull of its points in its principal frame.
///
/// Point sets whose hull is degenerate (possible only for a handful of nearly coplanar points) are
/// redrawn, at most 100 times per stone.
pub fn random_hulls<R: Rng>(rng: &mut R, spec: &HullSpec, count: usize) -> Result<Vec<Polyhedron>> {
    let (lo, hi) = spec.size;
    if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
        return Err(DemError::Config(format!(
            "random hulls: size range {lo}..{hi} m is not 0 < min <= max"
        )));
    }
    if spec.points.0 < 4 || spec.points.1 < spec.points.0 {
        return Err(DemError::Config(format!(
            "random hulls: point count {}..{} is not 4 <= min <= max",
            spec.points.0, spec.points.1
        )));
    }
    (0..count)
        .map(|_| {
            let size = rng.random_range(lo..=hi);
            let n = rng.random_range(spec.points.0..=spec.points.1);
            let mut last = None;
            for _ in 0..100 {
                match Polyhedron::from_vertices(&hull_points(rng, size, n, spec.axes)) {
                    Ok((p, _)) => return Ok(p),
                    Err(e) => last = Some(e),
                }
            }
            Err(last.unwrap_or_else(|| DemError::InvalidShape("random hull failed".into())))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The hulls are what the module promises: 36–56 triangular faces for 20–30 points (a hull of n
    /// points in general position on a convex surface has all n as vertices and 2n − 4 triangles),
    /// extents within the ellipsoid's, and the same stones for the same seed.
    #[test]
    fn hulls_are_triangulated_and_seeded() {
        let spec = HullSpec::default();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let stones = random_hulls(&mut rng, &spec, 50).unwrap();
        for p in &stones {
            let f = p.n_faces();
            assert!((36..=56).contains(&f), "{f} faces");
            assert!((0..f).all(|k| p.face_range(k).len() == 3));
            assert_eq!(f, 2 * p.vertices.len() - 4);
            // Longest principal extent at most the ellipsoid's longest axis (round-off aside).
            let e = p.local_extents();
            assert!(e.max() <= spec.size.1 * (1.0 + 1e-12), "{e}");
        }
        let mut again = rand_pcg::Pcg64::seed_from_u64(7);
        let same = random_hulls(&mut again, &spec, 50).unwrap();
        assert!(
            stones
                .iter()
                .zip(&same)
                .all(|(a, b)| a.vertices == b.vertices)
        );
    }
}
