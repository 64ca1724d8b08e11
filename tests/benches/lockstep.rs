//! Lockstep benchmarks with real processes.
//!
//! - `round/<nodes>`: one complete serial step handshake, orchestrator -> dem -> fem ->
//!   orchestrator: Step to DEM, DEM takes the kinematics and publishes the forces, Done; Step to
//!   FEM, FEM takes the forces and publishes the kinematics, Done. The bench process plays the
//!   orchestrator through `protocol::coordinator`; the two test participants are separate
//!   processes with `verify = false` (they compute nothing and do not touch the arrays beyond what
//!   the protocol does: default-initialised loans and the finiteness check on receipt).
//! - `exchange/<nodes>`: the data exchange alone, in one process without wake-ups: publish
//!   forces, take them, publish kinematics, take them (the kinematics for step 0 was never
//!   published here, so the DEM takes step+1 right after the FEM published it).

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use protocol::coordinator::Coordinator;
use protocol::{CommandKind, PROTOCOL_VERSION, Role, RunId};

struct Session {
    coord: Coordinator,
    children: Vec<Child>,
    _dir: tempfile::TempDir,
    step: u64,
}

fn cmd(kind: CommandKind) -> protocol::Command {
    protocol::Command {
        kind: kind as u32,
        protocol_version: PROTOCOL_VERSION,
        ..Default::default()
    }
}

impl Session {
    fn start(nodes: usize) -> Session {
        let dir = tempfile::tempdir().unwrap();
        let sc = dir.path().join("bench.toml");
        std::fs::write(
            &sc,
            format!("[dem]\nverify = false\n[fem]\nverify = false\nnodes = {nodes}\n"),
        )
        .unwrap();
        let run = RunId::new(&format!("bench-{}-{nodes}", std::process::id())).unwrap();
        let mut coord = Coordinator::create(&run).unwrap();
        let children = Role::ALL
            .iter()
            .map(|role| {
                let out = dir.path().join(role.as_str());
                Command::new(env!("CARGO_BIN_EXE_test-participant"))
                    .args(["--run", run.as_str(), "--role", role.as_str(), "--config"])
                    .arg(&sc)
                    .arg("--out")
                    .arg(&out)
                    .stdin(Stdio::null())
                    .spawn()
                    .unwrap()
            })
            .collect();
        let t = Duration::from_secs(20);
        coord.wait(&Role::ALL, t, &mut |_| None).unwrap();
        for role in [Role::Fem, Role::Dem] {
            coord.send(role, cmd(CommandKind::Setup)).unwrap();
            coord.wait(&[role], t, &mut |_| None).unwrap();
        }
        Session {
            coord,
            children,
            _dir: dir,
            step: 0,
        }
    }

    fn round(&mut self) {
        let mut c = cmd(CommandKind::Step);
        c.step = self.step;
        c.dt = 1e-6;
        for role in Role::ALL {
            self.coord.send(role, c).unwrap();
            let r = self
                .coord
                .wait(&[role], Duration::from_secs(10), &mut |_| None)
                .unwrap();
            assert_eq!(r[0].status.step, self.step);
        }
        self.step += 1;
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        for role in Role::ALL {
            let _ = self.coord.send(role, cmd(CommandKind::Stop));
        }
        for c in &mut self.children {
            let _ = c.wait();
        }
    }
}

fn round(c: &mut Criterion) {
    let mut g = c.benchmark_group("round");
    for nodes in [1usize, 10_000, 100_000] {
        let mut s = Session::start(nodes);
        for _ in 0..50 {
            s.round();
        }
        g.bench_function(BenchmarkId::from_parameter(nodes), |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                for _ in 0..iters {
                    s.round();
                }
                t.elapsed()
            })
        });
    }
    g.finish();
}

fn exchange(c: &mut Criterion) {
    use protocol::data::{DemLink, FemLink};
    use protocol::participant::Participant;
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

criterion_group!(benches, round, exchange);
criterion_main!(benches);
