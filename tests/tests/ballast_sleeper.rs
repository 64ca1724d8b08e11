//! The shipped `scenarios/ballast-sleeper-quick.toml` end to end with the real `dem-server` and
//! `fem-server`: a 0.3 m section of a concrete sleeper (half model, y >= 0) laid on a deposited bed
//! of polyhedral ballast, preloaded to 2.5 kN and loaded by two haversine pulses of +10 kN.

mod common;

use std::time::Duration;

use common::*;

const G: f64 = 9.81;

/// Weight of the modelled half section (N): the box [-0.15, 0.15] x [0, 0.15] x [0, 0.2] m of
/// concrete at 2400 kg/m^3 (the test checks that the scenario still says so).
const WEIGHT: f64 = 0.3 * 0.15 * 0.2 * 2400.0 * G;

/// The physical facts on one run of the quick scenario:
/// - the sleeper settles downward under load (its top is lower after the preload than when it
///   was laid, and lower after the pulses than after the preload);
/// - in the quasi-static phase — the final hold at the preload, 0.205-0.23 s, once the sleeper
///   has come to rest (checked: it moves less than 0.25 mm over the window, so the mass damping
///   C = alpha M takes less than 2 % of the load) — the ballast's reaction on the sleeper balances
///   the applied load plus the sleeper's weight within 5 % (the bound; the remainder is
///   the section's bounce on the bed, about 40 Hz, averaged over one period). The preload hold
///   before the pulses is not quasi-static in this thin, fresh bed: the sleeper still seats at
///   ~0.1 m/s there, and C = alpha M takes ~10 % of the load;
/// - no stone leaves the box at any step; no value of any monitor, the cycle report or the FEM
///   history is NaN or infinite.
#[test]
fn quick_ballast_sleeper_settles_balances_and_stays_in_the_box() {
    let r = run_quick("bsq", "");
    check_settles_balances_and_stays_in_the_box(&r);
    let cycles = r.read("cycles.csv");
    assert_eq!(cycles.lines().count(), 3, "cycles.csv:\n{cycles}");
    for row in &r.csv("cycles.csv").rows {
        assert!(row.iter().all(|v| v.is_finite()), "cycles.csv: {row:?}");
    }
    for row in &r.csv("fem/fem_history.csv").rows {
        assert!(
            row.iter().all(|v| v.is_finite()),
            "fem_history.csv: {row:?}"
        );
    }
    let summary = r.read("summary.txt");
    assert!(summary.contains("cycles_completed = 2"), "{summary}");
    // The cycle report's derived figures are there and are numbers (their arithmetic is unit-tested in
    // orchestrator/src/reports/cycles.rs): a bed that carries the pulses has a positive stiffness.
    let k = summary_value(&summary, "stiffness_kN_per_mm");
    assert!(k.is_finite() && k > 0.0, "stiffness {k} kN/mm");
    assert!(
        summary.contains("log_fit.\"fem.zmax_uz\" = { a = "),
        "{summary}"
    );
    for png in ["settlement.png", "reaction-vs-load.png"] {
        assert!(r.out.join(png).exists(), "{png} missing");
    }
    for pvd in ["dem/stones.pvd", "dem/contacts.pvd", "fem/fem.pvd"] {
        assert!(r.read(pvd).contains("<DataSet"), "{pvd} lists no frames");
    }
    // The scenario places the threads (pin_threads = true): all three processes say so, and each
    // participant logs where its step time went.
    for log in ["logs/orchestrator.log", "logs/dem.log", "logs/fem.log"] {
        assert!(r.read(log).contains("threads placed"), "{log}");
    }
    for log in ["logs/dem.log", "logs/fem.log"] {
        assert!(r.read(log).contains("mean wall time per step"), "{log}");
    }
    r.assert_clean();
}

