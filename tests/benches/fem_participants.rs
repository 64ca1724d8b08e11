//! Per-step cost of the FEM seat: our `fem-server` against the OOFEM participant
//! (plugins/oofem) and the numpy FEM of the Python kit (plugins/python/examples/numpy_fem.py), on
//! the same 4 x 4 x 4 Kuhn mesh (384 tets, 25 interface nodes: `scenarios/drop-on-block-block.msh`,
//! or the same box generated) and the same dt. The bench process plays the orchestrator through
//! `protocol::coordinator`; the DEM seat is the test participant pushing constant forces, so a
//! round is one serial coupled step: Step to DEM, Done, Step to FEM, Done. All FEM participants
//! do the same work per step (one explicit step, interface kinematics, monitors).
//!
//! Group `dem_seat_resting_cube`: the DEM seat's cost per coupled step, our `dem-server` against
//! YADE (plugins/yade, on the kit), with our `fem-server` in the FEM seat: drop-on-block's cube set
//! down on the block (1 µm above it, Cundall damping 0.3), so that every round has the same
//! contacts: the cube's face on the 8 triangles under it.
//!
//! Group `kit_overhead`: the Python kit's own cost per coupled step. The FEM seat computes
//! nothing, once as the Rust test participant (`verify = false`) and once as a kit participant
//! (tests/python/idle_fem.py); both publish 25 nodes per step.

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

const BOX: &str = "[dem]\nconstant_force = [0.0, 0.0, -10.0]\n[fem]\n\
     mesh = { kind = \"box\", min = [0.0, 0.0, 0.0], max = [0.2, 0.2, 0.2], divisions = [4, 4, 4] }\n\
     material = { young = 30e9, poisson = 0.2, density = 2400.0 }\ndamping = 100.0\n\
     fixed = [{ set = \"zmin\" }]\ninterface = { surfaces = [\"zmax\"] }\n";

const IDLE: &str = "[dem]\nconstant_force = [0.0, 0.0, -10.0]\n[fem]\nnodes = 25\nverify = false\n";

/// A one-line launcher of a kit script (the bench's participants are single programs).
fn kit_launcher(dir: &Path, name: &str, script: &Path) -> String {
    use std::os::unix::fs::PermissionsExt;
    let path = dir.join(name);
    let text = format!(
        "#!/bin/sh\nexec {} {} \"$@\"\n",
        repo("plugins/python/cosim-python").display(),
        script.display()
    );
    std::fs::write(&path, text).expect("write launcher");
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))
        .expect("chmod launcher");
    path.display().to_string()
}

/// Times `s.round(dt)` as one bench function.
fn bench_rounds(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    s: &mut Session,
    dt: f64,
) {
    for _ in 0..20 {
        s.round(dt);
    }
    g.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let t = Instant::now();
            for _ in 0..iters {
                s.round(dt);
            }
            t.elapsed()
        })
    });
}

fn fem_seat(c: &mut Criterion) {
    let ours = Path::new(env!("CARGO_BIN_EXE_test-participant"))
        .with_file_name("fem-server")
        .display()
        .to_string();
    let oofem = repo("plugins/oofem/oofem-participant")
        .display()
        .to_string();
    let tp = env!("CARGO_BIN_EXE_test-participant");
    let launchers = tempfile::tempdir().expect("tempdir");
    let numpy = kit_launcher(
        launchers.path(),
        "numpy-fem",
        &repo("plugins/python/examples/numpy_fem.py"),
    );
    let idle = kit_launcher(
        launchers.path(),
        "idle-fem",
        &repo("tests/python/idle_fem.py"),
    );
    let mesh = repo("scenarios/drop-on-block-block.msh");
    let mut g = c.benchmark_group("coupled_step_384_tets");
    for (name, config, program) in [
        ("fem-server", CONFIG, ours),
        ("oofem", CONFIG, oofem),
        ("numpy-fem", BOX, numpy),
    ] {
        let mut s = Session::start(name, config, [tp, &program], &[("block.msh", &mesh)]);
        bench_rounds(&mut g, name, &mut s, 7e-6);
    }
    g.finish();
    let mut g = c.benchmark_group("kit_overhead");
    for (name, program) in [
        ("rust-test-participant", tp.to_string()),
        ("python-kit", idle),
    ] {
        let mut s = Session::start(name, IDLE, [tp, &program], &[]);
        bench_rounds(&mut g, name, &mut s, 7e-6);
    }
    g.finish();
}

fn dem_seat(c: &mut Criterion) {
    let stones = tempfile::tempdir().expect("tempdir");
    let stone = std::fs::read_to_string(repo("scenarios/drop-on-block-stone.json"))
        .expect("read the stone")
        .replace("[0.1, 0.1, 0.23]", "[0.1, 0.1, 0.225001]")
        .replace("[0.0, 0.0, -1.0]", "[0.0, 0.0, 0.0]");
    let stone_path = stones.path().join("stone.json");
    std::fs::write(&stone_path, stone).expect("write the stone");
    let config = format!(
        "[dem]\ndamping = 0.3\nstones_file = \"stone.json\"\n[[dem.materials]]\nname = \"stone\"\nkn = 1e10\n\
         ks_ratio = 1e-3\nfriction_angle = 0.5\ndensity = 2600.0\nrestitution = 0.3\n{}",
        &BOX[BOX.find("[fem]").expect("[fem] in BOX")..]
    );
    let bin = Path::new(env!("CARGO_BIN_EXE_test-participant"));
    let ours_fem = bin.with_file_name("fem-server").display().to_string();
    let ours_dem = bin.with_file_name("dem-server").display().to_string();
    let yade = repo("plugins/yade/yade-participant").display().to_string();
    let mut g = c.benchmark_group("dem_seat_resting_cube");
    for (name, program) in [("dem-server", ours_dem), ("yade", yade)] {
        let mut s = Session::start(
            name,
            &config,
            [&program, &ours_fem],
            &[("stone.json", &stone_path)],
        );
        bench_rounds(&mut g, name, &mut s, 7e-6);
    }
    g.finish();
}

criterion_group!(benches, fem_seat, dem_seat);
criterion_main!(benches);
