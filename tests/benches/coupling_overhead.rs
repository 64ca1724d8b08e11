//! Coupling overhead on the ballast–sleeper problems (`scenarios/ballast-sleeper-quick.toml`, ~230
//! stones, and `tests/benches/ballast-sleeper-thin-bed.toml`, the main job before the track bay, ~1060
//! stones): the wall time of one coupled step — two participant processes (`dem-server`,
//! `fem-server`) driven through shared memory by this process playing the orchestrator — against
//! the DEM step and the FEM step of the same problem computed in one process by the `dem` and `fem`
//! libraries.
//!
//! - `standalone/dem`, `standalone/fem`: the same serial coupling computed in this process, with
//!   no protocol: DEM step n with the sleeper at x_n, its forces handed to the FEM, FEM step n,
//!   its kinematics handed back. `dem` times only `Scene::step`, `fem` only `Model::step`; the
//!   hand-over between them is coupling work and counts as overhead.
//! - `coupled/serial`: DEM step, then FEM step, through the orchestrator's handshake. The target
//!   (DESIGN.md §7): coupled <= (dem + fem) / 0.95, i.e. the coupling takes <= 5 % of the coupled
//!   step's wall time.
//! - `coupled/parallel`: both at once (the FEM with the forces of the step before); compare with
//!   max(dem, fem).
//! - `coupled/serial_placed`, `coupled/parallel_placed`: the same with the threads placed
//!   (`[simulation] pin_threads = true`, `cosim_util::threads`): this thread and the participants'
//!   loop threads on one core, their other workers on the other.
//!
//! Every variant first lays the sleeper on the bed: it starts 0.5 mm above the settled bed and
//! rests on it after ~15 ms (`LAY_TIME`), so that all measure steps of the same, nearly
//! stationary state (bed and sleeper in contact), not the free fall of some and the landing of
//! others. The serial variants do the same computations in the same order. Threads: rayon's default
//! (both cores) everywhere, each solver computing on its own pool as the participants do. The bed
//! comes from the test cache (deposited on first use).
//!
//! The criterion figures come one variant after the other, minutes apart, and this machine's
//! speed drifts by tens of per cent meanwhile; so the bench ends with the ratios measured in
//! short blocks of all variants in turn (`BLOCKS`, `BLOCK_TIME`), and prints their medians and
//! quartiles.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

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

/// Simulated time (s) every variant spends laying the sleeper before it is measured: the fall
/// through the 0.5 mm gap takes sqrt(2 * 0.5 mm / g) = 10 ms, the bounce is damped by the FEM's
/// alpha = 150 1/s (amplitude e^(-alpha t / 2): 1/e after 13 ms) and the bed's contacts.
const LAY_TIME: f64 = 0.015;

fn overhead(c: &mut Criterion) {
    // SAFETY: set before any thread of this process reads the environment.
    unsafe { std::env::set_var("COSIM_CACHE_DIR", cache_dir()) };
    let mut report = Vec::new();
    for (group, file) in [
        (
            "quick_ballast_sleeper",
            "scenarios/ballast-sleeper-quick.toml",
        ),
        (
            "thin_bed_ballast_sleeper",
            "tests/benches/ballast-sleeper-thin-bed.toml",
        ),
    ] {
        report.push(problem(c, group, &repo(file)));
    }
    for r in report.into_iter().flatten() {
        println!("{r}");
    }
}

/// The serial coupling of the two libraries in one process.
struct InProcess {
    scene: dem::Scene,
    model: fem::Model,
    /// The coupling forces on the interface nodes, the model's nodal loads.
    loads: fem::NodalLoads,
    /// `[position, velocity]` of each interface node, as exchanged.
    kinematics: Vec<[[f64; 3]; 2]>,
}

impl InProcess {
    /// One coupled step; returns the wall times of the DEM step and of the FEM step.
    fn step(&mut self, dt: f64) -> (Duration, Duration) {
        let t = Instant::now();
        self.scene.step(dt);
        let dem = t.elapsed();
        self.scene
            .fem_nodal_forces(&mut self.loads.forces)
            .expect("forces");
        self.model
            .set_nodal_forces(&self.loads.forces)
            .expect("forces");
        let t = Instant::now();
        self.model.step(dt);
        let fem = t.elapsed();
        self.model
            .node_kinematics(&self.loads.nodes, &mut self.kinematics);
        self.scene
            .set_fem_kinematics(&self.kinematics)
            .expect("kinematics");
        (dem, fem)
    }
}