/// The same physical facts with coupling windows (`[coupling] window = "auto"`): the window is
/// the DEM's step and the FEM sub-cycles within it (4 steps here), receiving the mean of the
/// DEM's forces. The quasi-static balance of the final hold must hold as without sub-cycling
/// (the 5 %): a window averages the force over 20 µs, far shorter than the hold.
#[test]
fn quick_ballast_sleeper_with_coupling_windows_settles_and_balances() {
    let r = run_quick("bsq-win", "\n[coupling]\nwindow = \"auto\"\n");
    let summary = r.read("summary.txt");
    assert!(
        summary.contains("dem_substeps = 1\nfem_substeps = "),
        "the FEM should sub-cycle: {summary}"
    );
    check_settles_balances_and_stays_in_the_box(&r);
    r.assert_clean();
}

/// The shipped quick scenario with `extra` appended, run to its end.
fn run_quick(tag: &str, extra: &str) -> Run {
    let text = shipped_scenario("ballast-sleeper-quick.toml");
    for fact in [
        "max = [0.15, 0.15, 0.2]",
        "density = 2400.0 }",
        "t_end = 0.05",
        "count = 2, t_start = 0.1 }",
        "duration = 0.23 ",
    ] {
        assert!(text.contains(fact), "the quick scenario changed: {fact}");
    }
    let r = start_with_files(tag, &format!("{text}{extra}"), &[]).wait(Duration::from_secs(900));
    r.assert_code(0);
    r
}

/// Settlement downward, the final hold's balance and no stone leaving the box (see above).
fn check_settles_balances_and_stays_in_the_box(r: &Run) {
    let csv = r.csv("monitors.csv");
    assert_monitors_finite(&csv);
    let time = csv_column(&csv, "time");
    let uz = csv_column(&csv, "fem.zmax_uz");
    let fz = csv_column(&csv, "dem.fem_fz");
    let load: Vec<f64> = csv_column(&csv, "fem.load_z").iter().map(|l| -l).collect();
    let outside = csv_column(&csv, "dem.outside");
    assert!(
        outside.iter().all(|&n| n == 0.0),
        "{} stones left the box",
        outside.iter().fold(0.0f64, |a, &b| a.max(b))
    );

    let at = |t: f64| uz[time.iter().rposition(|&s| s <= t).unwrap()];
    let (laid, preloaded, end) = (at(0.03), at(0.1), at(0.23));
    assert!(
        laid < 0.0 && preloaded < laid - 1e-4 && end < preloaded - 1e-4,
        "settlement not downward: u_z {laid} m laid, {preloaded} m preloaded, {end} m at the end"
    );

    let (a, b) = (0.205, 0.23);
    let moved = at(b) - at(a);
    assert!(
        moved.abs() < 2.5e-4,
        "the sleeper is not at rest in the final hold: it moved {moved:e} m"
    );
    let reaction = window_mean(&time, &fz, a, b);
    let expected = window_mean(&time, &load, a, b) + WEIGHT;
    println!("[{a}, {b}] s: reaction {reaction:.1} N, load + weight {expected:.1} N");
    assert!(
        ((reaction - expected) / expected).abs() < 0.05,
        "[{a}, {b}] s: reaction {reaction:.1} N, load + weight {expected:.1} N"
    );
}

/// Issue 7: a quick ballast–sleeper run whose DEM is killed (-9) mid-run, resumed from its latest
/// checkpoint, gives bit for bit the monitors (orchestrator's, DEM's own) and FEM history of an
/// uninterrupted run of the same steps, and keeps its DEM output series free of doubled rows.
/// Exact equality is the claim: both solvers are deterministic for a given thread count and the
/// checkpoints hold their whole state (stones with contact histories, FEM fields).
#[test]
fn quick_ballast_sleeper_resumes_bit_identically_after_kill_9() {
    let text = shipped_scenario("ballast-sleeper-quick.toml")
        .replace(
            "duration = 0.23 ",
            "steps = 3000\ncheckpoint_interval = 1000\n#",
        )
        .replace("output_interval = 5000 ", "output_interval = 500 ");
    let files = ["monitors.csv", "dem/monitors.csv", "fem/fem_history.csv"];
    let reference: Vec<String> = {
        let r = start_with_files("bsq-ref", &text, &[]).wait(Duration::from_secs(900));
        r.assert_code(0);
        files.iter().map(|f| r.read(f)).collect()
    };
    let running = start_with_files("bsq-kill", &text, &[]);
    running.wait_for_lines("monitors.csv", 2300, Duration::from_secs(900));
    let pid = running.participant_pid("dem");
    // SAFETY: plain syscall on a participant the test's orchestrator started.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let r = running.wait(Duration::from_secs(60));
    r.assert_code(4);
    r.assert_clean();
    r.resume();
    for (f, want) in files.iter().zip(&reference) {
        assert!(
            r.read(f) == *want,
            "{f}: the resumed run differs from the uninterrupted one"
        );
    }
    let pvd = r.read("dem/stones.pvd");
    assert_eq!(
        pvd.matches("<DataSet").count(),
        7,
        "stones.pvd should list the frames of steps 0, 500, ..., 3000 once each:\n{pvd}"
    );
    r.assert_clean();
}

