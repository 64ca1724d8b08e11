//! Driver for profiling and regression checks of the contact kernel.
//! `contact_driver bench N`: runs the benchmark's stone-pair contact N times (for callgrind).
//! `contact_driver check`: prints the bit patterns of many contacts (compare between revisions).
//! `contact_driver dump FILE`: writes those contacts (volume, area, centroid, normal) to FILE.
//! `contact_driver compare FILE`: compares this build's contacts with a dump of another revision:
//!   the same contacts found, volume within 1e-12 of itself plus a layer of the snapping tolerance
//!   (SNAP_REL·r) over its projected area, centroid within 1e-12 of the stone's size, normal within 1e-12 where the
//!   visible-edge fit is well conditioned: overlaps above 1e-4 of the smaller stone (5 % of its size;
//!   round-off in the vertices, ~1e-16 of the stone, grows by size/overlap in the fit) and below half of
//!   it (a nearly enclosed stone has visible edges along a sliver only); prints the worst.

use dem::ballast::generator::{random_rotation, random_stone, unit_vector};
use dem::contact::geometry::{NormalRule, Placed, SNAP_REL, Scratch, poly_planes, poly_poly};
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
    let dump_path =
        (mode == "dump" || mode == "compare").then(|| args.get(2).cloned().unwrap_or_default());
    let mut rows: Vec<[f64; 9]> = Vec::new();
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
    // Stones we did not design: random hulls with 36–56 triangles.
    shapes.extend(
        dem::ballast::random_hull::random_hulls(
            &mut rng,
            &dem::ballast::random_hull::HullSpec::default(),
            6,
        )
        .unwrap(),
    );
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
        let vmin = a.volume.min(b.volume);
        let r = a.radius;
        let row = |g: &Option<dem::contact::ContactGeom>| match g {
            Some(g) => [
                g.volume,
                g.area,
                g.centroid.x - pos.x,
                g.centroid.y - pos.y,
                g.centroid.z - pos.z,
                g.normal.x,
                g.normal.y,
                g.normal.z,
                vmin.min(r * r * r),
            ],
            None => [f64::NAN; 9],
        };
        let gp = poly_poly(&pa, &pb, &mut s);
        rows.push(row(&gp));
        match gp {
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
        let gw = poly_planes(&pa, &planes, pos + n * a.radius * 2.0, rule, n, &mut s);
        rows.push(row(&gw));
        match gw {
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
    match (mode, dump_path) {
        ("dump", Some(p)) => {
            let text: String = rows
                .iter()
                .map(|r| {
                    r.iter()
                        .map(|x| format!("{:016x}", x.to_bits()))
                        .collect::<Vec<_>>()
                        .join(" ")
                        + "\n"
                })
                .collect();
            std::fs::write(&p, text).expect("cannot write the dump");
        }
        ("compare", Some(p)) => compare(
            &rows,
            &std::fs::read_to_string(&p).expect("cannot read the dump"),
        ),
        _ => {}
    }
}

/// See the module comment for the tolerances.
fn compare(rows: &[[f64; 9]], text: &str) {
    let theirs: Vec<Vec<f64>> = text
        .lines()
        .map(|l| {
            l.split(' ')
                .map(|w| f64::from_bits(u64::from_str_radix(w, 16).expect("bad dump")))
                .collect()
        })
        .collect();
    assert_eq!(
        theirs.len(),
        rows.len(),
        "the dump holds another set of contacts"
    );
    let (mut only_one, mut worst_v, mut worst_c, mut worst_n, mut n) =
        (0, 0.0f64, 0.0f64, 0.0f64, 0);
    for (m, t) in rows.iter().zip(&theirs) {
        match (m[0].is_nan(), t[0].is_nan()) {
            (true, true) => continue,
            (false, false) => {}
            _ => {
                only_one += 1;
                println!(
                    "found by one revision only: volume {:e} vs {:e} (of {:e})",
                    m[0], t[0], m[8]
                );
                continue;
            }
        }
        n += 1;
        let scale = m[8];
        let big = t[0] > 1e-4 * scale;
        let size = scale.cbrt();
        let dc =
            ((m[2] - t[2]).powi(2) + (m[3] - t[3]).powi(2) + (m[4] - t[4]).powi(2)).sqrt() / size;
        let dn = ((m[5] - t[5]).powi(2) + (m[6] - t[6]).powi(2) + (m[7] - t[7]).powi(2)).sqrt();
        // Round-off, and the snapping: a vertex within SNAP_REL·r of a plane is moved onto it, and which
        // ones are depends on the order of the cuts, so the volume may move by a layer that thin over
        // the overlap's projected area (r ≈ size).
        let tol_v = 1e-12 * t[0] + SNAP_REL * size * t[1];
        worst_v = worst_v.max((m[0] - t[0]).abs() / tol_v);
        worst_c = worst_c.max(dc);
        if big && t[0] < 0.5 * scale {
            worst_n = worst_n.max(dn);
        }
    }
    println!(
        "{n} contacts in both, {only_one} in one only; worst volume difference {worst_v:.2e} of its tolerance, centroid {worst_c:.2e} of the size, normal {worst_n:.2e}"
    );
    let ok = only_one == 0 && worst_v <= 1.0 && worst_c <= 1e-12 && worst_n <= 1e-12;
    println!(
        "{}",
        if ok {
            "same to round-off"
        } else {
            "DIFFERENT beyond 1e-12"
        }
    );
    if !ok {
        std::process::exit(1);
    }
}
