//! (b) One step of settled beds, with 1 and 2 threads (throughput in stone-steps/s: criterion reports
//! elements/s with one element per stone), and (c) the broad phase alone on our 5000-stone bed.
//!
//! - `bed5000`, our own stones: 250 EN 13450 31.5/50 stones deposited under gravity in a 0.45 m × 0.45 m
//!   box for 2.5 s, then tiled 5 × 4 into a 2.25 m × 1.8 m box (5000 stones) and settled until its fastest
//!   stone moves at less than 0.01 m/s (at most 1.5 s), so that contacts form across the tile borders and
//!   the bed is at rest. Cached in the system temp folder as a stones file (dem_bench_bed5000_v5.json; 200
//!   steps rebuild the shear histories, as for the hull beds).
//! - `hull200` and `hull5000`, stones we did not design: convex hulls of 20–30 random points on
//!   ellipsoids 1 : 0.8 : 0.6 of length 31.5–50 mm (36–56 triangles each, [`dem::ballast::random_hull`],
//!   seed 2026), dropped from a lattice into an open 0.25 m × 0.25 m box and settled for 1.5 s; the
//!   5000-stone bed tiles that bed 5 × 5 into a 1.25 m × 1.25 m box and settles it in the same way. Both
//!   are cached as stones files (JSON vertex lists with poses, FORMATS.md) in the system temp folder
//!   (dem_bench_hull200_v1.json, dem_bench_hull5000_v2.json); setting `DEM_BENCH_STONES` to another
//!   stones file (material "ballast", box 0..1.25 m) benches that bed instead of hull5000.
//!   Shear histories are not in a stones file: 200 steps rebuild them before measuring.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dem::Scene;
use dem::contact::Material;
use dem::geom::{Placement, Polyhedron};
use dem::scene::Container;
use dem::wall::box_walls;
use nalgebra::Vector3;
use rand::SeedableRng;
use std::path::{Path, PathBuf};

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

/// The bed cached at `path` in an open box of footprint `size`, with 200 steps to rebuild the shear
/// histories a stones file does not hold; `None` when there is none.
fn cached(path: &Path, size: (f64, f64)) -> Option<Scene> {
    let mut s = boxed(Vector3::zeros(), Vector3::new(size.0, size.1, 1.0));
    dem::stones_file::load(&mut s, path).ok()?;
    run(&mut s, 200);
    Some(s)
}

/// `stones` placed on a lattice (randomly rotated by `rng`) in an open box of footprint `size`, dropped
/// and settled for `duration` s.
fn dropped(
    rng: &mut rand_pcg::Pcg64,
    stones: Vec<Polyhedron>,
    size: (f64, f64),
    duration: f64,
) -> Scene {
    let (lo, hi) = (Vector3::zeros(), Vector3::new(size.0, size.1, 1.0));
    let places = dem::ballast::generator::lattice_placements(rng, &stones, lo, hi);
    let mut tile = boxed(lo, hi);
    let count = stones.len();
    for (p, pl) in stones.into_iter().zip(places) {
        tile.add_body(p, pl, 0);
    }
    let n = (duration / tile.critical_dt()) as usize;
    eprintln!("settling {count} dropped stones: {n} steps");
    run(&mut tile, n);
    tile
}

/// Fastest stone speed (m/s) at which a tiled bed counts as settled, and the longest it is given to get
/// there (s): the benches measure the step of a bed at rest, as a track bed is between load cycles.
const REST_SPEED: f64 = 0.01;
const REST_CAP: f64 = 1.5;

