//! Broad phase: sweep-and-prune on x over axis-aligned boxes enlarged by a margin.
//!
//! Boxes are enlarged by `margin` on every side, so the pair list stays complete until some item has moved by
//! more than margin/2 since the last build (two items approaching each other close at most the gap 2·margin/2).
//! Output is sorted, hence independent of thread count and of the sort's tie order.

use nalgebra::Vector3;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug)]
pub struct Aabb {
    pub lo: Vector3<f64>,
    pub hi: Vector3<f64>,
}

impl Aabb {
    /// Box of a point set.
    pub fn of_points(pts: impl Iterator<Item = Vector3<f64>>) -> Aabb {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in pts {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        Aabb { lo, hi }
    }

    /// The box grown by m on every side.
    pub fn grown(&self, m: f64) -> Aabb {
        Aabb {
            lo: self.lo.add_scalar(-m),
            hi: self.hi.add_scalar(m),
        }
    }

    #[inline]
    fn overlaps_yz(&self, o: &Aabb) -> bool {
        self.lo.y <= o.hi.y && o.lo.y <= self.hi.y && self.lo.z <= o.hi.z && o.lo.z <= self.hi.z
    }
}

/// Pairs (i, j), i < j, of overlapping boxes, skipping pairs for which `skip(i, j)` is true. Sorted.
pub fn sweep_and_prune(
    boxes: &[Aabb],
    skip: impl Fn(usize, usize) -> bool,
    order: &mut Vec<u32>,
) -> Vec<(u32, u32)> {
    order.clear();
    order.extend(0..boxes.len() as u32);
    order.sort_unstable_by(|&a, &b| {
        boxes[a as usize]
            .lo
            .x
            .total_cmp(&boxes[b as usize].lo.x)
            .then(a.cmp(&b))
    });
    let mut pairs = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        let bi = &boxes[i as usize];
        for &j in &order[k + 1..] {
            let bj = &boxes[j as usize];
            if bj.lo.x > bi.hi.x {
                break;
            }
            if bi.overlaps_yz(bj) {
                let (a, b) = if i < j { (i, j) } else { (j, i) };
                if !skip(a as usize, b as usize) {
                    pairs.push((a, b));
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs
}
