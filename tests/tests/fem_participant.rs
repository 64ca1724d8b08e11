//! End-to-end tests of `fem-server` as a participant: the real FEM in the FEM seat, the test
//! participant in the DEM seat pushing every interface node with a constant force
//! (`constant_force`) and recording the kinematics it receives. These check the coupling
//! contract (which nodes, which forces, which step), not the FEM's physics, which the `fem`
//! crate's validation tests cover.

mod common;

use common::*;

/// A 1 x 0.2 x 0.2 m concrete bar, 10 x 2 x 2 hexahedra, clamped at x = 0; the interface is the
/// end face x = 1 (3 x 3 = 9 nodes).
fn bar(sim: &str, fem_extra: &str) -> String {
    let fem = bin("fem-server").display().to_string();
    let tp = test_participant();
    format!(
        r#"[simulation]
{sim}

[dem]
command = ["{tp}"]
constant_force = [0.0, 0.0, -2.0]

[fem]
command = ["{fem}"]
mesh = {{ kind = "box", min = [0.0, 0.0, 0.0], max = [1.0, 0.2, 0.2], divisions = [10, 2, 2] }}
material = {{ young = 30e9, poisson = 0.2, density = 2400.0 }}
fixed = [{{ set = "xmin" }}]
interface = {{ surfaces = ["xmax"] }}
{fem_extra}
"#
    )
}

/// Serial scheme: the FEM's total external load is exactly the sum of the DEM's forces (9 nodes
/// x -2 N) from step 0 on (the same floating-point values are added, so equality is exact); the
/// DEM receives the 9 nodes of the end face, at x = 1 in the reference state.
#[test]
fn forces_arrive_on_the_interface_nodes() {
    let r = run("fem-serial", &bar("steps = 50", ""));
    r.assert_code(0);
    let csv = r.csv("monitors.csv");
    let fz = csv_column(&csv, "fem.fext_z");
    assert_eq!(fz.len(), 50);
    assert!(fz.iter().all(|&f| f == -18.0), "{fz:?}");
    let kin = r.csv_rows("dem/kinematics.csv");
    let first = &kin.rows[0];
    // step, time, then x y z vx vy vz per node.
    assert_eq!(first.len(), 2 + 9 * 6);
    for node in 0..9 {
        assert_eq!(
            first[2 + node * 6],
            1.0,
            "node {node} is not on the end face"
        );
        assert_eq!(&first[2 + node * 6 + 3..2 + node * 6 + 6], &[0.0, 0.0, 0.0]);
    }
    // The end face moves down under the downward push (after 50 steps, ~0.7 ms).
    let last = kin.rows.last().unwrap();
    assert!((0..9).all(|n| last[2 + n * 6 + 2] < first[2 + n * 6 + 2]));
    r.assert_clean();
}

/// Parallel scheme: at the first step the FEM has no DEM forces yet (Jacobi lag of one step), so
/// its external load is zero there and the full load afterwards.
#[test]
fn parallel_scheme_lags_the_forces_by_one_step() {
    let r = run(
        "fem-parallel",
        &bar("steps = 20\nscheme = \"parallel\"", ""),
    );
    r.assert_code(0);
    let fz = csv_column(&r.csv("monitors.csv"), "fem.fext_z");
    assert_eq!(fz[0], 0.0);
    assert!(fz[1..].iter().all(|&f| f == -18.0), "{fz:?}");
    r.assert_clean();
}

/// A key the FEM does not know is refused by `orchestrator check`, naming the key and line; a
/// missing mesh file stops `orchestrator run` at setup with exit code 2, naming the file.
#[test]
fn bad_fem_configuration_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.toml");
    std::fs::write(&p, bar("steps = 5", "dampnig = 3.0")).unwrap();
    let o = std::process::Command::new(bin("orchestrator"))
        .arg("check")
        .arg(&p)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("dampnig") && e.contains("fem: "), "{e}");

    let text = bar("steps = 5", "").replace(
        r#"mesh = { kind = "box", min = [0.0, 0.0, 0.0], max = [1.0, 0.2, 0.2], divisions = [10, 2, 2] }"#,
        r#"mesh = { kind = "gmsh", path = "no-such-mesh.msh" }"#,
    );
    let r = run("fem-nomesh", &text);
    r.assert_code(2);
    r.assert_message(&["fem participant failed during setup", "no-such-mesh.msh"]);
    r.assert_clean();
}
