//! Lockstep benchmarks with real processes.
//!
//! - `round/<nodes>`: one complete serial step handshake, orchestrator -> dem -> fem ->
//!   orchestrator: Step to DEM, DEM takes the kinematics and publishes the forces, Done; Step to
//!   FEM, FEM takes the forces and publishes the kinematics, Done. The bench process plays the
//!   orchestrator through `protocol::coordinator`; the two test participants are separate
//!   processes with `verify = false` (they compute nothing and touch the arrays only as the
//!   protocol does: the finiteness check on receipt).
//! - `round_ahead/<nodes>`: the same serial window when both participants take windows granted
//!   ahead (PROTOCOL.md §4, "Windows granted ahead"): the bench grants windows as the
//!   orchestrator does (up to 16 beyond the last finished one, woken every 8th); the DEM's
//!   publication wakes the FEM, the FEM's wakes the DEM, and the Done statuses reach the bench
//!   off that path. The time per window in steady state, next to
//!   `round/<nodes>` (the grants in turn) measured in the same run.
//! - `exchange/<nodes>`: the data exchange alone, in one process without wake-ups: publish
//!   forces, take them, publish kinematics, take them (the kinematics for step 0 was never
//!   published here, so the DEM takes step+1 right after the FEM published it).

use std::time::Instant;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use e2e_tests::session::Session;
use protocol::Role;
use protocol::RunId;
use protocol::coordinator::Coordinator;

const PARTICIPANT: &str = env!("CARGO_BIN_EXE_test-participant");

/// Two bare test participants (no array contents, no order log) over `nodes` interface nodes,
/// set up for steps.
fn bare_session(name: &str, nodes: usize) -> Session {
    let config = format!("[dem]\nverify = false\n[fem]\nverify = false\nnodes = {nodes}\n");
    Session::start(
        &format!("{name}{nodes}"),
        &config,
        [PARTICIPANT, PARTICIPANT],
        &[],
    )
}

/// The groups `round` (`ahead` false: each window granted in turn) and `round_ahead`: the time
/// per serial window after 50 windows of warm-up.
fn rounds(c: &mut Criterion, group: &str, ahead: bool) {
    let mut g = c.benchmark_group(group);
    for nodes in [1usize, 10_000, 100_000] {
        let mut s = bare_session(group, nodes);
        let windows = |s: &mut Session, n: u64| match ahead {
            true => s.rounds_ahead(n, 1e-6),
            false => (0..n).for_each(|_| s.round(1e-6)),
        };
        windows(&mut s, 50);
        g.bench_function(BenchmarkId::from_parameter(nodes), |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                windows(&mut s, iters);
                t.elapsed()
            })
        });
    }
    g.finish();
}

fn round(c: &mut Criterion) {
    rounds(c, "round", false);
}

fn round_ahead(c: &mut Criterion) {
    rounds(c, "round_ahead", true);
}

fn exchange(c: &mut Criterion) {
    use protocol::participant::Participant;
    use protocol::participant::links::{DemLink, FemLink};
    let mut g = c.benchmark_group("exchange");
    for nodes in [1usize, 10_000, 100_000] {
        let run = RunId::new(&format!("bench-x-{}-{nodes}", std::process::id())).unwrap();
        let _coord = Coordinator::create(&run).unwrap();
        let pf = Participant::connect(&run, Role::Fem).unwrap();
        let pd = Participant::connect(&run, Role::Dem).unwrap();
        let mut fem = FemLink::new(&pf).unwrap();
        let mut dem = DemLink::new(&pd).unwrap();
        let iface: Vec<[f64; 3]> = (0..nodes).map(|i| [i as f64, 0.0, 0.0]).collect();
        fem.publish_interface(&iface, &[]).unwrap();
        dem.receive_interface().unwrap();
        let mut step = 0u64;
        g.bench_function(BenchmarkId::from_parameter(nodes), |b| {
            b.iter(|| {
                dem.publish_forces(step, 0.0, |_| {}).unwrap();
                drop(fem.receive_forces(step).unwrap());
                fem.publish_kinematics(step + 1, 0.0, |_| {}).unwrap();
                drop(dem.receive_kinematics(step + 1).unwrap());
                step += 1;
            })
        });
    }
    g.finish();
}

criterion_group!(benches, round, round_ahead, exchange);
criterion_main!(benches);
