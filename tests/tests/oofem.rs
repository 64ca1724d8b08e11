//! End-to-end tests of the OOFEM participant (`plugins/oofem`) in the FEM seat of a real
//! orchestrator run. The DEM seat is the test participant as a load source: it pushes every
//! interface node with a constant force and records the kinematics it receives in
//! `dem/kinematics.csv` (`step,time,x0,y0,z0,vx0,vy0,vz0,x1,...`); the FEM results are checked
//! against analytic values of the method (central differences with lumped masses, and the static
//! limit of linear tetrahedra under a uniaxial stress state).
//!
//! The first test to run creates the OOFEM participant's Python environment through its own
//! launcher (pip from PyPI on a fresh machine; about a minute), as CI must.

mod common;

use std::collections::HashMap;
use std::time::Duration;

use common::*;
use fem::mesh::{Mesh, tet_volume};

/// A file of the plugin folder.
fn plugin(rel: &str) -> String {
    repo_path(&format!("plugins/oofem/{rel}"))
}

/// The DEM seat: the Rust test participant in its `constant_force` mode (so the DEM side of
/// every exchange is the Rust protocol implementation, the FEM side the Python one).
fn dem_command() -> String {
    test_participant().to_string()
}

/// Creates the OOFEM participant's virtual environment once per test process, through the
/// launcher (it takes an flock, so concurrent first uses are safe anyway).
fn ensure_venv() {
    prepare_once(
        "creating the OOFEM participant's environment",
        &plugin("oofem-participant"),
        &["--help"],
    );
}

/// A scenario with the OOFEM participant in the FEM seat: `sim` are `[simulation]` lines, `fem`
/// the `[fem]` lines besides `command`, `force` the DEM's constant nodal force (N).
fn scenario(sim: &str, force: [f64; 3], fem: &str) -> String {
    format!(
        "[simulation]\n{sim}\n\n[dem]\ncommand = [\"{}\"]\nconstant_force = [{:?}, {:?}, {:?}]\n\n\
         [fem]\ncommand = [\"{}\"]\n{fem}\n",
        dem_command(),
        force[0],
        force[1],
        force[2],
        plugin("oofem-participant")
    )
}

// ---- a structured tetrahedral box mesh (the FEM's own mesher), written as Gmsh 2.2 or 4.1 ----

/// Box [0, size] cut into n[0] x n[1] x n[2] cubes of 6 tets each (`fem`'s Kuhn split), with the
/// boundary faces of each side as surfaces `xmin` ... `zmax`.
fn box_mesh(size: [f64; 3], n: [usize; 3]) -> Mesh {
    fem::mesh::boxmesh::box_mesh([0.0; 3], size, n).expect("box mesh")
}

