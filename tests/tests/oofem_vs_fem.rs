//! OOFEM (plugins/oofem) against our FEM (fem-server) in the same seat, on the same mesh (the Gmsh
//! file `scenarios/drop-on-block-block.msh`, or a box of our generator that the OOFEM participant
//! obtains through `fem-server mesh`) with the same dt. Both are lumped-mass central-difference
//! linear-tet codes with C = alpha M; they differ only in how they start from rest with a
//! non-zero load (OOFEM: u_1 = dt^2 F/m, ours: the half step u_1 = dt^2 F/2m). With loads that
//! are zero at the first step the two schemes are the same recurrence, so their results may
//! differ only by floating-point summation order.

mod common;

use std::time::Duration;

use common::*;

fn plugin() -> String {
    repo_path("plugins/oofem/oofem-participant")
}

fn mesh() -> (&'static str, String) {
    (
        "drop-on-block-block.msh",
        shipped_scenario("drop-on-block-block.msh"),
    )
}

/// Runs `text` twice, with OOFEM and with our FEM (the `[fem] command` line removed), next to `files`.
fn both(tag: &str, text: &str, files: &[(&str, String)]) -> (Run, Run) {
    assert!(text.contains("command = [\"OOFEM\"]"));
    let oofem = text.replace(
        "command = [\"OOFEM\"]",
        &format!("command = [\"{}\"]", plugin()),
    );
    let ours = text.replace("command = [\"OOFEM\"]\n", "");
    let o = start_with_files(&format!("{tag}-oofem"), &oofem, files).wait(Duration::from_secs(300));
    o.assert_code(0);
    let r = start_with_files(&format!("{tag}-ours"), &ours, files).wait(Duration::from_secs(120));
    r.assert_code(0);
    (o, r)
}

/// Largest |a - b| over two equally long series, and the largest |b|.
fn max_diff(a: &[f64], b: &[f64]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    (d, b.iter().map(|v| v.abs()).fold(0.0, f64::max))
}

/// The columns `cols` of the two runs' `monitors.csv` agree to 1e-9 of their largest value.
fn assert_monitors_agree(o: &Run, r: &Run, cols: &[&str]) {
    let (mo, mr) = (o.csv("monitors.csv"), r.csv("monitors.csv"));
    for col in cols {
        let (d, m) = max_diff(&csv_column(&mo, col), &csv_column(&mr, col));
        eprintln!("{col}: max difference {d:e}, relative {:e}", d / m);
        assert!(
            m > 0.0 && d <= 1e-9 * m,
            "{col}: max difference {d} against max {m}"
        );
    }
}

/// Drop-on-block with OOFEM in the FEM seat gives the same stone trajectory (speed) and block
/// response (the contact force history, which depends on the block's surface motion) as with our
/// FEM, 4000 steps through the impact and the bounce. The force is zero at the first step, so the
/// schemes coincide and the two runs differ by summation order only: about 1e-16 of the peak
/// force was measured; the bound 1e-9 is far below any difference of method (a different start,
/// damping discretisation or mass lumping shows at 1e-3 or more) and leaves room for the contact's
/// sensitivity to round-off.
#[test]
fn drop_on_block_with_oofem_matches_our_fem() {
    let text = shipped_scenario("drop-on-block-oofem.toml")
        .replace(
            "command = [\"../plugins/oofem/oofem-participant\"]",
            "command = [\"OOFEM\"]",
        )
        .replace("duration = 0.15 ", "steps = 4000\ndt = 7e-6\n#");
    let files = [
        mesh(),
        (
            "drop-on-block-stone.json",
            shipped_scenario("drop-on-block-stone.json"),
        ),
    ];
    let (o, r) = both("dob", &text, &files);
    assert_monitors_agree(&o, &r, &["dem.max_speed", "fem.fext_z"]);
    o.assert_clean();
}

/// The same with coupling windows of two sub-steps on each side (window 1.4e-5 s, every solver
/// step 7e-6 s as above): the OOFEM plugin applies the window's forces through both of its
/// sub-steps as the Rust participant loop does for our FEM, so the two runs again differ by
/// summation order only (bound 1e-9, as above). The impulse the block received over the run then
/// equals the momentum the stone gave up to the contact (checked in `windows.rs` for our FEM).
#[test]
fn drop_on_block_with_oofem_sub_cycling_matches_our_fem() {
    let text = format!(
        "{}\n[coupling]\nwindow = 1.4e-5\ndem_substeps = 2\nfem_substeps = 2\n",
        shipped_scenario("drop-on-block-oofem.toml")
            .replace(
                "command = [\"../plugins/oofem/oofem-participant\"]",
                "command = [\"OOFEM\"]",
            )
            .replace("duration = 0.15 ", "steps = 2000\n#")
    );
    let files = [
        mesh(),
        (
            "drop-on-block-stone.json",
            shipped_scenario("drop-on-block-stone.json"),
        ),
    ];
    let (o, r) = both("dob-win", &text, &files);
    assert!(
        o.read("summary.txt")
            .contains("dem_substeps = 2\nfem_substeps = 2\n")
    );
    assert_monitors_agree(&o, &r, &["dem.max_speed", "fem.fext_z", "dem.momentum_z"]);
    o.assert_clean();
}

