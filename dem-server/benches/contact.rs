//! (a) One contact between two ~20-face ballast stones (intersection, volume, centroid, normal), and between
//! two 50-triangle random hulls (stones we did not design); a face-face cube pair and a separated
//! (SAT-rejected) stone pair are measured in the same run as baselines. Each cold (a first query: clip)
//! and, for the two stone pairs, warm (`_warm`: the pair's structure kept from the previous query and
//! certified, as in a persistent contact; `dem::contact::topology`).

use criterion::{Criterion, criterion_group, criterion_main};
use dem::contact::geometry::{Placed, Scratch, WarmStart, poly_poly, poly_poly_warm};
use dem::contact::overlap_search::ReferencePair;
use dem::contact::sat::{SepAxis, separated};
use dem::geom::Polyhedron;
use nalgebra::{Matrix3, Vector3};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let pair = ReferencePair::new().unwrap();
    let (a, b) = (&pair.a, &pair.b);
    eprintln!(
        "stones: {} and {} faces, {} and {} vertices",
        a.n_faces(),
        b.n_faces(),
        a.vertices.len(),
        b.vertices.len()
    );
    let (pa, pb) = pair.placed();
    let mut s = Scratch::default();
    let g = poly_poly(&pa, &pb, &mut s).unwrap();
    eprintln!(
        "stone pair overlap: V/Vmin = {:.4}",
        g.volume / a.volume.min(b.volume)
    );
    c.bench_function("contact/stone_pair", |bch| {
        bch.iter(|| poly_poly(black_box(&pa), black_box(&pb), &mut s))
    });
    let mut warm = WarmStart::default();
    poly_poly_warm(&pa, &pb, &mut warm, &mut s);
    c.bench_function("contact/stone_pair_warm", |bch| {
        bch.iter(|| poly_poly_warm(black_box(&pa), black_box(&pb), &mut warm, &mut s))
    });

    let hulls = ReferencePair::random_hulls().unwrap();
    let (ha, hb) = hulls.placed();
    let g = poly_poly(&ha, &hb, &mut s).unwrap();
    eprintln!(
        "hull pair: {} and {} faces, overlap V/Vmin = {:.4}",
        hulls.a.n_faces(),
        hulls.b.n_faces(),
        g.volume / hulls.a.volume.min(hulls.b.volume)
    );
    c.bench_function("contact/hull_pair", |bch| {
        bch.iter(|| poly_poly(black_box(&ha), black_box(&hb), &mut s))
    });
    let mut warm = WarmStart::default();
    poly_poly_warm(&ha, &hb, &mut warm, &mut s);
    eprintln!("hull pair structure kept: {}", warm.topology.is_some());
    c.bench_function("contact/hull_pair_warm", |bch| {
        bch.iter(|| poly_poly_warm(black_box(&ha), black_box(&hb), &mut warm, &mut s))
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
        shape: b,
        pos: pair.pos_a + (pair.pos_b - pair.pos_a) * 1.6,
        rot: pair.rot_b,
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
