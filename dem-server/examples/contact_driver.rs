//! Driver for profiling and regression checks of the contact kernel.
//! `contact_driver bench N`: runs the benchmark's stone-pair contact N times (for callgrind).
//! `contact_driver check`: prints the bit patterns of many contacts (compare between revisions).

use dem::ballast::generator::{random_rotation, random_stone, unit_vector};
use dem::contact::geometry::{NormalRule, Placed, Scratch, poly_planes, poly_poly};
use dem::contact::overlap_search::ReferencePair;
use dem::geom::Polyhedron;
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use std::hint::black_box;

fn hash(h: &mut u64, x: f64) {
    *h = (*h ^ x.to_bits()).wrapping_mul(0x100000001b3);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("bench", |s| s.as_str());
    if mode == "bench" {
        let n: usize = args.get(2).map_or(100_000, |s| s.parse().unwrap());
        let pair = ReferencePair::new().unwrap();
        let (pa, pb) = pair.placed();
        let mut s = Scratch::default();
        let mut acc = 0.0;
        for _ in 0..n {
            if let Some(g) = poly_poly(black_box(&pa), black_box(&pb), &mut s) {
                acc += g.volume;
            }
        }
        println!("{acc:e}");
        return;
    }
    // check
    let mut rng = rand_pcg::Pcg64::seed_from_u64(17);
    let mut s = Scratch::default();
    let mut h = 0xcbf29ce484222325u64;
    let mut n_contacts = 0;
    let cube = Polyhedron::from_vertices(
        &(0..8)
            .map(|i| {
                Vector3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64) * 0.1
            })
            .collect::<Vec<_>>(),
    )
    .unwrap()
    .0;
    let mut shapes: Vec<Polyhedron> = (0..12)
        .map(|_| random_stone(&mut rng, 0.04, 0.7, 0.65).unwrap().0)
        .collect();
    shapes.push(cube.clone());
    shapes.push(cube.scaled(0.5));
    for it in 0..20000 {
        let ia = rng.random_range(0..shapes.len());
        let ib = rng.random_range(0..shapes.len());
        let (a, b) = (&shapes[ia], &shapes[ib]);
        let (ra, rb) = if it % 5 == 0 {
            (Matrix3::identity(), Matrix3::identity())
        } else {
            (
                random_rotation(&mut rng).to_rotation_matrix().into_inner(),
                random_rotation(&mut rng).to_rotation_matrix().into_inner(),
            )
        };
        let dir = if it % 7 == 0 {
            Vector3::z()
        } else {
            unit_vector(&mut rng)
        };
        let u: f64 = rng.random_range(0.0..1.0);
        let dist = if it % 3 == 0 { u } else { 0.4 + 0.6 * u } * (a.radius + b.radius);
        let pos = Vector3::new(rng.random_range(-1.0..1.0), 0.2, 0.3);
        let pa = Placed {
            shape: a,
            pos,
            rot: ra,
        };
        let pb = Placed {
            shape: b,
            pos: pos + dir * dist,
            rot: rb,
        };
        match poly_poly(&pa, &pb, &mut s) {
            Some(g) => {
                n_contacts += 1;
                hash(&mut h, g.volume);
                hash(&mut h, g.area);
                for k in 0..3 {
                    hash(&mut h, g.centroid[k]);
                    hash(&mut h, g.normal[k]);
                }
            }
            None => hash(&mut h, 1.0),
        }
        // wall
        let n = unit_vector(&mut rng);
        let d = n.dot(&pos) + rng.random_range(-1.0..1.0) * a.radius;
        let planes = [(n, d)];
        let rule = if it % 2 == 0 {
            NormalRule::Fixed
        } else {
            NormalRule::VisibleEdges
        };
        match poly_planes(&pa, &planes, pos + n * a.radius * 2.0, rule, n, &mut s) {
            Some(g) => {
                n_contacts += 1;
                hash(&mut h, g.volume);
                hash(&mut h, g.area);
                for k in 0..3 {
                    hash(&mut h, g.centroid[k]);
                    hash(&mut h, g.normal[k]);
                }
            }
            None => hash(&mut h, 2.0),
        }
    }
    println!("contacts {n_contacts} hash {h:016x}");
}