/// The OOFEM plugin takes windows granted ahead too (PROTOCOL.md §4, "Windows granted ahead":
/// it waits for the DEM's forces itself and wakes the DEM when its kinematics are out): in both
/// schemes, with two sub-steps on each side, the run monitors, the DEM's series and the plugin's
/// own monitors are byte for byte those of the same run granted in turn
/// (`simulation.grant_ahead = false`); the orchestrator's log says which it did.
#[test]
fn oofem_takes_windows_granted_ahead_with_byte_identical_results() {
    let files = [
        mesh(),
        (
            "drop-on-block-stone.json",
            shipped_scenario("drop-on-block-stone.json"),
        ),
    ];
    for scheme in ["serial", "parallel"] {
        let run = |ahead: bool| {
            let text = format!(
                "{}\n[coupling]\nwindow = 1.4e-5\ndem_substeps = 2\nfem_substeps = 2\n",
                shipped_scenario("drop-on-block-oofem.toml")
                    .replace(
                        "command = [\"../plugins/oofem/oofem-participant\"]",
                        &format!("command = [\"{}\"]", plugin()),
                    )
                    .replace(
                        "duration = 0.15 ",
                        &format!("steps = 1200\nscheme = \"{scheme}\"\ngrant_ahead = {ahead}\n#"),
                    )
            );
            let r = start_with_files(&format!("oofem-ahead-{scheme}-{ahead}"), &text, &files)
                .wait(Duration::from_secs(300));
            r.assert_code(0);
            r
        };
        let (ahead, in_turn) = (run(true), run(false));
        assert!(
            ahead
                .read("logs/orchestrator.log")
                .contains("windows granted ahead")
        );
        assert!(
            in_turn
                .read("logs/orchestrator.log")
                .contains("windows granted in turn (simulation.grant_ahead = false)")
        );
        for f in ["monitors.csv", "dem/monitors.csv", "fem/monitors.csv"] {
            assert!(
                ahead.read(f) == in_turn.read(f),
                "{scheme}: {f} differs between windows granted ahead and in turn"
            );
        }
        // The contact happened within these windows, so the comparison covers forces.
        let fz = csv_column(&ahead.csv("monitors.csv"), "fem.fext_z");
        assert!(fz.iter().any(|f| f.abs() > 100.0), "{scheme}: no impact");
        ahead.assert_clean();
        in_turn.assert_clean();
    }
}

/// The same block, clamped at its base, its top face pushed down by a load that ramps from zero
/// at step 0 to 10 N per node at step 100 (the test DEM in `constant_force` mode records the
/// kinematics it receives). Nodal displacements of OOFEM and our FEM over 400 steps agree to
/// 1e-6 of the largest displacement (the issue's bound; both are the same recurrence here, so the
/// measured difference is round-off).
#[test]
fn ramped_load_displacements_agree_with_oofem() {
    let tp = test_participant();
    let text = format!(
        r#"[simulation]
steps = 400
dt = 7e-6

[dem]
command = ["{tp}"]
constant_force = [0.0, 0.0, -10.0]
ramp_steps = 100

[fem]
command = ["OOFEM"]
mesh = {{ kind = "gmsh", path = "drop-on-block-block.msh" }}
material = {{ young = 30e9, poisson = 0.2, density = 2400.0 }}
damping = 100.0
fixed = [{{ set = "zmin" }}]
interface = {{ surfaces = ["zmax"] }}
"#
    );
    let (o, r) = both("ramp", &text, &[mesh()]);
    let displacements = |run: &Run| -> Vec<f64> {
        let rows = run.csv_rows("dem/kinematics.csv").rows;
        // Columns: step, time, then x y z vx vy vz per node; displacement = x - x(step 0).
        let x0 = rows[0].clone();
        rows.iter()
            .flat_map(|row| {
                let x0 = x0.clone();
                (2..row.len())
                    .filter(move |c| (c - 2) % 6 < 3)
                    .map(move |c| row[c] - x0[c])
            })
            .collect()
    };
    let (d, m) = max_diff(&displacements(&o), &displacements(&r));
    eprintln!(
        "displacements: max difference {d:e} m, largest {m:e} m, relative {:e}",
        d / m
    );
    assert!(m > 1e-9, "the load did not move the block ({m} m)");
    assert!(
        d <= 1e-6 * m,
        "displacements differ by {d} m, largest displacement {m} m"
    );
}

