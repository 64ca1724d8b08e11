//! Random ballast-like stones: intersections of random half-spaces (crushed, flat-faced, ~20 faces), stretched
//! to the requested elongation I/L and flatness S/I and scaled to a sieve size.
//!
//! Sieve size of a stone with principal extents L ≥ I ≥ S: d = √((I² + S²)/2), the side of the square hole its
//! I×S cross-section passes through diagonally.

use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::grading::Grading;
use crate::error::Result;
use crate::geom::{Placement, Polyhedron};

/// Number of random cutting planes per stone.
pub const PLANES: usize = 20;

/// A uniformly distributed unit vector (Marsaglia's method).
pub fn unit_vector<R: Rng>(rng: &mut R) -> Vector3<f64> {
    loop {
        let (a, b) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let s: f64 = a * a + b * b;
        if s < 1.0 && s > 0.0 {
            let r = 2.0 * (1.0 - s).sqrt();
            return Vector3::new(a * r, b * r, 1.0 - 2.0 * s);
        }
    }
}

/// A uniformly distributed rotation.
pub fn random_rotation<R: Rng>(rng: &mut R) -> UnitQuaternion<f64> {
    let axis = nalgebra::Unit::new_normalize(unit_vector(rng));
    // Uniform on SO(3): angle density (1 − cos θ)/π; by rejection.
    loop {
        let th = rng.random_range(0.0..std::f64::consts::PI);
        if rng.random::<f64>() * 2.0 <= 1.0 - th.cos() {
            return UnitQuaternion::from_axis_angle(&axis, th);
        }
    }
}

/// Sieve size (m) of a polyhedron from its principal extents.
pub fn sieve_size(p: &Polyhedron) -> f64 {
    let mut e: Vec<f64> = p.local_extents().iter().copied().collect();
    e.sort_by(|a, b| b.total_cmp(a));
    ((e[1] * e[1] + e[2] * e[2]) / 2.0).sqrt()
}

/// One random stone of sieve size `size` (m), elongation I/L and flatness S/I; returned in its principal frame
/// with the placement it was generated at (centroid at the origin).
pub fn random_stone<R: Rng>(
    rng: &mut R,
    size: f64,
    elongation: f64,
    flatness: f64,
) -> Result<(Polyhedron, Placement)> {
    // 20 random planes can leave a direction uncovered (unbounded) or a long spike: redraw until every vertex is
    // within 2.5 of the centre (the planes are at 0.8–1.0), which keeps the stone compact.
    let mut attempt = 0;
    let (p0, _) = loop {
        attempt += 1;
        let planes: Vec<(Vector3<f64>, f64)> = (0..PLANES)
            .map(|_| (unit_vector(rng), rng.random_range(0.8..1.0)))
            .collect();
        match Polyhedron::from_half_spaces(&planes, 4.0) {
            Ok((p, pl))
                if p.vertices
                    .iter()
                    .all(|v| (pl.rotation * v + pl.centroid).norm() < 2.5) =>
            {
                break (p, pl);
            }
            Ok(_) | Err(_) if attempt < 1000 => continue,
            Ok(_) => {
                return Err(crate::error::DemError::InvalidShape(
                    "no compact random stone in 1000 attempts".into(),
                ));
            }
            Err(e) => return Err(e),
        }
    };
    // Stretch along the principal axes of the raw cell so that its extents have exactly I/L = elongation and
    // S/I = flatness (the raw cells are nearly isometric, I/L ≈ S/I ≈ 0.9).
    let ext = p0.local_extents();
    let mut axes = [0usize, 1, 2];
    axes.sort_by(|&i, &j| ext[j].total_cmp(&ext[i]));
    let (l, i, sh) = (ext[axes[0]], ext[axes[1]], ext[axes[2]]);
    let mut stretch = Vector3::repeat(1.0);
    stretch[axes[1]] = elongation * l / i;
    stretch[axes[2]] = elongation * flatness * l / sh;
    let pts: Vec<Vector3<f64>> = p0
        .vertices
        .iter()
        .map(|v| v.component_mul(&stretch))
        .collect();
    let (p1, pl1) = Polyhedron::from_vertices(&pts)?;
    let s = size / sieve_size(&p1);
    Ok((
        p1.scaled(s),
        Placement {
            centroid: pl1.centroid * s,
            rotation: pl1.rotation,
        },
    ))
}

/// Parameters of a ballast sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoneSpec {
    pub grading: Grading,
    /// Mean elongation I/L and its half spread (uniform).
    pub elongation: f64,
    pub elongation_spread: f64,
    /// Mean flatness S/I and its half spread (uniform).
    pub flatness: f64,
    pub flatness_spread: f64,
}

impl Default for StoneSpec {
    fn default() -> Self {
        StoneSpec {
            grading: Grading::en13450_31_5_50(),
            elongation: 0.7,
            elongation_spread: 0.1,
            flatness: 0.65,
            flatness_spread: 0.1,
        }
    }
}

/// `count` stones drawn from `spec`.
pub fn random_stones<R: Rng>(
    rng: &mut R,
    spec: &StoneSpec,
    count: usize,
) -> Result<Vec<Polyhedron>> {
    (0..count)
        .map(|_| {
            let d = spec.grading.sample(rng);
            let e = (spec.elongation + rng.random_range(-1.0..=1.0) * spec.elongation_spread)
                .clamp(0.2, 1.0);
            let f = (spec.flatness + rng.random_range(-1.0..=1.0) * spec.flatness_spread)
                .clamp(0.2, 1.0);
            random_stone(rng, d, e, f).map(|(p, _)| p)
        })
        .collect()
}

/// Places stones without overlap on a cubic lattice of pitch 2·max radius inside the horizontal extent of
/// [lo, hi], layer above layer from lo.z up (the top may exceed hi.z), each randomly rotated; returns their
/// placements.
pub fn lattice_placements<R: Rng>(
    rng: &mut R,
    stones: &[Polyhedron],
    lo: Vector3<f64>,
    hi: Vector3<f64>,
) -> Vec<Placement> {
    let pitch = 2.0 * stones.iter().map(|p| p.radius).fold(0.0, f64::max) * 1.01;
    let nx = (((hi.x - lo.x) / pitch).floor() as usize).max(1);
    let ny = (((hi.y - lo.y) / pitch).floor() as usize).max(1);
    (0..stones.len())
        .map(|k| {
            let (i, j, l) = (k % nx, (k / nx) % ny, k / (nx * ny));
            let c = lo
                + Vector3::new(
                    (i as f64 + 0.5) * pitch,
                    (j as f64 + 0.5) * pitch,
                    (l as f64 + 0.5) * pitch,
                );
            Placement {
                centroid: c,
                rotation: random_rotation(rng),
            }
        })
        .collect()
}