/// The four measurements on one scenario; returns the summary line (None when the filter
/// skipped a variant).
fn problem(c: &mut Criterion, group: &str, scenario: &Path) -> Option<String> {
    // In-process solvers on the same problem, placed as the DEM participant places them.
    let fem_sc = fem::Scenario::load(scenario).expect("fem scenario");
    let fem_cfg = fem_sc.fem().expect("[fem]");
    let mut model = fem::Model::from_config(fem_cfg, &fem_sc.base_dir).expect("model");
    let interface = fem::Interface::new(model.mesh(), &fem_cfg.interface).expect("interface");
    let loads = fem::NodalLoads::zero(interface.nodes.clone());
    model.set_nodal_loads(&loads).expect("interface nodes");
    let mut kinematics = vec![[[0.0; 3]; 2]; interface.len()];
    model.node_kinematics(&interface.nodes, &mut kinematics);
    let positions: Vec<[f64; 3]> = kinematics.iter().map(|[x, _]| *x).collect();
    let dem_file = dem::config::read_scenario(scenario).expect("dem scenario");
    let dem_cfg = dem_file.dem.expect("[dem]");
    let pool = cosim_util::threads::worker_pool(None, None).expect("pool");
    let (mut scene, _) = pool
        .install(|| dem_cfg.build_settled(scenario.parent().unwrap()))
        .expect("bed");
    let gap = dem_cfg.deposition.as_ref().and_then(|d| d.gap).unwrap();
    dem::deposition::place_under(&mut scene, &positions, gap).expect("place");
    scene
        .set_fem_surface(&positions, &interface.triangles)
        .expect("fem surface");
    let dt = coupled_dt(&scene, &model);
    let lay = (LAY_TIME / dt).ceil() as u64;
    let mut pair = InProcess {
        scene,
        model,
        loads,
        kinematics,
    };
    let text = std::fs::read_to_string(scenario).expect("scenario");
    let cache = cache_dir();
    let placement = cosim_util::threads::Placement::of_current_thread().expect("placement");
    let all_cpus = cosim_util::threads::allowed_cpus().expect("affinity");
    let mut sessions = VARIANTS.map(|(name, scheme, placed)| {
        let mut env = vec![("COSIM_CACHE_DIR", cache.as_path())];
        if placed {
            env.push((cosim_util::threads::PIN_ENV, Path::new("1")));
        }
        let s = Session::start_with(
            &format!("overhead-{group}-{name}"),
            &text,
            [&bin("dem-server"), &bin("fem-server")],
            &[],
            scheme,
            &env,
        );
        (s, placed)
    });
    // Both solvers on one pool, the loop inside it as in the participants.
    let in_process = |pair: &mut InProcess, steps: u64| {
        pool.install(|| {
            (0..steps).fold((Duration::ZERO, Duration::ZERO), |(d, f), _| {
                let s = pair.step(dt);
                (d + s.0, f + s.1)
            })
        })
    };
    // This thread plays the orchestrator: placed with the participants when they are placed.
    let coupled = |(s, placed): &mut (Session, bool), steps: u64| {
        if *placed {
            cosim_util::threads::pin_current_thread(&[placement.protocol]).expect("pin");
        }
        let t = Instant::now();
        for _ in 0..steps {
            s.round(dt);
        }
        let t = t.elapsed();
        cosim_util::threads::pin_current_thread(&all_cpus).expect("unpin");
        t
    };
    in_process(&mut pair, lay);
    for s in &mut sessions {
        coupled(s, lay);
    }

    let mut g = c.benchmark_group(format!("coupling_overhead_{group}"));
    g.sample_size(20);
    let mut ran = 0;
    for (name, part) in [("standalone/dem", 0), ("standalone/fem", 1)] {
        g.bench_function(name, |b| {
            ran += 1;
            b.iter_custom(|iters| {
                let (d, f) = in_process(&mut pair, iters);
                if part == 0 { d } else { f }
            })
        });
    }
    for (s, (name, _, _)) in sessions.iter_mut().zip(VARIANTS) {
        g.bench_function(format!("coupled/{name}"), |b| {
            ran += 1;
            b.iter_custom(|iters| coupled(s, iters))
        });
    }
    g.finish();
    if ran < 2 + VARIANTS.len() {
        return None;
    }

    // The ratios, from blocks of the four variants taken in turn: the machine's speed drifts by
    // tens of per cent over a minute, which the sequential criterion measurements above feel and
    // steps taken side by side do not.
    let (d0, _) = in_process(&mut pair, 20);
    let block = ((BLOCK_TIME / (d0.as_secs_f64() / 20.0)).ceil() as u64).max(5);
    let mut ratios = VARIANTS.map(|_| Vec::new());
    let (mut dem_total, mut fem_total) = (0.0, 0.0);
    for _ in 0..BLOCKS {
        let (d, f) = in_process(&mut pair, block);
        let (d, f) = (d.as_secs_f64(), f.as_secs_f64());
        for ((s, r), (_, scheme, _)) in sessions.iter_mut().zip(&mut ratios).zip(VARIANTS) {
            let t = coupled(s, block).as_secs_f64();
            r.push(match scheme {
                Scheme::Serial => t / (d + f),
                Scheme::Parallel => t / d.max(f),
            });
        }
        dem_total += d;
        fem_total += f;
    }
    let steps = (BLOCKS as u64 * block) as f64;
    let mut line = format!(
        "{group}: {BLOCKS} blocks of {block} steps of each variant in turn; dem {:.1} us + fem \
         {:.1} us per step",
        dem_total / steps * 1e6,
        fem_total / steps * 1e6,
    );
    for (r, (name, scheme, _)) in ratios.iter_mut().zip(VARIANTS) {
        let m = median(r);
        let (lo, hi) = (r[BLOCKS / 4], r[3 * BLOCKS / 4]);
        line += &match scheme {
            Scheme::Serial => format!(
                "; {name} / (dem + fem) = {m:.3} (quartiles {lo:.3}..{hi:.3}), coupling {:.1} % of \
                 the step",
                100.0 * (1.0 - 1.0 / m)
            ),
            Scheme::Parallel => {
                format!("; {name} / max(dem, fem) = {m:.3} (quartiles {lo:.3}..{hi:.3})")
            }
        };
    }
    Some(line)
}

/// The coupled variants: name, scheme, threads placed (`[simulation] pin_threads`).
const VARIANTS: [(&str, Scheme, bool); 4] = [
    ("serial", Scheme::Serial, false),
    ("parallel", Scheme::Parallel, false),
    ("serial_placed", Scheme::Serial, true),
    ("parallel_placed", Scheme::Parallel, true),
];

/// Blocks of the interleaved ratio measurement, and the wall time (s) of one block of DEM steps:
/// short, because this machine's speed changes by tens of per cent from one tenth of a second to
/// the next, so that only steps taken close together compare.
const BLOCKS: usize = 101;
const BLOCK_TIME: f64 = 0.03;

/// Median of `v` (sorted in place).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

criterion_group!(benches, overhead);
criterion_main!(benches);
