//! Geometric "rain" packing: each stone, lying flat at a random heading, is lowered at a random horizontal position into a box
//! until it would touch the floor or a stone placed before it. No dynamics, no overlap: the result is a loose,
//! gap-free heap (solid fraction ≈ 0.4) that a short damped settling run turns into a bed at rest, far quicker
//! than letting stones fall from a lattice several bed heights tall.
//!
//! The resting height of one drop is found by bisection between a height where the stone overlaps something
//! and one above every neighbour; of [`TRIES`] random drops per stone the lowest is kept, which fills hollows.

use nalgebra::{Matrix3, Vector3};
use rand::Rng;

use crate::contact::geometry::{Placed, Scratch, poly_poly};
use crate::error::{DemError, Result};
use crate::geom::{Placement, Polyhedron};
use nalgebra::UnitQuaternion;

/// Random drop positions tried per stone; the lowest resting place wins.
pub const TRIES: usize = 6;
/// Bisection steps of the resting height (the bracket shrinks 2^-BISECTIONS).
const BISECTIONS: usize = 24;

/// A stone already in the heap.
struct Laid {
    shape: usize,
    pos: Vector3<f64>,
    rot: Matrix3<f64>,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
}

/// Columns of a horizontal grid listing the laid stones whose bounding box reaches into each cell.
struct Columns {
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

impl Columns {
    fn range(&self, lo: f64, hi: f64, o: f64, n: usize) -> std::ops::RangeInclusive<usize> {
        let a = (((lo - o) / self.cell).floor().max(0.0) as usize).min(n - 1);
        let b = (((hi - o) / self.cell).floor().max(0.0) as usize).min(n - 1);
        a..=b
    }

