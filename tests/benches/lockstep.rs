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
//! - `round_zenoh_veth/<nodes>`, `round_ahead_zenoh_veth/<nodes>`: `round` and `round_ahead`
//!   on zenoh across hosts: the bench (the orchestrator) and the FEM in network namespace A, the
//!   DEM in namespace B, joined by a veth pair (`e2e_tests::netns`; needs root). zenoh is built
//!   without shared memory, so every sample crosses the link (the DEM's forces and the FEM's
//!   kinematics via the orchestrator's router). Compare with `round/<nodes>` and
//!   `round_ahead/<nodes>` of the same run (iceoryx2 on one host).
//! - `exchange/<nodes>`: the data exchange alone, in one process without wake-ups: publish
//!   forces, take them, publish kinematics, take them (the kinematics for step 0 was never
//!   published here, so the DEM takes step+1 right after the FEM published it).

use std::time::Instant;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use e2e_tests::session::{Scheme, Session};
use protocol::coordinator::Coordinator;
use protocol::{Role, RunId, Transport, ZenohSettings};

const PARTICIPANT: &str = env!("CARGO_BIN_EXE_test-participant");

/// The scenario of two bare test participants over `nodes` interface nodes.
fn bare_config(nodes: usize) -> String {
    format!("[dem]\nverify = false\n[fem]\nverify = false\nnodes = {nodes}\n")
}

/// Two bare test participants (no array contents, no order log) over `nodes` interface nodes,
/// set up for steps.
fn bare_session(name: &str, nodes: usize) -> Session {
    Session::start(
        &format!("{name}{nodes}"),
        &bare_config(nodes),
        [PARTICIPANT, PARTICIPANT],
        &[],
    )
}

/// The groups `round` (`ahead` false: each window granted in turn) and `round_ahead`: the time
/// per serial window after 50 windows of warm-up.
fn rounds(c: &mut Criterion, group: &str, ahead: bool) {
    let mut g = c.benchmark_group(group);
    for nodes in [1usize, 10_000, 100_000] {
        bench_windows(&mut g, nodes, bare_session(group, nodes), ahead);
    }
    g.finish();
}

/// One benchmark of `g`: the time per serial window of session `s` over `nodes` interface
/// nodes (granted ahead or in turn), after 50 windows of warm-up.
fn bench_windows(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    nodes: usize,
    mut s: Session,
    ahead: bool,
) {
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

fn round(c: &mut Criterion) {
    rounds(c, "round", false);
}

/// `round` and `round_ahead` with the DEM in another network namespace, over zenoh.
fn round_zenoh_veth(c: &mut Criterion) {
    let hosts = e2e_tests::netns::Hosts::new(21);
    hosts.enter_a();
    let endpoint = format!("tcp/{}:7421", hosts.addr_a);
    let own = Transport::Zenoh(ZenohSettings {
        listen: vec![endpoint.clone()],
        ..Default::default()
    });
    let args: Vec<String> = ["--transport", "zenoh", "--zenoh-connect", &endpoint]
        .map(String::from)
        .to_vec();
    // No private /dev/shm here: zenoh is built without shared memory, so nothing bypasses the
    // link, and the scenario folder in /tmp stays visible in B.
    let dem = ["ip", "netns", "exec", &hosts.b, PARTICIPANT]
        .map(String::from)
        .to_vec();
    for (group, ahead) in [
        ("round_zenoh_veth", false),
        ("round_ahead_zenoh_veth", true),
    ] {
        let mut g = c.benchmark_group(group);
        for nodes in [1usize, 10_000, 100_000] {
            let s = Session::start_on(
                &format!("{group}{nodes}"),
                &bare_config(nodes),
                [dem.clone(), vec![PARTICIPANT.to_string()]],
                &[],
                Scheme::Serial,
                &[],
                (&own, &args),
            );
            bench_windows(&mut g, nodes, s, ahead);
        }
        g.finish();
    }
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

criterion_group!(benches, round, round_ahead, exchange, round_zenoh_veth);
criterion_main!(benches);
