//! (a) One contact between two ~20-face ballast stones (intersection, volume, centroid, normal); a face-face
//! cube pair and a separated (SAT-rejected) stone pair are measured in the same run as baselines.

use criterion::{Criterion, criterion_group, criterion_main};
use dem::ballast::generator::{random_rotation, random_stone};
use dem::contact::geometry::{Placed, Scratch, poly_poly};
use dem::contact::overlap_search::offset_for_overlap;
use dem::contact::sat::{SepAxis, separated};
use dem::geom::Polyhedron;
use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use std::hint::black_box;

/// The benchmark's placement: B offset along a fixed oblique direction for an overlap of `frac`
/// of the smaller volume.
fn overlapping_pair(
    a: &Polyhedron,
    b: &Polyhedron,
    ra: Matrix3<f64>,
    rb: Matrix3<f64>,
    frac: f64,
) -> Vector3<f64> {
    offset_for_overlap(a, b, ra, rb, Vector3::new(0.3, 0.5, 0.8).normalize(), frac)
}

fn bench(c: &mut Criterion) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let (a, _) = random_stone(&mut rng, 0.04, 0.7, 0.65).unwrap();
    let (b, _) = random_stone(&mut rng, 0.04, 0.7, 0.65).unwrap();
    eprintln!(
        "stones: {} and {} faces, {} and {} vertices",
        a.n_faces(),
        b.n_faces(),
        a.vertices.len(),
        b.vertices.len()
    );
    let ra = random_rotation(&mut rng).to_rotation_matrix().into_inner();
    let rb = random_rotation(&mut rng).to_rotation_matrix().into_inner();
    let off = overlapping_pair(&a, &b, ra, rb, 0.02);
    let pa = Placed {
        shape: &a,
        pos: Vector3::new(0.1, 0.2, 0.3),
        rot: ra,
    };
    let pb = Placed {
        shape: &b,
        pos: Vector3::new(0.1, 0.2, 0.3) + off,
        rot: rb,
    };
    let mut s = Scratch::default();
    let g = poly_poly(&pa, &pb, &mut s).unwrap();
    eprintln!(
        "stone pair overlap: V/Vmin = {:.4}",
        g.volume / a.volume.min(b.volume)
    );
    c.bench_function("contact/stone_pair", |bch| {
        bch.iter(|| poly_poly(black_box(&pa), black_box(&pb), &mut s))
    });

    let cube = Polyhedron::from_vertices(
        &(0..8)
            .map(|i| {
                Vector3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64) * 0.1
            })
            .collect::<Vec<_>>(),
    )
    .unwrap()
    .0;
    let ca = Placed {
        shape: &cube,
        pos: Vector3::zeros(),
        rot: Matrix3::identity(),
    };
    let cb = Placed {
        shape: &cube,
        pos: Vector3::new(0.01, 0.02, 0.095),
        rot: Matrix3::identity(),
    };
    c.bench_function("contact/cube_pair", |bch| {
        bch.iter(|| poly_poly(black_box(&ca), black_box(&cb), &mut s))
    });

    let far = Placed {
        shape: &b,
        pos: pa.pos + off * 1.6,
        rot: rb,
    };
    let mut cache = SepAxis::None;
    let sep = separated(&pa, &far, &mut cache);
    eprintln!("separated pair: SAT face axis found = {sep}");
    c.bench_function("contact/separated_cached_axis", |bch| {
        bch.iter(|| separated(black_box(&pa), black_box(&far), &mut cache))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
