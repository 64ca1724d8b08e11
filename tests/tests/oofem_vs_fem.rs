//! OOFEM (plugins/oofem) against our FEM (fem-server) in the same seat, on the same Gmsh mesh
//! (`scenarios/drop-on-block-block.msh`) with the same dt. Both are lumped-mass central-difference
//! linear-tet codes with C = alpha M; they differ only in how they start from rest with a
//! non-zero load (OOFEM: u_1 = dt^2 F/m, ours: the half step u_1 = dt^2 F/2m). With loads that
//! are zero at the first step the two schemes are the same recurrence, so their results may
//! differ only by floating-point summation order.

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;

fn plugin() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../plugins/oofem/oofem-participant")
        .display()
        .to_string()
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
    let (mo, mr) = (o.read("monitors.csv"), r.read("monitors.csv"));
    for col in ["dem.max_speed", "fem.fext_z"] {
        let (d, m) = max_diff(&csv_column(&mo, col), &csv_column(&mr, col));
        eprintln!("{col}: max difference {d:e}, relative {:e}", d / m);
        assert!(
            m > 0.0 && d <= 1e-9 * m,
            "{col}: max difference {d} against max {m}"
        );
    }
    o.assert_clean();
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
        let text = run.read("dem/kinematics.csv");
        let rows: Vec<Vec<f64>> = text
            .lines()
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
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
