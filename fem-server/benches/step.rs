//! One explicit step (internal forces + update) on box meshes of ~1e4, 1e5 and 1e6 tetrahedra,
//! with 1 and 2 rayon threads (local thread pools). Throughput is reported in tetrahedra, so
//! criterion's "elem/s" is tet-steps per second.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use fem::config::Scenario;

fn model(n: usize) -> fem::Model {
    let text = format!(
        r#"
[fem]
mesh = {{ kind = "box", min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.0], divisions = [{n}, {n}, {n}] }}
material = {{ young = 37.0e9, poisson = 0.2, density = 2500.0 }}
damping = 10.0
gravity = [0.0, 0.0, -9.81]
[[fem.fixed]]
set = "zmin"
"#
    );
    let cfg = Scenario::parse(&text).expect("parse").fem.expect("fem");
    fem::Model::from_config(&cfg, std::path::Path::new(".")).expect("model")
}

fn bench_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("explicit_step");
    // 6 n^3 tets: 10 368, 105 456, 998 250.
    for n in [12usize, 26, 55] {
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let mut m = model(n);
            let dt = m.critical_dt();
            g.throughput(Throughput::Elements(m.mesh().n_tets() as u64));
            if n >= 55 {
                g.sample_size(10);
            }
            g.bench_with_input(
                BenchmarkId::new(format!("{threads}thr"), m.mesh().n_tets()),
                &dt,
                |b, &dt| {
                    // Time the steps inside the pool, so the pool entry is not part of the cost.
                    b.iter_custom(|iters| {
                        pool.install(|| {
                            let t = std::time::Instant::now();
                            for _ in 0..iters {
                                m.step(dt);
                            }
                            t.elapsed()
                        })
                    })
                },
            );
        }
    }
    g.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
