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

/// A stone already in the heap (or a fixed obstacle): its shape's index in [`Heap`]'s list, pose and box.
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

/// Whether a resting place is acceptable: given the stone's shape (principal frame), its rotation and its
/// centroid (m, world frame).
pub type Accept<'a> = dyn Fn(&Polyhedron, &Matrix3<f64>, &Vector3<f64>) -> bool + 'a;

/// A heap being rained into the box [lo, hi] (m): floor at lo.z, side walls at the x and y bounds, no lid.
/// Stones are dropped one at a time onto what lies there already (stones dropped before, and fixed obstacles
/// such as a sleeper's surface or a settled bed); no two ever overlap.
pub struct Heap {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    clearance: f64,
    columns: Columns,
    shapes: Vec<Polyhedron>,
    laid: Vec<Laid>,
    scratch: Scratch,
    near: Vec<u32>,
}

impl Heap {
    /// An empty heap in [lo, hi] (m) for stones no larger than `r_max` (m, circumscribed radius); every stone
    /// keeps `clearance` (m) from the walls and ends `clearance` above where it would first touch.
    pub fn new(lo: Vector3<f64>, hi: Vector3<f64>, r_max: f64, clearance: f64) -> Heap {
        let cell = (2.0 * r_max).max(1e-9);
        let nx = (((hi.x - lo.x) / cell).ceil() as usize).max(1);
        let ny = (((hi.y - lo.y) / cell).ceil() as usize).max(1);
        Heap {
            lo,
            hi,
            clearance,
            columns: Columns {
                x0: lo.x,
                y0: lo.y,
                cell,
                nx,
                ny,
                cells: vec![Vec::new(); nx * ny],
            },
            shapes: Vec::new(),
            laid: Vec::new(),
            scratch: Scratch::default(),
            near: Vec::new(),
        }
    }

    /// Adds a body that later drops rest on: `shape` (principal frame) at centroid `pos` (m) turned by `rot`.
    pub fn add_fixed(&mut self, shape: Polyhedron, pos: Vector3<f64>, rot: Matrix3<f64>) {
        let (emin, emax) = extents(&shape, &rot);
        let l = Laid {
            shape: self.shapes.len(),
            pos,
            rot,
            lo: pos + emin,
            hi: pos + emax,
        };
        self.columns.insert(self.laid.len() as u32, &l.lo, &l.hi);
        self.laid.push(l);
        self.shapes.push(shape);
    }

    /// Drops `shape` (stone number `k`, for messages) `tries` times, each lying flat at a random heading and a
    /// random horizontal position, lowered until it would touch the floor or a body already there; of the
    /// resting places that `accept(shape, rotation, centroid)` takes, the lowest is kept: the stone joins the
    /// heap there and its placement is returned. None when `accept` refused them all. Fails if the stone is
    /// wider than the box.
    pub fn drop_stone<R: Rng>(
        &mut self,
        rng: &mut R,
        k: usize,
        shape: &Polyhedron,
        tries: usize,
        accept: &Accept,
    ) -> Result<Option<Placement>> {
        let (lo, hi, clearance) = (self.lo, self.hi, self.clearance);
        let mut best: Option<(Placement, Matrix3<f64>)> = None;
        for _ in 0..tries {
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
            self.columns
                .near(&(at(0.0) + emin), &(at(0.0) + emax), &mut self.near);
            let (laid, shapes, near) = (&self.laid, &self.shapes, &self.near);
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
                            shape: &shapes[o.shape],
                            pos: o.pos,
                            rot: o.rot,
                        };
                        poly_poly(&me, &other, scratch).is_none()
                    }
                })
            };
            let scratch = &mut self.scratch;
            let z = if free(floor, scratch) {
                floor
            } else {
                let (mut blocked, mut open) = (floor, above);
                for _ in 0..BISECTIONS {
                    let mid = 0.5 * (blocked + open);
                    if free(mid, scratch) {
                        open = mid;
                    } else {
                        blocked = mid;
                    }
                }
                let lifted = open + clearance;
                if free(lifted, scratch) { lifted } else { open }
            };
            if best.as_ref().is_none_or(|(p, _)| z < p.centroid.z) && accept(shape, &rot, &at(z)) {
                best = Some((
                    Placement {
                        centroid: at(z),
                        rotation: q,
                    },
                    rot,
                ));
            }
        }
        Ok(best.map(|(place, rot)| {
            self.add_fixed(shape.clone(), place.centroid, rot);
            place
        }))
    }
}

