//! (b) One step of a settled bed of 5000 ballast stones, with 1 and 2 threads (throughput in stone-steps/s:
//! criterion reports elements/s with one element per stone), and (c) the broad phase alone on the same bed.
//!
//! The bed: 250 EN 13450 31.5/50 stones deposited under gravity in a 0.45 m × 0.45 m box for 2.5 s, then
//! tiled 5 × 4 into a 2.25 m × 1.8 m box (5000 stones) and settled for 2000 more steps so that contacts form
//! across the tile borders. It is cached in the system temp folder (dem_bench_bed_v3.bin, a checkpoint).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dem::Scene;
use dem::contact::Material;
use dem::geom::Placement;
use dem::scene::Container;
use dem::wall::box_walls;
use nalgebra::Vector3;
use rand::SeedableRng;

fn materials() -> Vec<Material> {
    vec![
        Material::new("ballast", 1e10, 1e-4, 0.6, 2700.0),
        Material::new("steel", 1e11, 1e-5, 0.4, 7800.0),
    ]
}

fn boxed(lo: Vector3<f64>, hi: Vector3<f64>) -> Scene {
    let mut s = Scene::new(materials(), Vector3::new(0.0, 0.0, -9.81), 0.3, 0.002).unwrap();
    for w in box_walls(lo, hi, true, 1) {
        s.add_wall(w);
    }
    s.container = Some(Container {
        lo,
        hi,
        open_top: true,
    });
    s
}

fn run(s: &mut Scene, steps: usize) {
    let dt = s.critical_dt();
    for _ in 0..steps {
        s.step(dt);
    }
}

fn bed() -> Scene {
    let path = std::env::temp_dir().join("dem_bench_bed_v3.bin");
    let (tx, ty) = (0.45, 0.45);
    let mut big = boxed(Vector3::zeros(), Vector3::new(5.0 * tx, 4.0 * ty, 1.0));
    if let Ok(bytes) = std::fs::read(&path)
        && big.restore_state(&bytes).is_ok()
    {
        return big;
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2024);
    let spec = dem::ballast::generator::StoneSpec::default();
    let stones = dem::ballast::generator::random_stones(&mut rng, &spec, 250).unwrap();
    let (lo, hi) = (Vector3::zeros(), Vector3::new(tx, ty, 1.0));
    let places = dem::ballast::generator::lattice_placements(&mut rng, &stones, lo, hi);
    let mut tile = boxed(lo, hi);
    for (p, pl) in stones.into_iter().zip(places) {
        tile.add_body(p, pl, 0);
    }
    let n = (2.5 / tile.critical_dt()) as usize;
    eprintln!("depositing the 250-stone tile: {n} steps");
    run(&mut tile, n);
    for i in 0..5 {
        for j in 0..4 {
            let off = Vector3::new(i as f64 * tx, j as f64 * ty, 0.0);
            for b in &tile.bodies {
                let k = big.add_body(
                    tile.shapes[b.shape as usize].clone(),
                    Placement {
                        centroid: b.pos + off,
                        rotation: b.ori,
                    },
                    0,
                );
                big.bodies[k as usize].vel = b.vel;
            }
        }
    }
    run(&mut big, 2000);
    let _ = std::fs::write(&path, big.save_state());
    big
}

fn bench(c: &mut Criterion) {
    let bed = bed();
    let m = bed.monitors();
    eprintln!(
        "bed: {} stones, {} contacts ({:.2} per stone), {} pairs, KE {:.3e} J, max speed {:.3e} m/s",
        bed.bodies.len(),
        m.n_contacts,
        2.0 * m.n_contacts as f64 / bed.bodies.len() as f64,
        bed.pairs.len(),
        m.kinetic_energy,
        m.max_speed
    );
    let dt = bed.critical_dt();
    let mut g = c.benchmark_group("bed5000");
    g.sample_size(10);
    g.throughput(Throughput::Elements(bed.bodies.len() as u64));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut s = bed.clone();
        g.bench_function(format!("step_{threads}_thread"), |b| {
            b.iter(|| pool.install(|| s.step(dt)))
        });
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut s = bed.clone();
    g.bench_function("broad_phase_1_thread", |b| {
        b.iter(|| pool.install(|| s.rebuild_pairs()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
