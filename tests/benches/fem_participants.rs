//! Per-step cost of the FEM seat: our `fem-server` against the OOFEM participant
//! (plugins/oofem), on the same Gmsh mesh (`scenarios/drop-on-block-block.msh`, 384 tets, 25
//! interface nodes) and the same dt. The bench process plays the orchestrator through
//! `protocol::coordinator`; the DEM seat is the test participant pushing constant forces, so a
//! round is one serial coupled step: Step to DEM, Done, Step to FEM, Done. Both FEM participants
//! do the same work per step (one explicit step, interface kinematics, monitors).

use std::path::Path;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use e2e_tests::session::Session;

fn repo(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

const CONFIG: &str = "[dem]\nconstant_force = [0.0, 0.0, -10.0]\n[fem]\nmesh = { kind = \"gmsh\", path = \"block.msh\" }\n\
     material = { young = 30e9, poisson = 0.2, density = 2400.0 }\ndamping = 100.0\n\
     fixed = [{ set = \"zmin\" }]\ninterface = { surfaces = [\"zmax\"] }\n";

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
        let mesh = repo("scenarios/drop-on-block-block.msh");
        let mut s = Session::start(
            name,
            CONFIG,
            [env!("CARGO_BIN_EXE_test-participant"), &program],
            &[("block.msh", &mesh)],
        );
        for _ in 0..20 {
            s.round(7e-6);
        }
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                for _ in 0..iters {
                    s.round(7e-6);
                }
                t.elapsed()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, fem_seat);
criterion_main!(benches);
