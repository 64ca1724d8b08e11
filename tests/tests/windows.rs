//! Coupling windows (sub-cycling, PROTOCOL.md §4 "Coupling windows") end to end with the real
//! `dem-server` and `fem-server` on the shipped drop-on-block scenario: a 5 cm cube (m = 0.325 kg)
//! dropped at 1 m/s onto a clamped concrete block (contact of about 0.6 ms from 5 ms on).

mod common;

use std::time::Duration;

use common::*;

/// The window of these tests (s): a round value under the FEM's critical step (8.1e-6 s; the
/// DEM's is 5.7e-5 s), so that either side can take one step of it or several.
const W: f64 = 7e-6;

/// Gravity of the DEM (m/s², z up).
const G: f64 = -9.81;

/// The shipped scenario for `duration` seconds, with `extra` appended (a `[coupling]` table) and
/// `dt` in `[simulation]` if given.
fn scenario(duration: f64, dt: Option<f64>, extra: &str) -> String {
    let text = shipped_scenario("drop-on-block.toml");
    let from = "duration = 0.15 ";
    assert!(text.contains(from), "drop-on-block.toml changed");
    let sim = match dt {
        Some(dt) => format!("duration = {duration}\ndt = {dt:e} "),
        None => format!("duration = {duration} "),
    };
    format!("{}\n{extra}\n", text.replace(from, &sim))
}

fn run_drop(tag: &str, text: &str) -> Run {
    let stone = shipped_scenario("drop-on-block-stone.json");
    let r = start_with_files(tag, text, &[("drop-on-block-stone.json", stone)])
        .wait(Duration::from_secs(120));
    r.assert_code(0);
    r
}

fn coupling(dem: u32, fem: u32) -> String {
    format!("[coupling]\nwindow = {W:e}\ndem_substeps = {dem}\nfem_substeps = {fem}")
}

/// A window of one step each is the version-1 scheme exactly: the orchestrator's monitors, the
/// DEM's own series and the FEM history are byte for byte those of a plain run at dt = window.
#[test]
fn a_window_of_one_step_each_is_byte_identical_to_the_plain_scheme() {
    let plain = run_drop("win-plain", &scenario(0.01, Some(W), ""));
    let window = run_drop("win-one", &scenario(0.01, None, &coupling(1, 1)));
    for f in ["monitors.csv", "dem/monitors.csv", "fem/fem_history.csv"] {
        assert!(
            plain.read(f) == window.read(f),
            "{f} differs between the plain run and a window of one step"
        );
    }
    assert!(!window.read("summary.txt").contains("substeps"));
    plain.assert_clean();
    window.assert_clean();
}

/// Windows granted ahead (PROTOCOL.md §4, "Windows granted ahead": each participant waits for
/// the other's data and wakes it directly, the orchestrator off the serial window's path) change
/// who waits for whom, never which data a window uses: in both schemes, with sub-steps on both
/// sides and output files along the way, the monitors, the DEM's own series and the FEM history
/// are byte for byte those of the same run with every window granted in turn
/// (`simulation.grant_ahead = false`). The orchestrator's log says which it did.
#[test]
fn windows_granted_ahead_are_byte_identical_to_windows_granted_in_turn() {
    for scheme in ["serial", "parallel"] {
        let text = |ahead: bool| {
            scenario(0.01, None, &coupling(2, 2)).replace(
                "duration = 0.01 ",
                &format!("duration = 0.01\nscheme = \"{scheme}\"\ngrant_ahead = {ahead} "),
            )
        };
        let ahead = run_drop(&format!("win-ahead-{scheme}"), &text(true));
        let in_turn = run_drop(&format!("win-turn-{scheme}"), &text(false));
        let said = |r: &Run, what: &str| {
            let log = r.read("logs/orchestrator.log");
            assert!(
                log.contains(what),
                "{scheme}: the log lacks {what:?}:\n{log}"
            );
        };
        said(&ahead, "windows granted ahead");
        said(
            &in_turn,
            "windows granted in turn (simulation.grant_ahead = false)",
        );
        for f in ["monitors.csv", "dem/monitors.csv", "fem/fem_history.csv"] {
            assert!(
                ahead.read(f) == in_turn.read(f),
                "{scheme}: {f} differs between windows granted ahead and in turn"
            );
        }
        ahead.assert_clean();
        in_turn.assert_clean();
    }
}