/// Issue 18: with no checkpoint key in the scenario, a run still writes coupled checkpoints
/// (every `checkpoint_period` of wall time, 300 s by default; here 1 s, from the command line,
/// so that a test-sized run has some), and `orchestrator resume` continues it after a kill -9 of
/// any of its three processes to the CSVs of an uninterrupted run, byte for byte. The reference
/// run, at the default period, writes none: checkpoints do not change the results. After the
/// orchestrator itself is killed, its participants exit on their own and the resumed run's
/// start removes what the dead run left in shared memory.
#[test]
fn quick_ballast_sleeper_resumes_after_kill_9_of_any_process_with_default_checkpoints() {
    let text = shipped_scenario("ballast-sleeper-quick.toml")
        .replace("duration = 0.23 ", "steps = 4000\n#")
        .replace("output_interval = 5000 ", "output_interval = 1000 ");
    assert!(
        !text.contains("checkpoint_"),
        "the quick scenario sets a checkpoint key"
    );
    let files = ["monitors.csv", "dem/monitors.csv", "fem/fem_history.csv"];
    let reference: Vec<String> = {
        let r = start_with_files("bsq-dref", &text, &[]).wait(Duration::from_secs(900));
        r.assert_code(0);
        assert!(r.checkpoints().is_empty(), "a checkpoint within 300 s");
        files.iter().map(|f| r.read(f)).collect()
    };
    for victim in ["orchestrator", "dem", "fem"] {
        let running = start_with_args(
            &format!("bsq-d{victim}"),
            &text,
            &[],
            &["--checkpoint-period", "1"],
        );
        // Killed once there is a checkpoint and well after it.
        let t = std::time::Instant::now();
        loop {
            let ck = running.out.join("checkpoints");
            let any = std::fs::read_dir(&ck)
                .map(|d| {
                    d.flatten()
                        .any(|e| e.file_name().to_string_lossy().starts_with("step-"))
                })
                .unwrap_or(false);
            let rows = std::fs::read_to_string(running.out.join("monitors.csv"))
                .map(|s| s.lines().count())
                .unwrap_or(0);
            if any && rows > 2500 {
                break;
            }
            assert!(
                rows < 3900 && t.elapsed() < Duration::from_secs(600),
                "{victim}: no checkpoint before step 2500 ({rows} rows)"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        let pids = ["dem", "fem"].map(|r| running.participant_pid(r));
        let pid = match victim {
            "orchestrator" => running.child.id() as i32,
            role => running.participant_pid(role),
        };
        // SAFETY: plain syscall on a process the test started.
        unsafe { libc::kill(pid, libc::SIGKILL) };
        let r = running.wait(Duration::from_secs(60));
        match victim {
            "orchestrator" => {
                assert_eq!(r.code, None);
                for p in pids {
                    assert!(
                        wait_gone(p, Duration::from_secs(2)).is_some(),
                        "pid {p} runs on"
                    );
                }
            }
            _ => r.assert_code(4),
        }
        r.resume();
        for (f, want) in files.iter().zip(&reference) {
            assert!(
                r.read(f) == *want,
                "{victim} killed: {f} of the resumed run differs from the uninterrupted one"
            );
        }
        r.assert_clean();
    }
}
