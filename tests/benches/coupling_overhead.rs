//! Coupling overhead on the ballast–sleeper problems (`scenarios/ballast-sleeper-quick.toml`, ~230
//! stones, and the main job `scenarios/ballast-sleeper.toml`, ~1060 stones): the wall time of one
//! coupled step — two participant processes (`dem-server`, `fem-server`)
//! driven through shared memory by this process playing the orchestrator — against the DEM step
//! and the FEM step of the same problem computed in-process by the `dem` and `fem` libraries.
//!
//! - `standalone/dem`, `standalone/fem`: one `Scene::step` / `Model::step` on the same bed, mesh
//!   and dt, no coupling at all (the FEM kinematics stay at their initial values in the DEM, the
//!   FEM gets zero coupling forces).
//! - `coupled/serial`: DEM step, then FEM step; the target is <= 1.05 x (dem + fem).
//! - `coupled/parallel`: both at once; compare with max(dem, fem).
//!
//! All start from the settled bed with the sleeper 0.5 mm above it (the first 30 ms of the
//! scenarios are its laying), so the measured steps have the bed's contacts and hardly any
//! sleeper contact, in every variant alike. Threads: rayon's default (both cores) in every
//! variant, as in a real run. The bed comes from the test cache (deposited on first use).

use std::path::{Path, PathBuf};
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use e2e_tests::session::{Scheme, Session};

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

fn bin(name: &str) -> String {
    Path::new(env!("CARGO_BIN_EXE_test-participant"))
        .with_file_name(name)
        .display()
        .to_string()
}

fn cache_dir() -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_test-participant")).with_file_name("cosim-test-cache")
}

/// The time step a run of the scenario takes: 0.9 x the smaller critical step.
fn coupled_dt(dem: &dem::Scene, fem: &fem::Model) -> f64 {
    0.9 * dem.critical_dt().min(fem.critical_dt())
}

fn overhead(c: &mut Criterion) {
    // SAFETY: set before any thread of this process reads the environment.
    unsafe { std::env::set_var("COSIM_CACHE_DIR", cache_dir()) };
    for (group, file) in [
        (
            "quick_ballast_sleeper",
            "scenarios/ballast-sleeper-quick.toml",
        ),
        ("main_ballast_sleeper", "scenarios/ballast-sleeper.toml"),
    ] {
        problem(c, group, &repo(file));
    }
}

/// The four measurements on one scenario.
fn problem(c: &mut Criterion, group: &str, scenario: &Path) {
    // In-process solvers on the same problem, placed as the DEM participant places them.
    let fem_sc = fem::Scenario::load(scenario).expect("fem scenario");
    let mut model =
        fem::Model::from_config(fem_sc.fem().expect("[fem]"), &fem_sc.base_dir).expect("model");
    let nodes: Vec<[f64; 3]> = {
        let mut p = vec![[0.0; 3]; model.interface().len()];
        let mut v = p.clone();
        model.interface_kinematics(&mut p, &mut v);
        p
    };
    let dem_file = dem::config::read_scenario(scenario).expect("dem scenario");
    let dem_cfg = dem_file.dem.expect("[dem]");
    let (mut scene, _) = dem_cfg
        .build_settled(scenario.parent().unwrap())
        .expect("bed");
    let gap = dem_cfg.deposition.as_ref().and_then(|d| d.gap).unwrap();
    dem::deposition::place_under(&mut scene, &nodes, gap).expect("place");
    scene
        .set_fem_surface(&nodes, &model.interface().triangles)
        .expect("fem surface");
    let dt = coupled_dt(&scene, &model);

    let mut g = c.benchmark_group(format!("coupling_overhead_{group}"));
    g.sample_size(20);
    g.bench_function("standalone/dem", |b| {
        b.iter_custom(|iters| {
            let t = Instant::now();
            for _ in 0..iters {
                scene.step(dt);
            }
            t.elapsed()
        })
    });
    let zero = vec![[0.0; 3]; nodes.len()];
    model.set_coupling_forces(&zero).expect("forces");
    g.bench_function("standalone/fem", |b| {
        b.iter_custom(|iters| {
            let t = Instant::now();
            for _ in 0..iters {
                model.step(dt);
            }
            t.elapsed()
        })
    });
    drop((scene, model));

    let text = std::fs::read_to_string(scenario).expect("scenario");
    let cache = cache_dir();
    for (name, scheme) in [("serial", Scheme::Serial), ("parallel", Scheme::Parallel)] {
        let mut s = Session::start_with(
            &format!("overhead-{group}-{name}"),
            &text,
            [&bin("dem-server"), &bin("fem-server")],
            &[],
            scheme,
            &[("COSIM_CACHE_DIR", &cache)],
        );
        for _ in 0..20 {
            s.round(dt);
        }
        g.bench_function(format!("coupled/{name}"), |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                for _ in 0..iters {
                    s.round(dt);
                }
                t.elapsed()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, overhead);
criterion_main!(benches);