    /// Indices of the laid stones whose columns meet the horizontal rectangle [lo, hi] (sorted, unique).
    fn near(&self, lo: &Vector3<f64>, hi: &Vector3<f64>, out: &mut Vec<u32>) {
        out.clear();
        for i in self.range(lo.x, hi.x, self.x0, self.nx) {
            for j in self.range(lo.y, hi.y, self.y0, self.ny) {
                out.extend_from_slice(&self.cells[i * self.ny + j]);
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    fn insert(&mut self, k: u32, lo: &Vector3<f64>, hi: &Vector3<f64>) {
        for i in self.range(lo.x, hi.x, self.x0, self.nx) {
            for j in self.range(lo.y, hi.y, self.y0, self.ny) {
                self.cells[i * self.ny + j].push(k);
            }
        }
    }
}

/// Placements of `stones` rained one after the other into the box [lo, hi] (m; floor at lo.z, side walls at the
/// x and y bounds; the heap may rise above hi.z). Each stone keeps `clearance` (m) from the walls and ends
/// `clearance` above where it would first touch. Fails if a stone is wider than the box.
pub fn rain_placements<R: Rng>(
    rng: &mut R,
    stones: &[Polyhedron],
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    clearance: f64,
) -> Result<Vec<Placement>> {
    let r_max = stones.iter().map(|p| p.radius).fold(0.0, f64::max);
    let cell = (2.0 * r_max).max(1e-9);
    let nx = (((hi.x - lo.x) / cell).ceil() as usize).max(1);
    let ny = (((hi.y - lo.y) / cell).ceil() as usize).max(1);
    let mut columns = Columns {
        x0: lo.x,
        y0: lo.y,
        cell,
        nx,
        ny,
        cells: vec![Vec::new(); nx * ny],
    };
    let mut laid: Vec<Laid> = Vec::with_capacity(stones.len());
    let mut out = Vec::with_capacity(stones.len());
    let mut scratch = Scratch::default();
    let mut near = Vec::new();
    for (k, shape) in stones.iter().enumerate() {
        let mut best: Option<(Placement, Laid)> = None;
        for _ in 0..TRIES {
            let q = lying_rotation(rng);
            let rot = q.to_rotation_matrix().into_inner();
            let (emin, emax) = extents(shape, &rot);
            let (xa, xb) = (lo.x - emin.x + clearance, hi.x - emax.x - clearance);
            let (ya, yb) = (lo.y - emin.y + clearance, hi.y - emax.y - clearance);
            if !(xa <= xb && ya <= yb) {
                return Err(DemError::Config(format!(
                    "[dem.ballast] stone {k} ({:.1} mm across) does not fit between the container's walls",
                    2000.0 * shape.radius
                )));
            }
            let (x, y) = (rng.random_range(xa..=xb), rng.random_range(ya..=yb));
            let at = |z: f64| Vector3::new(x, y, z);
            let floor = lo.z - emin.z + clearance;
            columns.near(&(at(0.0) + emin), &(at(0.0) + emax), &mut near);
            let top = near
                .iter()
                .map(|&j| laid[j as usize].hi.z)
                .fold(f64::NEG_INFINITY, f64::max);
            let above = (top - emin.z + clearance).max(floor);
            let free = |z: f64, scratch: &mut Scratch| {
                let (plo, phi) = (at(z) + emin, at(z) + emax);
                let me = Placed {
                    shape,
                    pos: at(z),
                    rot,
                };
                near.iter().all(|&j| {
                    let o = &laid[j as usize];
                    let boxes_apart = (0..3).any(|c| plo[c] > o.hi[c] || phi[c] < o.lo[c]);
                    boxes_apart || {
                        let other = Placed {
                            shape: &stones[o.shape],
                            pos: o.pos,
                            rot: o.rot,
                        };
                        poly_poly(&me, &other, scratch).is_none()
                    }
                })
            };
            let z = if free(floor, &mut scratch) {
                floor
            } else {
                let (mut blocked, mut open) = (floor, above);
                for _ in 0..BISECTIONS {
                    let mid = 0.5 * (blocked + open);
                    if free(mid, &mut scratch) {
                        open = mid;
                    } else {
                        blocked = mid;
                    }
                }
                let lifted = open + clearance;
                if free(lifted, &mut scratch) {
                    lifted
                } else {
                    open
                }
            };
            if best.as_ref().is_none_or(|(p, _)| z < p.centroid.z) {
                let place = Placement {
                    centroid: at(z),
                    rotation: q,
                };
                let l = Laid {
                    shape: k,
                    pos: place.centroid,
                    rot,
                    lo: at(z) + emin,
                    hi: at(z) + emax,
                };
                best = Some((place, l));
            }
        }
        let Some((place, l)) = best else {
            unreachable!("TRIES > 0")
        };
        columns.insert(k as u32, &l.lo, &l.hi);
        laid.push(l);
        out.push(place);
    }
    Ok(out)
}

/// A random orientation of a stone lying flat: its shortest principal axis (largest moment of inertia, local z)
/// vertical, either way up, turned by a random angle about the vertical. Stones poured onto a heap come to rest
/// mostly like this; a randomly tilted stone perched on one vertex would topple and set the heap sliding.
fn lying_rotation<R: Rng>(rng: &mut R) -> UnitQuaternion<f64> {
    let yaw = UnitQuaternion::from_axis_angle(
        &Vector3::z_axis(),
        rng.random_range(0.0..std::f64::consts::TAU),
    );
    if rng.random_bool(0.5) {
        yaw * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    } else {
        yaw
    }
}

/// Lower and upper corners (relative to the centroid, m) of the stone's bounding box when rotated by `rot`.
fn extents(shape: &Polyhedron, rot: &Matrix3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    shape.vertices.iter().map(|v| rot * v).fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(a, b), p| (a.inf(&p), b.sup(&p)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ballast::generator::{StoneSpec, random_stones};
    use rand::SeedableRng;

    /// The heap has no overlap between any two stones (the packing's one guarantee, checked with the exact
    /// narrow phase), every stone is inside the walls, and the heap is denser than the lattice
    /// (pitch 2·r_max, solid fraction ≈ V/(8 r_max³) ≈ 0.1 for these stones): below 2/3 of the lattice's height.
    #[test]
    fn rained_heap_has_no_overlap_and_stays_inside() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let stones = random_stones(&mut rng, &StoneSpec::default(), 120).unwrap();
        let (lo, hi) = (Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.4, 0.25, 1.0));
        let places = rain_placements(&mut rng, &stones, lo, hi, 1e-4).unwrap();
        let rots: Vec<Matrix3<f64>> = places
            .iter()
            .map(|p| p.rotation.to_rotation_matrix().into_inner())
            .collect();
        let mut scratch = Scratch::default();
        let mut top = f64::NEG_INFINITY;
        for i in 0..stones.len() {
            let (emin, emax) = extents(&stones[i], &rots[i]);
            let (a, b) = (places[i].centroid + emin, places[i].centroid + emax);
            assert!(a.x >= lo.x && a.y >= lo.y && a.z >= lo.z && b.x <= hi.x && b.y <= hi.y);
            top = top.max(b.z);
            for j in 0..i {
                let pi = Placed {
                    shape: &stones[i],
                    pos: places[i].centroid,
                    rot: rots[i],
                };
                let pj = Placed {
                    shape: &stones[j],
                    pos: places[j].centroid,
                    rot: rots[j],
                };
                assert!(
                    poly_poly(&pi, &pj, &mut scratch).is_none(),
                    "{i} overlaps {j}"
                );
            }
        }
        let r_max = stones.iter().map(|p| p.radius).fold(0.0, f64::max);
        let pitch = 2.0 * r_max * 1.01;
        let per_layer = ((0.4 / pitch).floor() * (0.25 / pitch).floor()).max(1.0);
        let lattice_height = (120.0 / per_layer).ceil() * pitch;
        assert!(
            top < 2.0 / 3.0 * lattice_height,
            "heap {top} m vs lattice {lattice_height} m"
        );
    }
}