/// Placements of `stones` rained one after the other into the box [lo, hi] (m; floor at lo.z, side walls at the
/// x and y bounds; the heap may rise above hi.z), each the lowest of [`TRIES`] drops (see [`Heap`]). Each stone
/// keeps `clearance` (m) from the walls and ends `clearance` above where it would first touch. Fails if a stone
/// is wider than the box.
pub fn rain_placements<R: Rng>(
    rng: &mut R,
    stones: &[Polyhedron],
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    clearance: f64,
) -> Result<Vec<Placement>> {
    let r_max = stones.iter().map(|p| p.radius).fold(0.0, f64::max);
    let mut heap = Heap::new(lo, hi, r_max, clearance);
    let mut out = Vec::with_capacity(stones.len());
    for (k, shape) in stones.iter().enumerate() {
        let Some(place) = heap.drop_stone(rng, k, shape, TRIES, &|_, _, _| true)? else {
            unreachable!("TRIES > 0 and every drop accepted")
        };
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

    /// Stones rained around a fixed obstacle (a 0.1 m cube on the floor, as a sleeper's surface is to the
    /// bay's crib) never overlap it or each other, and every placement is one the acceptance test took
    /// (here: centroid below 0.12 m and not over the cube). Exact narrow phase, no tolerance.
    #[test]
    fn drops_respect_fixed_obstacles_and_the_acceptance_test() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let stones = random_stones(&mut rng, &StoneSpec::default(), 250).unwrap();
        let r_max = stones.iter().map(|p| p.radius).fold(0.0, f64::max);
        let (lo, hi) = (Vector3::zeros(), Vector3::new(0.4, 0.3, 1.0));
        let mut heap = Heap::new(lo, hi, r_max, 1e-4);
        let corners: Vec<Vector3<f64>> = (0..8)
            .map(|k| Vector3::new((k & 1) as f64, ((k >> 1) & 1) as f64, (k >> 2) as f64) * 0.1)
            .collect();
        let (cube, at) = Polyhedron::from_vertices(&corners).unwrap();
        let cube_pos = at.centroid + Vector3::new(0.15, 0.1, 0.0);
        let cube_rot = at.rotation.to_rotation_matrix().into_inner();
        heap.add_fixed(cube.clone(), cube_pos, cube_rot);
        let over_cube =
            |c: &Vector3<f64>| (0.15..=0.25).contains(&c.x) && (0.1..=0.2).contains(&c.y);
        let accept =
            |_: &Polyhedron, _: &Matrix3<f64>, c: &Vector3<f64>| c.z <= 0.12 && !over_cube(c);
        let mut placed = Vec::new();
        let mut refused = 0;
        for (k, s) in stones.iter().enumerate() {
            match heap.drop_stone(&mut rng, k, s, TRIES, &accept).unwrap() {
                Some(p) => placed.push((s, p)),
                None => refused += 1,
            }
        }
        assert!(placed.len() > 20, "only {} placed", placed.len());
        assert!(
            refused > 0,
            "the layer never filled: the acceptance test was not exercised"
        );
        let mut scratch = Scratch::default();
        let cube_placed = Placed {
            shape: &cube,
            pos: cube_pos,
            rot: cube_rot,
        };
        fn as_placed<'a>((s, p): &(&'a Polyhedron, Placement)) -> Placed<'a> {
            Placed {
                shape: s,
                pos: p.centroid,
                rot: p.rotation.to_rotation_matrix().into_inner(),
            }
        }
        for (i, a) in placed.iter().enumerate() {
            assert!(accept(a.0, &Matrix3::identity(), &a.1.centroid));
            assert!(
                poly_poly(&as_placed(a), &cube_placed, &mut scratch).is_none(),
                "{i} overlaps the cube"
            );
            for b in &placed[..i] {
                assert!(poly_poly(&as_placed(a), &as_placed(b), &mut scratch).is_none());
            }
        }
    }
}
