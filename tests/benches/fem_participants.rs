//! Per-step cost of the FEM seat: our `fem-server` against the OOFEM participant
//! (plugins/oofem), on the same Gmsh mesh (`scenarios/drop-on-block-block.msh`, 384 tets, 25
//! interface nodes) and the same dt. The bench process plays the orchestrator through
//! `protocol::coordinator`; the DEM seat is the test participant pushing constant forces, so a
//! round is one serial coupled step: Step to DEM, Done, Step to FEM, Done. Both FEM participants
//! do the same work per step (one explicit step, interface kinematics, monitors).

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use protocol::coordinator::Coordinator;
use protocol::{CommandKind, PROTOCOL_VERSION, Role, RunId};

fn repo(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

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
    fn start(name: &str, fem: &str) -> Session {
        let dir = tempfile::tempdir().unwrap();
        std::fs::copy(
            repo("scenarios/drop-on-block-block.msh"),
            dir.path().join("block.msh"),
        )
        .unwrap();
        let sc = dir.path().join("bench.toml");
        std::fs::write(
            &sc,
            "[dem]\nconstant_force = [0.0, 0.0, -10.0]\n[fem]\nmesh = { kind = \"gmsh\", path = \"block.msh\" }\n\
             material = { young = 30e9, poisson = 0.2, density = 2400.0 }\ndamping = 100.0\n\
             fixed = [{ set = \"zmin\" }]\ninterface = { surfaces = [\"zmax\"] }\n",
        )
        .unwrap();
        let run = RunId::new(&format!("bench-{name}-{}", std::process::id())).unwrap();
        let mut coord = Coordinator::create(&run).unwrap();
        let programs = [
            env!("CARGO_BIN_EXE_test-participant").to_string(),
            fem.to_string(),
        ];
        let children = Role::ALL
            .iter()
            .zip(&programs)
            .map(|(role, program)| {
                let out = dir.path().join(role.as_str());
                std::fs::create_dir_all(&out).unwrap();
                Command::new(program)
                    .args(["--run", run.as_str(), "--role", role.as_str(), "--config"])
                    .arg(&sc)
                    .arg("--out")
                    .arg(&out)
                    .stdin(Stdio::null())
                    .stdout(Stdio::null())
                    .spawn()
                    .unwrap()
            })
            .collect();
        // The OOFEM participant may have to create its Python environment first.
        let t = Duration::from_secs(600);
        coord.wait(&Role::ALL, t, &mut |_| None).unwrap();
        for role in [Role::Fem, Role::Dem] {
            coord.send(role, cmd(CommandKind::Setup)).unwrap();
            let r = coord.wait(&[role], t, &mut |_| None).unwrap();
            assert_eq!(
                r[0].status.kind,
                protocol::StatusKind::Ready as u32,
                "{}",
                r[0].status.message()
            );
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
        c.time = self.step as f64 * 7e-6;
        c.dt = 7e-6;
        for role in Role::ALL {
            self.coord.send(role, c).unwrap();
            let r = self
                .coord
                .wait(&[role], Duration::from_secs(30), &mut |_| None)
                .unwrap();
            assert_eq!(
                r[0].status.kind,
                protocol::StatusKind::Done as u32,
                "{}",
                r[0].status.message()
            );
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

fn fem_seat(c: &mut Criterion) {
    let ours = Path::new(env!("CARGO_BIN_EXE_test-participant"))
        .with_file_name("fem-server")
        .display()
        .to_string();
    let oofem = repo("plugins/oofem/oofem-participant")
        .display()
        .to_string();
    let mut g = c.benchmark_group("coupled_step_384_tets");
    for (name, program) in [("fem-server", ours), ("oofem", oofem)] {
        let mut s = Session::start(name, &program);
        for _ in 0..20 {
            s.round();
        }
        g.bench_function(name, |b| {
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

criterion_group!(benches, fem_seat);
criterion_main!(benches);
