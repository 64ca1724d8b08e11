//! End-to-end tests of the Python participant kit (`plugins/python`, `cosim_kit`) through its two
//! examples, in real orchestrator runs: the numpy FEM (`examples/numpy_fem.py`) in the FEM seat
//! against our DEM, and the toy ball DEM (`examples/ball_dem.py`) in the DEM seat against our FEM.
//! Both are started through the kit's launcher `cosim-python`, which creates the kit's Python
//! environment on first use (pip from PyPI on a fresh machine, about 20 s), as a user's run does.

mod common;

use std::time::{Duration, Instant};

use common::*;

/// A file of the kit's folder.
fn kit(rel: &str) -> String {
    repo_path(&format!("plugins/python/{rel}"))
}

/// The `command = [...]` line of a kit example.
fn command(example: &str) -> String {
    format!(
        "command = [\"{}\", \"{}\"]",
        kit("cosim-python"),
        kit(&format!("examples/{example}"))
    )
}

/// Creates the kit's environment once per test process, through its launcher (which takes an
/// flock, so concurrent first uses are safe anyway).
fn ensure_venv() {
    prepare_once(
        "creating the kit's Python environment",
        &kit("cosim-python"),
        &[&kit("examples/numpy_fem.py"), "--help"],
    );
}

/// drop-on-block (scenarios/drop-on-block.toml: a 5 cm stone dropped face-down at 1 m/s onto a
/// 20 cm block clamped at its base; impact at about 4.9 ms) for `steps` steps of 5e-6 s, with
/// `sim` added to `[simulation]` and `fem_command` (a `command = ...` line, or nothing for our FEM)
/// in `[fem]`.
fn drop_on_block(
    steps: u64,
    sim: &str,
    fem_command: &str,
) -> (String, Vec<(&'static str, String)>) {
    let text = format!(
        "[simulation]\nsteps = {steps}\ndt = 5e-6\nstep_timeout = 30\n{sim}\n\n\
         [dem]\ndamping = 0.0\nstones_file = \"stone.json\"\n\n\
         [[dem.materials]]\nname = \"stone\"\nkn = 1e10\nks_ratio = 1e-3\nfriction_angle = 0.5\n\
         density = 2600.0\nrestitution = 0.3\n\n\
         [fem]\n{fem_command}\n\
         mesh = {{ kind = \"box\", min = [0.0, 0.0, 0.0], max = [0.2, 0.2, 0.2], divisions = [4, 4, 4] }}\n\
         material = {{ young = 30e9, poisson = 0.2, density = 2400.0 }}\n\
         damping = 100.0\nfixed = [{{ set = \"zmin\" }}]\ninterface = {{ surfaces = [\"zmax\"] }}\n"
    );
    let stone = shipped_scenario("drop-on-block-stone.json");
    (text, vec![("stone.json", stone)])
}

/// Largest |a - b| over two equally long series, and the largest |b|.
fn max_diff(a: &[f64], b: &[f64]) -> (f64, f64) {
    assert_eq!(a.len(), b.len(), "series of different lengths");
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let m = b.iter().map(|y| y.abs()).fold(0.0, f64::max);
    (d, m)
}

/// The numpy FEM against our FEM in the same seat, on drop-on-block with the same mesh (the same
/// Kuhn split of the same 4 x 4 x 4 box, nodes in the same order) and dt: both are lumped-mass
/// central-difference linear tets with C = alpha M and the same half-kick start, so the two runs
/// are the same recurrence and may differ only by floating-point summation order (1e-16 of the
/// peak force measured). The bound 1e-9 of the largest value is far below any difference of method
/// (another start, damping discretisation or mass lumping shows at 1e-3 or more) and leaves room
/// for the contact's sensitivity to round-off. 1400 steps cover the fall, the impact (from step
/// 977) and the rebound. In both schemes: serial granted ahead (the default), and parallel granted
/// in turn, whose first window the kit gives the held (zero) load.
#[test]
fn numpy_fem_example_matches_our_fem_on_drop_on_block() {
    ensure_venv();
    for sim in ["", "scheme = \"parallel\""] {
        let (text, files) = drop_on_block(1400, sim, &command("numpy_fem.py"));
        let np = start_with_files("kit-numpy", &text, &files).wait(Duration::from_secs(120));
        np.assert_code(0);
        np.assert_clean();
        let (text, files) = drop_on_block(1400, sim, "");
        let ours = start_with_files("kit-ours", &text, &files).wait(Duration::from_secs(60));
        ours.assert_code(0);
        let (a, b) = (np.csv("monitors.csv"), ours.csv("monitors.csv"));
        for col in ["dem.fem_fz", "fem.fext_z", "dem.max_speed", "fem.kinetic"] {
            let (d, m) = max_diff(&csv_column(&a, col), &csv_column(&b, col));
            assert!(m > 0.0, "{col} is zero throughout ({sim}): no impact?");
            assert!(
                d <= 1e-9 * m,
                "{col} ({sim}): differs by {d:e}, largest {m:e}"
            );
        }
        // The example's critical step bounds omega_max by the largest element eigenvalue
        // (Irons: never below the global one), our FEM estimates it by power iteration (from
        // below): with the same safety factor the example's step is never the larger.
        let crit = |log: &str, key: &str| -> f64 {
            let at = log
                .find(key)
                .unwrap_or_else(|| panic!("no '{key}' in\n{log}"))
                + key.len();
            let num: String = log[at..]
                .chars()
                .take_while(|c| c.is_ascii_digit() || "+-.e".contains(*c))
                .collect();
            num.parse().unwrap_or_else(|e| panic!("'{num}': {e}"))
        };
        let mine = crit(&np.read("logs/fem.log"), "critical dt ");
        let theirs = crit(&ours.read("logs/fem.log"), "critical_dt=");
        assert!(
            mine > 0.0 && mine <= theirs,
            "numpy {mine:e} s, ours {theirs:e} s"
        );
    }
}

/// The toy ball DEM in the DEM seat, three sub-steps per window (coupling windows): a 3 cm ball
/// dropped at 1 m/s onto our FEM block bounces off it. The kit publishes the mean of the
/// sub-steps' nodal forces, so the impulse the FEM received over the run, the sum of `fem.fext_z`
/// times the window, equals the momentum the ball gave up to the contact, -(p_z(T) - p_z(0) -
/// m g T) from the ball's own symplectic-Euler momentum. Both are sums of the same forces in
/// another order, so they agree to round-off: 1e-9 of the impulse (a kit that sent the last
/// sub-step's force, or the sum, would be off by tens of per cent or a factor 3).
#[test]
fn ball_dem_example_gives_the_fem_the_impulse_it_takes_from_the_ball() {
    ensure_venv();
    let (r, window) = (0.03, 6e-6);
    let text = format!(
        "[simulation]\nsteps = 2500\nstep_timeout = 30\n\n\
         [coupling]\nwindow = {window:?}\ndem_substeps = 3\n\n\
         [dem]\n{}\nradius = {r:?}\ncentre = [0.1, 0.1, 0.235]\nvelocity = [0.0, 0.0, -1.0]\n\
         stiffness = 1e7\ndensity = 2600.0\n\n\
         [fem]\nmesh = {{ kind = \"box\", min = [0.0, 0.0, 0.0], max = [0.2, 0.2, 0.2], divisions = [4, 4, 4] }}\n\
         material = {{ young = 30e9, poisson = 0.2, density = 2400.0 }}\n\
         damping = 100.0\nfixed = [{{ set = \"zmin\" }}]\ninterface = {{ surfaces = [\"zmax\"] }}\n",
        command("ball_dem.py")
    );
    let run = start_with_files("kit-ball", &text, &[]).wait(Duration::from_secs(120));
    run.assert_code(0);
    run.assert_clean();
    let m = run.csv("monitors.csv");
    let mass = 2600.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let received = assert_impulse_balance(&m, window, mass, -1.0, -9.81, 0.1);
    // The DEM's own monitor of the force on the FEM is the window's mean too.
    let dem: f64 = csv_column(&m, "dem.fem_fz").iter().sum::<f64>() * window;
    assert!(
        (dem - received).abs() <= 1e-9 * received.abs(),
        "{dem} vs {received}"
    );
}

/// The numpy FEM writes checkpoints through the kit (its own state in the folder, the kit's held
/// load beside it). The orchestrator is killed (-9) after the checkpoint at step 1000, which falls
/// inside the impact (steps 977 to 1053): in the parallel scheme the DEM's forces of step 999
/// are then in flight, and the kit takes them in before writing (PROTOCOL.md §4, Checkpoint).
/// `orchestrator resume` from there gives monitors byte-identical to the uninterrupted run.
#[test]
fn numpy_fem_example_resumes_byte_identically_from_a_checkpoint_inside_the_impact() {
    ensure_venv();
    let (text, files) = drop_on_block(
        1500,
        "scheme = \"parallel\"\ncheckpoint_interval = 1000",
        &command("numpy_fem.py"),
    );
    let whole = start_with_files("kit-whole", &text, &files).wait(Duration::from_secs(120));
    whole.assert_code(0);

    let running = start_with_files("kit-cut", &text, &files);
    let ckpt = running.out.join("checkpoints/step-1000/run.toml");
    let t0 = Instant::now();
    while !ckpt.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no checkpoint at step 1000"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // SAFETY: plain syscall on the orchestrator the test started.
    unsafe { libc::kill(running.child.id() as i32, libc::SIGKILL) };
    let cut = running.wait(Duration::from_secs(30));
    let ckpt = cut.out.join("checkpoints/step-1000");
    assert!(
        ckpt.join("numpy_fem.npz").exists(),
        "no state of the numpy FEM in {}",
        ckpt.display()
    );
    // The kit's held load (a .npy file: a text header up to its first newline, then the f64
    // values) is not zero: the checkpoint fell inside the impact, with forces in flight.
    let npy = std::fs::read(ckpt.join("cosim_kit_held_forces.npy")).expect("the kit's held forces");
    let data = &npy[npy.iter().position(|&b| b == b'\n').expect("npy header") + 1..];
    let largest = data
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()).abs())
        .fold(0.0, f64::max);
    assert!(
        largest > 1.0,
        "the held load is {largest} N at most: no contact at the checkpoint"
    );
    cut.resume();
    let (got, want) = (cut.read("monitors.csv"), whole.read("monitors.csv"));
    if let Some((i, (g, w))) = got
        .lines()
        .zip(want.lines())
        .enumerate()
        .find(|(_, (g, w))| g != w)
    {
        panic!(
            "monitors.csv differs from the uninterrupted run at line {}:\n{g}\n{w}",
            i + 1
        );
    }
    assert_eq!(
        got.lines().count(),
        want.lines().count(),
        "monitors.csv row count"
    );
}