/// The stones' linear momentum change over the impact, less gravity's share, and the impulse the
/// block received: (stone, block) vectors (N·s). The stone's is P(n1) − P(n0) − m·g·(t1 − t0)
/// between the window before the first contact and the one after the last (the DEM's
/// `momentum_*` monitors at those windows' ends); the block's is minus the sum of the coupling
/// load the FEM applied in the windows between, each for the window's length.
fn impulses(r: &Run) -> ([f64; 3], [f64; 3]) {
    let csv = r.csv("monitors.csv");
    let time = csv_column(&csv, "time");
    let contacts = csv_column(&csv, "dem.contacts");
    let first = contacts.iter().position(|&c| c > 0.0).expect("no impact");
    let last = contacts.iter().rposition(|&c| c > 0.0).unwrap();
    assert!(last + 1 < contacts.len(), "still in contact at the end");
    let (n0, n1) = (first - 1, last + 1);
    let mass = 0.05f64.powi(3) * 2600.0;
    let mut stone = [0.0; 3];
    let mut block = [0.0; 3];
    for (c, axis) in ["x", "y", "z"].iter().enumerate() {
        let p = csv_column(&csv, &format!("dem.momentum_{axis}"));
        let g = if c == 2 { G } else { 0.0 };
        stone[c] = p[n1] - p[n0] - mass * g * (time[n1] - time[n0]);
        let f = csv_column(&csv, &format!("fem.fext_{axis}"));
        block[c] = -f[n0 + 1..=n1].iter().sum::<f64>() * W;
    }
    (stone, block)
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Impulse balance with sub-cycling on either side: the DEM hands over the mean of its k
/// sub-steps' forces, which the FEM applies for the whole window, so the impulse the block
/// receives equals the momentum the stone lost to the contact, Σ F_i·h = mean·window, for DEM
/// sub-steps 1, 2, 4, 8 and FEM sub-steps 1, 2, 4. The two sides are computed independently (the
/// stone's momentum by the DEM's integrator, the block's load by the FEM), so only round-off
/// separates them: about 1e-16 per sub-step and node over ~100 windows, far below the 1e-9
/// relative asked. Without averaging (the last sub-step's force handed over) the balance fails by
/// the force's change within a window, percents during an impact.
#[test]
fn the_impulse_the_stone_gives_is_the_impulse_the_block_receives_for_any_substeps() {
    for (dem, fem) in [(1, 1), (2, 1), (4, 1), (8, 1), (1, 2), (1, 4)] {
        let r = run_drop(
            &format!("win-imp-{dem}-{fem}"),
            &scenario(0.012, None, &coupling(dem, fem)),
        );
        if (dem, fem) != (1, 1) {
            let s = r.read("summary.txt");
            assert!(
                s.contains(&format!("dem_substeps = {dem}\nfem_substeps = {fem}\n")),
                "{s}"
            );
        }
        let (stone, block) = impulses(&r);
        let diff = norm([
            stone[0] - block[0],
            stone[1] - block[1],
            stone[2] - block[2],
        ]);
        println!("dem {dem} fem {fem}: stone {stone:?} N s, block {block:?} N s");
        assert!(
            norm(block) > 0.3,
            "impulse {block:?} N s is too small for a 0.325 kg stone at 1 m/s"
        );
        assert!(
            diff <= 1e-9 * norm(block),
            "dem {dem} fem {fem}: stone {stone:?} N s, block {block:?} N s"
        );
        r.assert_clean();
    }
}

/// What sub-cycling gives up, measured: the impact with the DEM at h = W/4 in both runs, the
/// FEM at h (a plain run) or at one step of the window W = 4h (the DEM taking 4 sub-steps). The
/// contact lasts T_c ≈ 0.6 ms = 86 windows.
/// - Contact duration: both ends of the contact are resolved to a window in the sub-cycled run's
///   monitors, so the durations differ by at most 2W (2.3 % of T_c).
/// - Impulse over the impact and rebound speed: integrals of the force over the contact; the FEM
///   sees that force as a constant over each window instead of per step, which shifts the block's
///   response by at most a window: bound W/T_c = 1.2 %.
/// - Peak force (of the window means, the force the FEM receives; the plain run's fine steps are
///   averaged over the same windows): the flat face's impact makes the normal dashpot jump at the
///   first contact, so the peak is the force of the first full window, and that depends on how
///   fast the block's surface gives way in it. With sub-cycling the DEM moves the surface at the
///   velocity of the window's start. A top node of the block carries m_s ≈ 0.15 kg (each 5 cm
///   element's 0.3 kg spread over its 8 corners, 4 elements per top node) and accelerates at
///   a_s = F/m_s under the force, so the dashpot, c = 2ζ√(m·K) = 1.44e3 N·s/m (ζ = 0.358 for
///   e = 0.3; K = kn·A = 5e9 N/m³ (the pair in series) × 2.5e-3 m²), sees a relative velocity
///   wrong by up to a_s·W: a force error of at most c·W/m_s = 1.44e3 × 7e-6 / 0.15 = 7 % of F.
#[test]
fn a_sub_cycled_impact_agrees_with_the_fine_one_within_what_the_window_gives_up() {
    let h = W / 4.0;
    let fine = run_drop("win-fine", &scenario(0.012, Some(h), ""));
    let sub = run_drop("win-sub4", &scenario(0.012, None, &coupling(4, 1)));
    let fz = |r: &Run| csv_column(&r.csv("monitors.csv"), "dem.fem_fz");
    let contact = |r: &Run| {
        let c = csv_column(&r.csv("monitors.csv"), "dem.contacts");
        let first = c.iter().position(|&c| c > 0.0).unwrap();
        let last = c.iter().rposition(|&c| c > 0.0).unwrap();
        (first, last)
    };
    let (f_fine, f_sub) = (fz(&fine), fz(&sub));
    let windowed: Vec<f64> = f_fine
        .chunks(4)
        .map(|c| c.iter().sum::<f64>() / 4.0)
        .collect();
    let peak = |f: &[f64]| f.iter().fold(0.0f64, |a, &b| a.max(-b));
    let (p_fine, p_sub) = (peak(&windowed), peak(&f_sub));
    let ((a0, a1), (b0, b1)) = (contact(&fine), contact(&sub));
    let (t_fine, t_sub) = ((a1 - a0 + 1) as f64 * h, (b1 - b0 + 1) as f64 * W);
    let (j_fine, j_sub) = (
        -f_fine.iter().sum::<f64>() * h,
        -f_sub.iter().sum::<f64>() * W,
    );
    // Rebound speed at the same time after the bounce (8 ms), when both stones are in flight.
    let speed_at = |r: &Run, dt: f64| {
        let s = csv_column(&r.csv("monitors.csv"), "dem.max_speed");
        s[(8e-3 / dt).round() as usize]
    };
    let (v_fine, v_sub) = (speed_at(&fine, h), speed_at(&sub, W));
    println!(
        "peak {p_fine:.1} / {p_sub:.1} N, contact {t_fine:e} / {t_sub:e} s, impulse {j_fine:.6} / {j_sub:.6} N s, rebound {v_fine:.6} / {v_sub:.6} m/s"
    );
    let tc = t_fine;
    assert!((t_sub - t_fine).abs() <= 2.0 * W, "contact durations");
    assert!(((j_sub - j_fine) / j_fine).abs() <= W / tc, "impulses");
    assert!(
        ((v_sub - v_fine) / v_fine).abs() <= W / tc,
        "rebound speeds"
    );
    assert!(((p_sub - p_fine) / p_fine).abs() <= 0.07, "peak forces");
    fine.assert_clean();
    sub.assert_clean();
}

/// A sub-step count whose step exceeds the participant's critical step is refused before the
/// first step, naming the key; `coupling.window` and `simulation.dt` together are refused by
/// `orchestrator check`.
#[test]
fn unstable_substeps_and_a_double_step_are_refused_by_name() {
    let r = start_with_files(
        "win-bad",
        &scenario(0.01, None, "[coupling]\nwindow = 5e-5\nfem_substeps = 2"),
        &[(
            "drop-on-block-stone.json",
            shipped_scenario("drop-on-block-stone.json"),
        )],
    )
    .wait(Duration::from_secs(60));
    r.assert_code(2);
    r.assert_message(&[
        "coupling.fem_substeps = 2 gives fem steps of 2.5e-5 s",
        "above the fem participant's critical time step",
    ]);
    let (code, _, stderr) =
        check_with_files(&scenario(0.01, Some(W), "[coupling]\nwindow = 7e-6"), &[]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("give either simulation.dt or coupling.window, not both"),
        "{stderr}"
    );
}

/// Checkpoints and resume at window boundaries: a sub-cycled run (DEM 2, FEM 4 sub-steps per
/// window) whose DEM is killed (-9) mid-run and resumed from its latest checkpoint gives the
/// monitors, the DEM's own series and the FEM history of an uninterrupted run byte for byte, and
/// the resumed run keeps the window and sub-steps it was checkpointed with.
#[test]
fn a_sub_cycled_run_resumes_bit_identically_after_kill_9() {
    let text = scenario(0.01, None, &coupling(2, 4)).replace(
        "duration = 0.01 ",
        "steps = 20000\ncheckpoint_interval = 5000\n#",
    );
    let stone = || {
        [(
            "drop-on-block-stone.json",
            shipped_scenario("drop-on-block-stone.json"),
        )]
    };
    let files = ["monitors.csv", "dem/monitors.csv", "fem/fem_history.csv"];
    let reference: Vec<String> = {
        let r = start_with_files("win-ref", &text, &stone()).wait(Duration::from_secs(300));
        r.assert_code(0);
        files.iter().map(|f| r.read(f)).collect()
    };
    let running = start_with_files("win-kill", &text, &stone());
    running.wait_for_lines("monitors.csv", 12000, Duration::from_secs(300));
    let pid = running.participant_pid("dem");
    // SAFETY: plain syscall on a participant the test's orchestrator started.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let r = running.wait(Duration::from_secs(60));
    if r.code == Some(0) {
        panic!("the run ended before the kill; make it longer");
    }
    r.assert_code(4);
    r.resume();
    for (f, want) in files.iter().zip(&reference) {
        assert!(
            r.read(f) == *want,
            "{f}: the resumed run differs from the uninterrupted one"
        );
    }
    let s = r.read("summary.txt");
    assert!(s.contains("dem_substeps = 2\nfem_substeps = 4\n"), "{s}");
    r.assert_clean();
}