/// A box of our generator (the OOFEM participant takes it from `fem-server mesh`), clamped at its
/// base, under the loads of `[fem]` alone (the test DEM pushes with zero force and records the
/// kinematics): a traction on `zmax` ramped in, a haversine pulse train of pressure on `xmax`, a
/// table-driven traction on the surface of a box set `tip` and a sine nodal load shared by the
/// set's nodes. Every time function is zero at t = 0, so the two schemes are the same recurrence
/// (see the top of this file); the loads are evaluated at t_n for the step t_n -> t_{n+1} in both.
/// Nodal displacements of all boundary nodes over 500 steps agree to 1e-6 of the largest (the
/// issue's bound, as for the ramped nodal load above); measured 4e-11, one ulp of the ~0.3 m
/// coordinates the displacements are taken from.
/// The applied-load monitors `load_x/y/z` (the same lumping and time functions, at t_{n+1}) and
/// `fext_z` agree to 1e-9 of their largest value (measured 1e-13 at most): the two runs' times
/// differ by round-off ((n+1) dt in the orchestrator against our FEM's sum of dt, ~1e-13 of t),
/// which the steepest function (the haversine, ~1e4 1/s) turns into ~1e-12; evaluating a load
/// one step early or late would be off by dt df/dt ~ 1e-2.
#[test]
fn box_surface_loads_displacements_agree_with_oofem() {
    let tp = test_participant();
    let text = format!(
        r#"[simulation]
steps = 500
dt = 2e-6

[dem]
command = ["{tp}"]
constant_force = [0.0, 0.0, 0.0]

[fem]
command = ["OOFEM"]
mesh = {{ kind = "box", min = [0.0, 0.0, 0.0], max = [0.3, 0.2, 0.2], size = 0.05 }}
material = {{ young = 30e9, poisson = 0.2, density = 2400.0 }}
damping = 100.0
fixed = [{{ set = "zmin" }}]
sets = [{{ name = "tip", min = [0.25, 0.0, 0.15], max = [0.3, 0.2, 0.2] }}]
nodal_loads = [{{ set = "tip", force = [0.0, 200.0, 0.0], total = true, function = {{ type = "sine", frequency = 500.0 }} }}]
surface_loads = [
  {{ surface = "zmax", traction = [2e4, 0.0, -1e5], function = {{ type = "ramp", t_end = 4e-4 }} }},
  {{ surface = "xmax", pressure = 5e4, function = {{ type = "haversine", duration = 4e-4, period = 6e-4 }} }},
  {{ surface = "tip", traction = [0.0, 0.0, 1e4], function = {{ type = "table", times = [0.0, 1e-3], values = [0.0, 1.0] }} }},
]
output = {{ displacement = ["zmax"] }}
"#
    );
    let (o, r) = both("box-sl", &text, &[]);
    let displacements = |run: &Run| -> Vec<f64> {
        let rows = run.csv_rows("dem/kinematics.csv").rows;
        let x0 = rows[0].clone();
        rows.iter()
            .flat_map(|row| {
                let x0 = x0.clone();
                (2..row.len())
                    .filter(move |c| (c - 2) % 6 < 3)
                    .map(move |c| row[c] - x0[c])
            })
            .collect()
    };
    let (d, m) = max_diff(&displacements(&o), &displacements(&r));
    eprintln!(
        "displacements: max difference {d:e} m, largest {m:e} m, relative {:e}",
        d / m
    );
    assert!(m > 1e-9, "the loads did not move the block ({m} m)");
    assert!(
        d <= 1e-6 * m,
        "displacements differ by {d} m, largest displacement {m} m"
    );
    let (mo, mr) = (o.csv("monitors.csv"), r.csv("monitors.csv"));
    for col in ["fem.load_x", "fem.load_y", "fem.load_z", "fem.fext_z"] {
        let (d, m) = max_diff(&csv_column(&mo, col), &csv_column(&mr, col));
        eprintln!("{col}: max difference {d:e}, relative {:e}", d / m);
        assert!(
            m > 0.0 && d <= 1e-9 * m,
            "{col}: max difference {d} against max {m}"
        );
    }
    assert!(o.read("fem/mesh.msh").starts_with("$MeshFormat\n2.2 0 8\n"));
    o.assert_clean();
}