/// The mesh as Gmsh 2.2 ASCII (`fem`'s writer).
fn msh22(mesh: &Mesh) -> String {
    fem::mesh::gmsh::msh22_text(mesh)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Signed volume of tet `t` of the mesh (m^3).
fn volume_of(mesh: &Mesh, t: [u32; 4]) -> f64 {
    let p = t.map(|i| mesh.nodes[i as usize]);
    tet_volume(p[0], p[1], p[2], p[3])
}

/// Lumped nodal masses rho V / 4 summed over each node's tets (kg).
fn lumped_masses(mesh: &Mesh, density: f64) -> Vec<f64> {
    let mut m = vec![0.0; mesh.nodes.len()];
    for &t in &mesh.tets {
        let v = volume_of(mesh, t);
        for i in t {
            m[i as usize] += density * v / 4.0;
        }
    }
    m
}

/// Interface nodes as the FEM numbers them: the nodes of the chosen boundary surfaces (all if
/// `sides` is empty), in ascending mesh order.
fn interface_nodes(mesh: &Mesh, sides: &[&str]) -> Vec<usize> {
    let mut v: Vec<usize> = mesh
        .surfaces
        .iter()
        .filter(|(name, _)| sides.is_empty() || sides.contains(&name.as_str()))
        .flat_map(|(_, tris)| tris.iter().flatten().map(|&i| i as usize))
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// Rows of `dem/kinematics.csv`: (step, time, per node [x, y, z, vx, vy, vz]).
fn kinematics(r: &Run) -> Vec<(u64, f64, Vec<[f64; 6]>)> {
    r.csv_rows("dem/kinematics.csv")
        .rows
        .iter()
        .map(|row| {
            let vals = &row[2..];
            assert_eq!(vals.len() % 6, 0, "row length");
            let nodes = vals
                .chunks(6)
                .map(|c| [c[0], c[1], c[2], c[3], c[4], c[5]])
                .collect();
            (row[0] as u64, row[1], nodes)
        })
        .collect()
}

const YOUNG: f64 = 1.0e7;
const POISSON: f64 = 0.25;
const DENSITY: f64 = 1000.0;

fn material() -> String {
    format!("material = {{ young = {YOUNG:?}, poisson = {POISSON:?}, density = {DENSITY:?} }}")
}

/// Relative error of `got` against `want`.
fn rel(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

/// Rows 0 and 1 of a free block pushed at every boundary node: x_0 = X and v = 0 exactly; x_1 - X
/// = dt^2 F / m and v_{1/2} = dt F / m per node, m = rho V / 4 summed over the node's tets
/// (central differences from rest with lumped masses: the stiffness does not act on u_0 = 0).
/// The comparison loses only the digits of x - X (|X| / |u| ~ 1e3 here, so ~1e-13 relative)
/// plus a few ulps in the mass sums and OOFEM's solve; 1e-10 leaves a margin of 1000 over that
/// and is still far below any error of the method (a wrong factor 1/2 at the start, a
/// consistent mass or a wrong node mapping would all be off by more than 1e-2).
#[test]
fn serial_first_step_from_rest_is_dt2_f_over_lumped_mass() {
    ensure_venv();
    let mesh = box_mesh([0.3, 0.2, 0.2], [3, 2, 2]);
    let dt = 1e-4;
    let force = [3.0e3, -2.0e3, 5.0e3];
    let text = scenario(
        &format!("steps = 2\ndt = {dt:?}"),
        force,
        &format!(
            "mesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}",
            material()
        ),
    );
    let r = start_with_files("oofem-first", &text, &[("block.msh", msh22(&mesh))])
        .wait(Duration::from_secs(60));
    r.assert_code(0);
    let rows = kinematics(&r);
    assert_eq!(rows.len(), 2, "one row per DEM step");
    let iface = interface_nodes(&mesh, &[]);
    let mass = lumped_masses(&mesh, DENSITY);
    assert!(
        iface.len() < mesh.nodes.len(),
        "the block must have interior nodes"
    );
    let (step0, step1) = (&rows[0], &rows[1]);
    assert_eq!((step0.0, step1.0), (0, 1));
    assert_eq!(step0.2.len(), iface.len(), "interface node count");
    let mut worst: f64 = 0.0;
    for (k, &a) in iface.iter().enumerate() {
        let x = mesh.nodes[a];
        assert_eq!(
            step0.2[k],
            [x[0], x[1], x[2], 0.0, 0.0, 0.0],
            "x_0 of node {a}"
        );
        for c in 0..3 {
            let u = step1.2[k][c] - x[c];
            let want_u = dt * dt * force[c] / mass[a];
            let want_v = dt * force[c] / mass[a];
            worst = worst
                .max(rel(u, want_u))
                .max(rel(step1.2[k][3 + c], want_v));
        }
    }
    println!(
        "first step: worst relative error {worst:.3e} over {} nodes",
        iface.len()
    );
    assert!(worst < 1e-10, "worst relative error {worst:e}");
    r.assert_clean();
}

/// The parallel scheme: FEM step n uses the DEM forces of step n-1, none at step 0. So from rest
/// x_1 = X exactly, and x_2 - X = dt^2 F / m (K u_1 = 0), with the same tolerance argument as
/// the serial test. Checks the n-1 force tagging end to end.
#[test]
fn parallel_scheme_lags_the_forces_by_one_step() {
    ensure_venv();
    let mesh = box_mesh([0.3, 0.2, 0.2], [3, 2, 2]);
    let dt = 1e-4;
    let force = [-4.0e3, 1.0e3, 2.0e3];
    let text = scenario(
        &format!("steps = 3\ndt = {dt:?}\nscheme = \"parallel\""),
        force,
        &format!(
            "mesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}",
            material()
        ),
    );
    let r = start_with_files(
        "oofem-par",
        &text,
        &[("block.msh", fem::mesh::gmsh::msh41_text(&mesh))],
    )
    .wait(Duration::from_secs(60));
    r.assert_code(0);
    let rows = kinematics(&r);
    assert_eq!(rows.len(), 3);
    let iface = interface_nodes(&mesh, &[]);
    let mass = lumped_masses(&mesh, DENSITY);
    let mut worst: f64 = 0.0;
    for (k, &a) in iface.iter().enumerate() {
        let x = mesh.nodes[a];
        assert_eq!(
            rows[1].2[k],
            [x[0], x[1], x[2], 0.0, 0.0, 0.0],
            "x_1 of node {a}"
        );
        for c in 0..3 {
            worst = worst.max(rel(rows[2].2[k][c] - x[c], dt * dt * force[c] / mass[a]));
        }
    }
    println!("parallel: worst relative error of u_2 {worst:.3e}");
    assert!(worst < 1e-10, "worst relative error {worst:e}");
    r.assert_clean();
}

/// Damped static limit of a bar L x W x H fixed at x = 0 under a total axial end load P.
///
/// Supports on the symmetry planes (u_x = 0 on x = 0, u_y = 0 on y = 0, u_z = 0 on z = 0) admit
/// the uniaxial state u_x = sigma x / E, u_y = -nu sigma y / E, u_z = -nu sigma z / E, which
/// linear tets represent exactly. The DEM puts the same force on each end-face node, which is
/// not the consistent load of a uniform traction, so the end face does not stay plane; but by
/// Betti's theorem the mean of u_x over the end face weighted by the consistent traction
/// weights (area / 3 per triangle vertex, / A) equals P L / (E A) exactly for the static FE
/// solution, whatever the distribution of the same total load.
///
/// The dynamic run approaches it under mass-proportional damping alpha = 2 omega_1 (omega_1 =
/// pi c / 2L, the bar's first axial mode, c = sqrt(E / rho)): each mode decays at least like
/// (1 + omega_1 t) exp(-0.85 omega_1 t) (the 0.85 covers a discrete omega_1 a few % below the
/// continuum one, which makes that mode slightly overdamped). Run to omega_1 t = 25, the
/// residual is below 26 exp(-21) ~ 2e-8 of the static value; the tolerance 1e-7 is that bound
/// with a factor of 5 for the transient's initial amplitude (at most twice the static value
/// for a step load) and round-off.
#[test]
fn damped_bar_reaches_the_static_end_displacement() {
    ensure_venv();
    let (l, w, h) = (1.0, 0.1, 0.1);
    let mesh = box_mesh([l, w, h], [10, 2, 2]);
    let f = 10.0;
    let end = interface_nodes(&mesh, &["xmax"]);
    let p = f * end.len() as f64;
    let c = (YOUNG / DENSITY).sqrt();
    let omega1 = std::f64::consts::PI * c / (2.0 * l);
    let duration = 25.0 / omega1;
    let text = scenario(
        &format!("duration = {duration:?}"),
        [f, 0.0, 0.0],
        &format!(
            "mesh = {{ kind = \"gmsh\", path = \"bar.msh\" }}\n{}\ndamping = {:?}\n\
             fixed = [{{ set = \"xmin\", components = \"x\" }}, {{ set = \"ymin\", components = \"y\" }}, \
             {{ set = \"zmin\", components = \"z\" }}]\ninterface = {{ surfaces = [\"xmax\"] }}\n\
             output = {{ displacement = [\"xmax\"] }}",
            material(),
            2.0 * omega1
        ),
    );
    let r = start_with_files(
        "oofem-bar",
        &text,
        &[("bar.msh", fem::mesh::gmsh::msh41_text(&mesh))],
    )
    .wait(Duration::from_secs(90));
    r.assert_code(0);
    let rows = kinematics(&r);
    let last = rows.last().expect("rows");
    assert!(
        omega1 * last.1 > 24.9,
        "the run ended at omega_1 t = {}",
        omega1 * last.1
    );
    // Consistent traction weights of the end-face nodes.
    let area = w * h;
    let mut weight: HashMap<usize, f64> = HashMap::new();
    for t in &mesh.surfaces["xmax"] {
        let p3 = t.map(|i| mesh.nodes[i as usize]);
        let n = cross(sub(p3[1], p3[0]), sub(p3[2], p3[0]));
        let a = 0.5 * dot(n, n).sqrt();
        for &i in t {
            *weight.entry(i as usize).or_default() += a / 3.0 / area;
        }
    }
    let wsum: f64 = weight.values().sum();
    assert!((wsum - 1.0).abs() < 1e-12, "weights sum to {wsum}");
    let mean: f64 = end
        .iter()
        .enumerate()
        .map(|(k, a)| weight[a] * (last.2[k][0] - mesh.nodes[*a][0]))
        .sum();
    let want = p * l / (YOUNG * area);
    println!(
        "bar: weighted end u_x {mean:.9e} m, P L / (E A) = {want:.9e} m, relative error {:.2e}, {} steps",
        rel(mean, want),
        rows.len()
    );
    assert!(
        rel(mean, want) < 1e-7,
        "relative error {:e}",
        rel(mean, want)
    );
    // The fext monitors (named as our FEM names them) sum the applied loads: exactly P in x (a
    // sum of equal doubles, exact to a few ulps), nothing else.
    let mon = r.csv("fem/monitors.csv");
    let last_row = mon.rows.last().unwrap();
    let col = |name: &str| last_row[mon.column_index(name).unwrap_or_else(|e| panic!("{e}"))];
    assert!(rel(col("fext_x"), p) < 1e-14, "fext_x = {}", col("fext_x"));
    assert_eq!((col("fext_y"), col("fext_z")), (0.0, 0.0));
    let header = &mon.header;
    assert!(
        header.iter().any(|h| h == "xmax_ux"),
        "monitor names: {header:?}"
    );
    r.assert_clean();
}

/// `orchestrator check` runs the participant's own validation: a valid `[fem]` table passes; an
/// unknown key, keys of our FEM that OOFEM cannot honour (the nonlinear mode, a non-zero
/// prescribed displacement) and an invalid time function are refused with messages that name
/// the file, the line and the key. No tolerance: exit codes and messages.
#[test]
fn bad_fem_keys_are_refused_by_check() {
    ensure_venv();
    let mesh = box_mesh([0.3, 0.2, 0.2], [3, 2, 2]);
    let files = [("block.msh", msh22(&mesh))];
    let good = format!(
        "mesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}",
        material()
    );
    let (code, _, stderr) = check_with_files(&scenario("steps = 1", [0.0; 3], &good), &files);
    assert_eq!(code, Some(0), "valid scenario refused:\n{stderr}");

    let text = scenario(
        "steps = 1",
        [0.0; 3],
        &format!("{good}\nyoung_modulus = 3e9"),
    );
    let (code, _, stderr) = check_with_files(&text, &files);
    assert_eq!(code, Some(2), "stderr:\n{stderr}");
    assert!(
        stderr.contains("scenario.toml:12: fem.young_modulus: unknown key"),
        "stderr:\n{stderr}"
    );

    let text = scenario("steps = 1", [0.0; 3], &format!("{good}\nnonlinear = true"));
    let (code, _, stderr) = check_with_files(&text, &files);
    assert_eq!(code, Some(2), "stderr:\n{stderr}");
    assert!(
        stderr.contains("scenario.toml:12: fem.nonlinear: the geometrically nonlinear mode (nonlinear = true) is not supported"),
        "stderr:\n{stderr}"
    );

    let text = scenario(
        "steps = 1",
        [0.0; 3],
        &format!("{good}\nfixed = [{{ set = \"zmin\", value = [0.0, 0.0, 1e-3] }}]"),
    );
    let (code, _, stderr) = check_with_files(&text, &files);
    assert_eq!(code, Some(2), "stderr:\n{stderr}");
    assert!(
        stderr.contains("scenario.toml:12: fem.fixed[0].value: a non-zero prescribed displacement is not supported"),
        "stderr:\n{stderr}"
    );

    // A time function is validated with the Rust FEM's message, naming the key.
    let text = scenario(
        "steps = 1",
        [0.0; 3],
        &format!(
            "{good}\nsurface_loads = [{{ surface = \"xmax\", pressure = 1e3, \
             function = {{ type = \"haversine\", duration = 0.02, period = 0.01 }} }}]"
        ),
    );
    let (code, _, stderr) = check_with_files(&text, &files);
    assert_eq!(code, Some(2), "stderr:\n{stderr}");
    assert!(
        stderr.contains(
            "scenario.toml:12: fem.surface_loads[0].function: haversine period 0.01 s is shorter than its duration 0.02 s"
        ),
        "stderr:\n{stderr}"
    );

    let text = scenario(
        "steps = 1",
        [0.0; 3],
        &format!("{good}\nfixed = [{{ set = \"nowhere\" }}]"),
    );
    let (code, _, stderr) = check_with_files(&text, &files);
    assert_eq!(code, Some(2), "stderr:\n{stderr}");
    assert!(
        stderr.contains("fem.fixed[0].set: no node set or surface named 'nowhere'"),
        "stderr:\n{stderr}"
    );
}

/// An exception raised inside OOFEM's step (through its force assembly, `inject_failure_at`)
/// becomes Failed{Solver} at that step; the orchestrator stops the DEM and exits with code 3
/// (participant failed) naming the participant, step and cause, and nothing is left behind. The
/// DEM saw the kinematics of steps 0 to 3 only.
#[test]
fn oofem_exception_mid_run_fails_the_run_cleanly() {
    ensure_venv();
    let mesh = box_mesh([0.3, 0.2, 0.2], [3, 2, 2]);
    let text = scenario(
        "steps = 10\ndt = 1e-4",
        [1.0, 0.0, 0.0],
        &format!(
            "mesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}\ninject_failure_at = 3",
            material()
        ),
    );
    let r = start_with_files("oofem-fail", &text, &[("block.msh", msh22(&mesh))])
        .wait(Duration::from_secs(60));
    r.assert_code(3);
    r.assert_message(&[
        "fem participant failed at step 3 (solver error)",
        "OOFEM step 3 raised",
    ]);
    assert_eq!(kinematics(&r).len(), 4);
    r.assert_clean();
}

/// Checkpoints are not implemented by the OOFEM participant, and it says so in Ready: a scenario
/// that asks for `checkpoint_interval` is refused after setup, before the first step, with exit 2
/// (bad scenario) naming the scenario file, the key and the FEM; nothing is stepped and the run
/// folder stays valid.
#[test]
fn checkpoint_interval_is_refused_before_the_first_step() {
    ensure_venv();
    let mesh = box_mesh([0.3, 0.2, 0.2], [3, 2, 2]);
    let text = scenario(
        "steps = 6\ndt = 1e-4\ncheckpoint_interval = 2",
        [1.0, 0.0, 0.0],
        &format!(
            "mesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}",
            material()
        ),
    );
    let r = start_with_files("oofem-ckpt", &text, &[("block.msh", msh22(&mesh))])
        .wait(Duration::from_secs(60));
    r.assert_code(2);
    r.assert_message(&[
        "scenario.toml: simulation.checkpoint_interval = 2: the fem participant cannot checkpoint (it says so in Ready)",
    ]);
    assert!(r.csv("monitors.csv").rows.is_empty(), "a step was taken");
    r.assert_folder_valid();
    r.assert_clean();
}

/// A participant that cannot checkpoint (the OOFEM participant says so in Ready) runs a
/// scenario with the default periodic checkpoints to the end: they are off for the run, with a
/// warning (here a period of a microsecond would make one due at every boundary), and a Ctrl-C
/// then ends the run as interrupted (exit 130) without a checkpoint, with both participants
/// stopped in order.
#[test]
fn a_participant_that_cannot_checkpoint_runs_with_default_checkpoints_and_ctrl_c() {
    ensure_venv();
    let mesh = box_mesh([0.3, 0.2, 0.2], [3, 2, 2]);
    let fem = format!(
        "mesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}",
        material()
    );
    let files = [("block.msh", msh22(&mesh))];
    let text = scenario("steps = 40\ndt = 1e-4", [1.0, 0.0, 0.0], &fem);
    let r = start_with_args(
        "oofem-period",
        &text,
        &files,
        &["--checkpoint-period", "1e-6"],
    )
    .wait(Duration::from_secs(120));
    r.assert_code(0);
    assert!(
        r.stderr
            .contains("the fem participant cannot checkpoint (it says so in Ready)"),
        "{}",
        r.stderr
    );
    r.assert_clean();

    let text = scenario("steps = 1000000\ndt = 1e-4", [1.0, 0.0, 0.0], &fem);
    let running = start_with_files("oofem-sigint", &text, &files);
    running.wait_for_lines("monitors.csv", 20, Duration::from_secs(120));
    // SAFETY: plain syscall on the orchestrator the test started.
    unsafe { libc::kill(running.child.id() as i32, libc::SIGINT) };
    let r = running.wait(Duration::from_secs(60));
    r.assert_code(130);
    assert!(r.stderr.contains("cannot checkpoint"), "{}", r.stderr);
    r.assert_clean();
}

/// The orchestrator killed (-9): a Python participant it did not start itself (the OOFEM
/// participant, detached by its launcher into its own session with init as its parent, so
/// neither a parent-death signal nor its parent-pid check can tell) exits on its own through
/// its check of the orchestrator's iceoryx2 node, within 2 s.
#[test]
fn a_detached_python_participant_exits_when_the_orchestrator_is_killed() {
    ensure_venv();
    let mesh = box_mesh([0.3, 0.2, 0.2], [3, 2, 2]);
    let text = format!(
        "[simulation]\nsteps = 1000000\ndt = 1e-4\n\n[dem]\ncommand = [\"{}\"]\nconstant_force = [1.0, 0.0, 0.0]\n\n[fem]\ncommand = {}\nmesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}\n",
        dem_command(),
        detached(&plugin("oofem-participant")),
        material()
    );
    let running = start_with_files("oofem-orch-kill", &text, &[("block.msh", msh22(&mesh))]);
    running.wait_for_lines("monitors.csv", 20, Duration::from_secs(120));
    let fem = running.connected_pid("fem");
    let orchestrator = running.child.id() as i32;
    assert_ne!(
        parent_of(fem),
        orchestrator,
        "the OOFEM participant is not detached"
    );
    // SAFETY: plain syscall on the orchestrator the test started.
    unsafe { libc::kill(orchestrator, libc::SIGKILL) };
    let r = running.wait(Duration::from_secs(10));
    assert_eq!(r.code, None, "the orchestrator was not killed");
    let took = wait_gone(fem, Duration::from_secs(2));
    assert!(
        took.is_some(),
        "the OOFEM participant (pid {fem}) still runs 2 s after the orchestrator was killed"
    );
    eprintln!("OOFEM participant gone {took:?} after the orchestrator's kill");
}

/// Forces tagged with the wrong step (the test DEM tags those of step 3 as step 4) are refused
/// by the OOFEM participant's header check with the same code and message as the Rust side's
/// (WrongStep; the orchestrator exits 6, protocol violation), and the run stops cleanly.
#[test]
fn wrong_force_tag_is_refused_like_the_rust_side() {
    ensure_venv();
    let mesh = box_mesh([0.3, 0.2, 0.2], [3, 2, 2]);
    let text = scenario(
        "steps = 10\ndt = 1e-4",
        [1.0, 0.0, 0.0],
        &format!(
            "mesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}",
            material()
        ),
    )
    .replace("constant_force", "wrong_tag_at = 3\nconstant_force");
    let r = start_with_files("oofem-tag", &text, &[("block.msh", msh22(&mesh))])
        .wait(Duration::from_secs(60));
    r.assert_code(6);
    r.assert_message(&[
        "fem participant failed at step 3",
        "forces sample from dem is tagged step 4, expected step 3",
    ]);
    r.assert_clean();
}

/// OOFEM's own step estimate for a mesh without supports: 2 / sqrt(max_i K_ii / M_ii) over all
/// dofs, with K_ii = sum over the node's tets of V ((lambda + mu) g_i^2 + mu |g|^2) (g the
/// gradient of the node's shape function) and M_ii the lumped mass.
fn diagonal_step_estimate(mesh: &Mesh) -> f64 {
    let lambda = YOUNG * POISSON / ((1.0 + POISSON) * (1.0 - 2.0 * POISSON));
    let mu = YOUNG / (2.0 * (1.0 + POISSON));
    let mass = lumped_masses(mesh, DENSITY);
    let mut k = vec![[0.0; 3]; mesh.nodes.len()];
    for &t in &mesh.tets {
        let v = volume_of(mesh, t);
        for a in 0..4 {
            // grad N_a = (normal of the opposite face, towards node a) * area * 2 / (6 V)
            let q: Vec<[f64; 3]> = (0..4)
                .filter(|&b| b != a)
                .map(|b| mesh.nodes[t[b] as usize])
                .collect();
            let mut n = cross(sub(q[1], q[0]), sub(q[2], q[0]));
            if dot(n, sub(mesh.nodes[t[a] as usize], q[0])) < 0.0 {
                n = n.map(|x| -x);
            }
            let g = n.map(|x| x / (6.0 * v));
            for c in 0..3 {
                k[t[a] as usize][c] += v * ((lambda + mu) * g[c] * g[c] + mu * dot(g, g));
            }
        }
    }
    let max = k
        .iter()
        .zip(&mass)
        .flat_map(|(kk, m)| kk.map(|x| x / m))
        .fold(0.0, f64::max);
    2.0 / max.sqrt()
}

/// `reduct` makes the participant report OOFEM's own estimate reduct * 2 / sqrt(max K_ii/M_ii)
/// as its critical step; with `dt_safety = 1` the orchestrator runs exactly that step, which
/// the time column of the kinematics shows. The test computes the estimate independently from
/// the mesh; the two differ only by summation order, a few ulps, so 1e-12 is a wide margin.
/// A `critical_dt` above that cap is refused at setup (OOFEM would shorten the step silently).
#[test]
fn reduct_uses_oofems_estimate_and_critical_dt_above_it_is_refused() {
    ensure_venv();
    let mesh = box_mesh([0.3, 0.2, 0.2], [3, 2, 2]);
    let cap = diagonal_step_estimate(&mesh);
    let text = scenario(
        "steps = 2\ndt_safety = 1.0",
        [1.0, 0.0, 0.0],
        &format!(
            "mesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}\nreduct = 0.5",
            material()
        ),
    );
    let r = start_with_files("oofem-reduct", &text, &[("block.msh", msh22(&mesh))])
        .wait(Duration::from_secs(60));
    r.assert_code(0);
    let rows = kinematics(&r);
    let dt = rows[1].1;
    println!(
        "reduct 0.5: dt {dt:e} s, 0.5 x diagonal estimate {:e} s",
        0.5 * cap
    );
    assert!(
        rel(dt, 0.5 * cap) < 1e-12,
        "dt {dt:e}, expected {:e}",
        0.5 * cap
    );
    r.assert_clean();

    let text = scenario(
        "steps = 2",
        [1.0, 0.0, 0.0],
        &format!(
            "mesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}\ncritical_dt = {:?}",
            material(),
            1.01 * cap
        ),
    );
    let r = start_with_files("oofem-cap", &text, &[("block.msh", msh22(&mesh))])
        .wait(Duration::from_secs(60));
    r.assert_code(3);
    r.assert_message(&[
        "fem participant failed during setup (setup error)",
        "is above OOFEM's own cap",
    ]);
    r.assert_clean();
}

/// A step at OOFEM's own diagonal estimate (reduct 1, which the OOFEM notes saw blow up) is
/// beyond the stability limit 2/omega_max: omega_max^2 >= max K_ii/M_ii, the Rayleigh quotient
/// of a unit vector, and the top mode of a tet mesh is spread over neighbouring nodes (on this
/// mesh the power iteration gives a ratio of 1.31). Central differences then grow by a factor
/// |lambda| ~ 4.6 per step (lambda + 1/lambda = 2 - (omega_max dt)^2), so the state overflows
/// within about 500 of the 2000 steps allowed. The participant's own finiteness check must turn
/// that into Failed{NonFinite} before anything non-finite reaches the DEM.
#[test]
fn divergence_is_reported_as_non_finite() {
    ensure_venv();
    let mesh = box_mesh([0.3, 0.2, 0.2], [3, 2, 2]);
    let cap = diagonal_step_estimate(&mesh);
    let text = scenario(
        "steps = 2000\ndt_safety = 1.0",
        [1.0, 0.0, 0.0],
        &format!(
            "mesh = {{ kind = \"gmsh\", path = \"block.msh\" }}\n{}\ncritical_dt = {cap:?}",
            material()
        ),
    );
    let r = start_with_files("oofem-nan", &text, &[("block.msh", msh22(&mesh))])
        .wait(Duration::from_secs(60));
    r.assert_code(3);
    r.assert_message(&["(non-finite value)", "the step diverged"]);
    println!("divergence: {}", r.stderr.lines().last().unwrap_or(""));
    r.assert_clean();
}