/// Bad keys of a kit participant's table are refused in run mode as Failed{Config} in answer to
/// Setup (PROTOCOL.md §1): exit 2, naming the scenario file, the line and the key; nothing is
/// left behind.
#[test]
fn bad_keys_of_a_kit_participant_fail_setup_with_file_line_and_key() {
    ensure_venv();
    let (text, files) = drop_on_block(10, "", &command("numpy_fem.py"));
    let text = text.replace("damping = 100.0", "damping = 100.0\nyoung_modulus = 3e9");
    let r = start_with_files("kit-badkey", &text, &files).wait(Duration::from_secs(60));
    r.assert_code(2);
    r.assert_message(&[
        "fem participant failed during setup (configuration error)",
        "scenario.toml:24: fem.young_modulus: unknown key",
    ]);
    r.assert_clean();
}

/// A kit participant in a zenoh run (which the kit does not speak): it exits before Hello with
/// the reason, and the orchestrator names it (exit 4, the participant exited without a word),
/// instead of an argument error about options it does not know.
#[test]
fn kit_participant_refuses_a_zenoh_run_saying_why() {
    ensure_venv();
    let (text, files) = drop_on_block(10, "transport = \"zenoh\"", &command("numpy_fem.py"));
    let text = format!("{text}\n[simulation.zenoh]\nlisten = \"tcp/127.0.0.1:7441\"\n");
    let r = start_with_files("kit-zenoh", &text, &files).wait(Duration::from_secs(60));
    r.assert_code(4);
    r.assert_message(&[
        "fem participant exited with code 2",
        "--transport zenoh: the Python kit speaks iceoryx2 only",
    ]);
    r.assert_clean();
}

/// The kit's checks on receipt, unit-tested in Python against fake iceoryx2 samples
/// (plugins/python/tests/test_transport.py): every check of the Rust side with its failure code
/// and its message word for word, for data and for commands.
#[test]
fn kit_checks_on_receipt_match_the_rust_side() {
    ensure_venv();
    let o = std::process::Command::new(kit("cosim-python"))
        .arg(kit("tests/test_transport.py"))
        .stdin(std::process::Stdio::null())
        .output()
        .expect("run the kit's unit tests");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