/// `tile`'s stones (footprint `pitch`) repeated `nx` × `ny` times into one open box, with their
/// velocities, and settled until its fastest stone is below `REST_SPEED` (contacts form across the tile
/// borders, and the stones there find their place), at most `REST_CAP` s.
fn tiled(tile: &Scene, pitch: (f64, f64), nx: usize, ny: usize) -> Scene {
    let (tx, ty) = pitch;
    let mut big = boxed(
        Vector3::zeros(),
        Vector3::new(nx as f64 * tx, ny as f64 * ty, 1.0),
    );
    for i in 0..nx {
        for j in 0..ny {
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
    let dt = big.critical_dt();
    let chunk = (0.01 / dt).ceil() as usize;
    while big.time < REST_CAP {
        run(&mut big, chunk);
        let m = big.monitors();
        eprintln!(
            "settling the tiled bed: t = {:.2} s, fastest stone {:.3e} m/s",
            big.time, m.max_speed
        );
        if m.max_speed < REST_SPEED {
            break;
        }
    }
    big
}

/// The settled bed of 200 random-hull stones in an open 0.25 m box.
fn hull200() -> Scene {
    let (side, path) = (0.25, std::env::temp_dir().join("dem_bench_hull200_v1.json"));
    if let Some(s) = cached(&path, (side, side)) {
        return s;
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2026);
    let spec = dem::ballast::random_hull::HullSpec::default();
    let stones = dem::ballast::random_hull::random_hulls(&mut rng, &spec, 200).unwrap();
    let mut tile = dropped(&mut rng, stones, (side, side), 1.5);
    let _ = dem::stones_file::save(&tile, &path);
    tile.step_count = 0;
    tile
}

/// hull200 tiled 5 × 5, or the stones file `DEM_BENCH_STONES` names (box 0..1.25 m).
fn hull5000() -> Scene {
    let path = std::env::var_os("DEM_BENCH_STONES").map_or_else(
        || std::env::temp_dir().join("dem_bench_hull5000_v2.json"),
        PathBuf::from,
    );
    if let Some(s) = cached(&path, (1.25, 1.25)) {
        return s;
    }
    let big = tiled(&hull200(), (0.25, 0.25), 5, 5);
    let _ = dem::stones_file::save(&big, &path);
    big
}

/// The settled bed of 5000 of our own stones (250 deposited in a 0.45 m box, tiled 5 × 4).
fn bed() -> Scene {
    let (pitch, path) = (
        (0.45, 0.45),
        std::env::temp_dir().join("dem_bench_bed5000_v5.json"),
    );
    if let Some(s) = cached(&path, (5.0 * pitch.0, 4.0 * pitch.1)) {
        return s;
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(2024);
    let spec = dem::ballast::generator::StoneSpec::default();
    let stones = dem::ballast::generator::random_stones(&mut rng, &spec, 250).unwrap();
    let tile = dropped(&mut rng, stones, pitch, 2.5);
    let big = tiled(&tile, pitch, 5, 4);
    let _ = dem::stones_file::save(&big, &path);
    big
}

fn describe(name: &str, bed: &Scene) {
    let m = bed.monitors();
    eprintln!(
        "{name}: {} stones, {} contacts ({:.2} per stone), {} pairs, KE {:.3e} J, max speed {:.3e} m/s, critical dt {:.3e} s",
        bed.bodies.len(),
        m.n_contacts,
        2.0 * m.n_contacts as f64 / bed.bodies.len() as f64,
        bed.pairs.len(),
        m.kinetic_energy,
        m.max_speed,
        bed.critical_dt()
    );
}

/// One step of `bed` on 1 and 2 threads.
fn bench_steps(c: &mut Criterion, name: &str, bed: &Scene) {
    describe(name, bed);
    let dt = bed.critical_dt();
    let mut g = c.benchmark_group(name);
    g.sample_size(10);
    g.throughput(Throughput::Elements(bed.bodies.len() as u64));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut s = bed.clone();
        // The whole loop runs inside the pool, as the solvers run theirs (cosim_util::threads): from
        // outside, every step would also pay for waking a worker and sleeping until it is done.
        g.bench_function(format!("step_{threads}_thread"), |b| {
            pool.install(|| b.iter(|| s.step(dt)))
        });
    }
    g.finish();
}

fn bench(c: &mut Criterion) {
    let bed = bed();
    bench_steps(c, "bed5000", &bed);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut s = bed.clone();
    let mut g = c.benchmark_group("bed5000");
    g.sample_size(10);
    g.bench_function("broad_phase_1_thread", |b| {
        pool.install(|| b.iter(|| s.rebuild_pairs()))
    });
    g.finish();
    bench_steps(c, "hull200", &hull200());
    bench_steps(c, "hull5000", &hull5000());
}

criterion_group!(benches, bench);
criterion_main!(benches);
