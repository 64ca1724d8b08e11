//! End-to-end tests of the protocol and the orchestrator with real processes: the orchestrator
//! binary drives two test participants (tests/src/bin/test_participant.rs), which exchange
//! arrays of known content and check every value, so corruption or an off-by-one step fails
//! the run. Faults are injected through the participants' scenario tables.

mod common;

use std::time::Duration;

use common::*;

/// Serial scheme: DEM step n ends before FEM step n begins, and FEM step n ends before DEM step
/// n+1 begins (timestamps from CLOCK_MONOTONIC, shared by both processes). One interface node.
#[test]
fn serial_order_with_one_node() {
    let r = run(
        "serial",
        &scenario("steps = 40\ndt = 1e-3", "", "nodes = 1"),
    );
    r.assert_code(0);
    let (dem, fem) = (r.order("dem"), r.order("fem"));
    assert_eq!((dem.len(), fem.len()), (40, 40));
    for n in 0..40 {
        assert_eq!((dem[n].0, fem[n].0), (n as u64, n as u64));
        assert!(
            dem[n].2 < fem[n].1,
            "DEM {n} must end before FEM {n} begins"
        );
        if n + 1 < 40 {
            assert!(
                fem[n].2 < dem[n + 1].1,
                "FEM {n} must end before DEM {} begins",
                n + 1
            );
        }
    }
    // One CSV row per step; the FEM's checksum counts steps plus the (checked) forces' sums.
    let csv = r.read("monitors.csv");
    assert_eq!(csv.lines().count(), 41);
    assert!(r.read("dem/finished") == "ok" && r.read("fem/finished") == "ok");
    r.assert_clean();
}

/// Parallel (Jacobi) scheme: step n of either side begins only after both ended step n-1, and
/// the two sides really overlap. Each side "works" 3 ms per step, so on two cores the steps
/// overlap; the test asserts overlap in most steps, not all, because the machine is shared.
#[test]
fn parallel_order_overlaps() {
    let r = run(
        "parallel",
        &scenario(
            "steps = 30\ndt = 1e-3\nscheme = \"parallel\"",
            "work_us = 3000",
            "work_us = 3000\nnodes = 50",
        ),
    );
    r.assert_code(0);
    let (dem, fem) = (r.order("dem"), r.order("fem"));
    let mut overlapping = 0;
    for n in 0..30 {
        if n > 0 {
            let prev_end = dem[n - 1].2.max(fem[n - 1].2);
            assert!(
                dem[n].1 > prev_end && fem[n].1 > prev_end,
                "step {n} began before both ended step {}",
                n - 1
            );
        }
        if dem[n].1 < fem[n].2 && fem[n].1 < dem[n].2 {
            overlapping += 1;
        }
    }
    assert!(
        overlapping >= 15,
        "only {overlapping} of 30 steps overlapped"
    );
    r.assert_clean();
}

/// 200 000 interface nodes: every element of interface, kinematics and forces arrives intact
/// (the participants compare each value exactly against the known pattern).
#[test]
fn data_integrity_with_200k_nodes() {
    let r = run(
        "big",
        &scenario("steps = 5\ndt = 1e-3", "", "nodes = 200000"),
    );
    r.assert_code(0);
    r.assert_clean();
}

#[test]
fn wrong_step_tag_is_refused() {
    let r = run(
        "tag",
        &scenario("steps = 20\ndt = 1e-3", "wrong_tag_at = 3", ""),
    );
    r.assert_code(6);
    r.assert_message(&[
        "fem participant failed at step 3",
        "forces sample from dem is tagged step 4, expected step 3",
    ]);
    r.assert_clean();
}

#[test]
fn protocol_version_mismatch_is_refused() {
    // A version-1 peer (before coupling windows) is refused, naming both versions.
    let r = run(
        "version",
        &scenario("steps = 5\ndt = 1e-3", "announce_version = 1", ""),
    );
    r.assert_code(6);
    r.assert_message(&[
        "dem participant",
        "speaks protocol version 1, this orchestrator speaks version 2",
    ]);
    r.assert_clean();
}

#[test]
fn crash_is_detected() {
    let r = run(
        "crash",
        &scenario("steps = 20\ndt = 1e-3", "", "crash_at = 4"),
    );
    r.assert_code(4);
    r.assert_message(&["fem participant was killed by signal 6 (SIGABRT) at step 4"]);
    r.assert_clean();
}

/// kill -9 from outside in the middle of a run: stopped within a few seconds, named.
#[test]
fn kill_9_mid_run_is_detected() {
    let running = start(
        "kill9",
        &scenario("steps = 100000\ndt = 1e-3", "work_us = 500", ""),
    );
    running.wait_for_lines("dem/order.log", 40, Duration::from_secs(20));
    let pid: i32 = std::fs::read_to_string(running.out.join("dem/pid"))
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    // SAFETY: plain syscall on the participant the test started.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let t = std::time::Instant::now();
    let r = running.wait(Duration::from_secs(60));
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "took {:?} to notice",
        t.elapsed()
    );
    r.assert_code(4);
    r.assert_message(&["dem participant was killed by signal 9 (SIGKILL) at step"]);
    r.assert_clean();
}

#[test]
fn early_exit_is_detected() {
    let r = run(
        "exit",
        &scenario("steps = 20\ndt = 1e-3", "exit_at = 5", ""),
    );
    r.assert_code(4);
    r.assert_message(&["dem participant exited with code 0 at step 5"]);
    r.assert_clean();
}

/// A participant that hangs is declared hung after the step timeout (1.5 s), then killed.
#[test]
fn hang_hits_the_step_timeout() {
    let r = run(
        "hang",
        &scenario(
            "steps = 20\ndt = 1e-3\nstep_timeout = 1.5",
            "",
            "hang_at = 3",
        ),
    );
    r.assert_code(5);
    r.assert_message(&["fem participant hung at step 3: no answer within 1.5 s"]);
    assert!(r.elapsed < Duration::from_secs(10), "took {:?}", r.elapsed);
    r.assert_clean();
}

#[test]
fn reported_failure_stops_the_run() {
    let r = run(
        "fail",
        &scenario("steps = 20\ndt = 1e-3", "fail_at = 2", ""),
    );
    r.assert_code(3);
    r.assert_message(&[
        "dem participant failed at step 2 (solver error): injected failure at step 2",
    ]);
    // The FEM was told to stop in order: it finished its outputs.
    assert_eq!(r.read("fem/finished"), "ok");
    r.assert_clean();
}

/// The FEM publishes a NaN position after its step 3 (time level 4); the DEM refuses it at step 4.
#[test]
fn nan_in_data_is_refused() {
    let r = run("nan", &scenario("steps = 20\ndt = 1e-3", "", "nan_at = 3"));
    r.assert_code(3);
    r.assert_message(&[
        "dem participant failed at step 4 (non-finite value)",
        "kinematics from fem for step 4",
    ]);
    r.assert_clean();
}

/// Two runs at once with different interface sizes: each sees only its own data.
#[test]
fn concurrent_runs_do_not_interfere() {
    let a = start(
        "conc-a",
        &scenario("steps = 200\ndt = 1e-3", "", "nodes = 7"),
    );
    let b = start(
        "conc-b",
        &scenario("steps = 200\ndt = 1e-3", "", "nodes = 1000"),
    );
    let (a, b) = (
        a.wait(Duration::from_secs(60)),
        b.wait(Duration::from_secs(60)),
    );
    a.assert_code(0);
    b.assert_code(0);
    a.assert_clean();
    b.assert_clean();
}

/// Ctrl-C (SIGINT to the orchestrator) stops the run in order: exit 130, both participants
/// finish their outputs, the CSV is complete up to the last step.
#[test]
fn ctrl_c_stops_cleanly() {
    let running = start(
        "sigint",
        &scenario("steps = 100000\ndt = 1e-3", "work_us = 500", ""),
    );
    running.wait_for_lines("dem/order.log", 20, Duration::from_secs(20));
    // SAFETY: plain syscall on the orchestrator the test started.
    unsafe { libc::kill(running.child.id() as i32, libc::SIGINT) };
    let r = running.wait(Duration::from_secs(30));
    r.assert_code(130);
    assert_eq!(r.read("dem/finished"), "ok");
    assert_eq!(r.read("fem/finished"), "ok");
    let summary = r.read("summary.txt");
    assert!(summary.contains("interrupted = true"), "{summary}");
    let rows = r.read("monitors.csv").lines().count() - 1;
    assert_eq!(rows as u64, r.summary_steps());
    r.assert_clean();
}

/// A participant that refuses the checkpoint after a Ctrl-C at once (Failed{Unsupported}, while
/// the other answers Done): the run still ends as interrupted, exit 130, with no checkpoint left
/// (not even a partial one) and both participants stopped in order; also when the refusing one
/// exits right after its refusal, as a participant may after any Failed. Before, the other's
/// pending Done was read as the answer to Stop (exit 6).
#[test]
fn ctrl_c_with_a_participant_that_cannot_checkpoint_exits_130() {
    for (seat, then) in [
        ("dem", ""),
        ("fem", ""),
        ("fem", "\nexit_after_refusing = true"),
    ] {
        let refuse = format!("refuse_checkpoint = true{then}");
        let (dem, fem) = match seat {
            "dem" => (format!("work_us = 500\n{refuse}"), String::new()),
            _ => ("work_us = 500".to_string(), refuse),
        };
        let running = start(
            "sigint-refuse",
            &scenario("steps = 100000\ndt = 1e-3", &dem, &fem),
        );
        running.wait_for_lines("dem/order.log", 20, Duration::from_secs(20));
        // SAFETY: plain syscall on the orchestrator the test started.
        unsafe { libc::kill(running.child.id() as i32, libc::SIGINT) };
        let r = running.wait(Duration::from_secs(30));
        r.assert_code(130);
        assert!(
            r.stderr.contains("cannot checkpoint"),
            "{seat}: {}",
            r.stderr
        );
        assert_eq!(r.read("dem/finished"), "ok");
        if then.is_empty() {
            assert_eq!(r.read("fem/finished"), "ok");
        }
        let left: Vec<_> = std::fs::read_dir(r.out.join("checkpoints"))
            .map(|d| d.flatten().map(|e| e.file_name()).collect())
            .unwrap_or_default();
        assert!(left.is_empty(), "{seat}: checkpoints left: {left:?}");
        r.assert_clean();
    }
}

/// A participant that announces in Ready that it cannot checkpoint (capability bit 1) is never
/// asked: with the default periodic checkpoints (a microsecond's period here, so one would be due
/// at every boundary) the run goes without them after one warning, and no Checkpoint reaches the
/// participant; a scenario with `checkpoint_interval` is refused before the first step, naming
/// the file, the key and the participant (exit 2); a Ctrl-C ends the run as interrupted (exit
/// 130) without asking for the interrupt's checkpoint, both participants stopped in order.
#[test]
fn a_participant_that_announces_it_cannot_checkpoint_is_never_asked() {
    let r = run(
        "cannot-period",
        &scenario(
            "steps = 30\ndt = 1e-3\ncheckpoint_period = 1e-6",
            "",
            "cannot_checkpoint = true",
        ),
    );
    r.assert_code(0);
    r.assert_message(&[
        "no periodic checkpoints in this run: the fem participant cannot checkpoint (it says so in Ready)",
    ]);
    assert!(!r.out.join("fem/refused.log").exists(), "the FEM was asked");
    assert_eq!(r.summary_steps(), 30);
    assert!(r.checkpoints().is_empty());
    r.assert_clean();

    let r = run(
        "cannot-interval",
        &scenario(
            "steps = 30\ndt = 1e-3\ncheckpoint_interval = 10",
            "cannot_checkpoint = true",
            "",
        ),
    );
    r.assert_code(2);
    r.assert_message(&[
        "scenario.toml: simulation.checkpoint_interval = 10: the dem participant cannot checkpoint (it says so in Ready); remove the key",
    ]);
    assert!(r.order("dem").is_empty(), "a step was taken");
    r.assert_clean();

    let running = start(
        "cannot-sigint",
        &scenario(
            "steps = 100000\ndt = 1e-3",
            "work_us = 500",
            "cannot_checkpoint = true",
        ),
    );
    running.wait_for_lines("dem/order.log", 20, Duration::from_secs(20));
    // SAFETY: plain syscall on the orchestrator the test started.
    unsafe { libc::kill(running.child.id() as i32, libc::SIGINT) };
    let r = running.wait(Duration::from_secs(30));
    r.assert_code(130);
    r.assert_message(&[
        "no checkpoint at the interrupt after",
        "the fem participant cannot checkpoint (it says so in Ready)",
    ]);
    assert!(!r.out.join("fem/refused.log").exists(), "the FEM was asked");
    assert_eq!(r.read("dem/finished"), "ok");
    assert_eq!(r.read("fem/finished"), "ok");
    assert!(r.checkpoints().is_empty());
    r.assert_clean();
}

/// Periodic checkpoints (the default safety net) are given up with a warning when a participant
/// cannot checkpoint, and the run finishes; checkpoints the scenario asks for by step count fail
/// the run at the first one, naming the participant and the way out.
#[test]
fn a_participant_that_cannot_checkpoint_runs_without_periodic_checkpoints() {
    // A period of a microsecond makes a checkpoint due after every step (with every window
    // granted in turn: windows granted ahead are granted up to 16 at a time, and a checkpoint
    // falls due at the first boundary not granted yet).
    let r = run(
        "period-refused",
        &scenario(
            "steps = 30\ndt = 1e-3\ncheckpoint_period = 1e-6\ngrant_ahead = false",
            "",
            "refuse_checkpoint = true",
        ),
    );
    r.assert_code(0);
    assert!(
        r.stderr.contains("the fem participant cannot checkpoint")
            && r.stderr.contains("no further periodic checkpoints"),
        "{}",
        r.stderr
    );
    assert_eq!(r.summary_steps(), 30);
    // One refusal, then no more Checkpoint commands.
    assert_eq!(r.read("fem/refused.log"), "1\n");
    r.assert_clean();

    let r = run(
        "interval-refused",
        &scenario(
            "steps = 30\ndt = 1e-3\ncheckpoint_interval = 10",
            "refuse_checkpoint = true",
            "",
        ),
    );
    r.assert_code(3);
    r.assert_message(&[
        "dem participant failed while writing the checkpoint after 10 steps (unsupported)",
        "remove simulation.checkpoint_interval",
    ]);
    r.assert_clean();
}

/// Periodic checkpoints keep only the newest `checkpoint_keep` (default 2) complete ones, by step
/// number; `checkpoint_keep = 0` keeps every one.
#[test]
fn periodic_checkpoints_keep_the_newest() {
    let folders = |r: &Run| {
        let mut v: Vec<String> = std::fs::read_dir(r.out.join("checkpoints"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    // A checkpoint after every step, as above: windows granted in turn.
    let r = run(
        "keep-default",
        &scenario(
            "steps = 30\ndt = 1e-3\ncheckpoint_period = 1e-6\ngrant_ahead = false",
            "",
            "",
        ),
    );
    r.assert_code(0);
    // After every step but the last: the newest two are after 28 and 29 steps.
    assert_eq!(folders(&r), ["step-28", "step-29"]);
    let r = run(
        "keep-all",
        &scenario(
            "steps = 12\ndt = 1e-3\ncheckpoint_period = 1e-6\ncheckpoint_keep = 0\ngrant_ahead = false",
            "",
            "",
        ),
    );
    r.assert_code(0);
    assert_eq!(folders(&r).len(), 11);
    r.assert_clean();
}

/// A FEM that reports Failed{Internal} unasked right after Ready and exits: the DEM then fails
/// for want of its kinematics, which the orchestrator hears of first. The report must name the
/// FEM's own failure first (its exit code: 3, participant failed), the DEM's as what followed,
/// and every participant's state. Before, only the DEM's "missing data" was shown.
#[test]
fn the_first_cause_of_a_failure_is_named_first() {
    let r = run(
        "blame",
        &scenario("steps = 10\ndt = 1e-3", "", "fail_after_ready = true"),
    );
    r.assert_code(3);
    r.assert_message(&[
        "fem participant failed at step 0 (internal error): injected internal failure right after Ready",
        "then: dem participant failed at step 0 (missing data)",
        "fem exited with code 1",
    ]);
    let first = r.stderr.find("fem participant failed").unwrap();
    let then = r.stderr.find("then: dem participant").unwrap();
    assert!(first < then, "{}", r.stderr);
    r.assert_clean();
}

/// Checkpoint commands every 5 steps reach both participants; each folder is complete.
#[test]
fn checkpoints_are_written_by_both() {
    let r = run(
        "ckpt",
        &scenario("steps = 12\ndt = 1e-3\ncheckpoint_interval = 5", "", ""),
    );
    r.assert_code(0);
    for n in [5, 10] {
        for role in ["dem", "fem"] {
            let c = r.read(&format!("checkpoints/step-{n}/{role}.ckpt"));
            assert!(c.starts_with(&format!("{n} ")), "{c}");
        }
    }
    r.assert_clean();
}

#[test]
fn dt_above_a_critical_step_is_refused() {
    let r = run(
        "dtmax",
        &scenario("steps = 5\ndt = 1e-3", "", "critical_dt = 1e-4"),
    );
    r.assert_code(2);
    r.assert_message(&[
        "simulation.dt = 1e-3 s exceeds the fem participant's critical time step 1e-4 s",
    ]);
    r.assert_clean();
}

/// Automatic dt = dt_safety x min(critical steps) = 0.5 x 1e-3.
#[test]
fn automatic_dt_uses_the_smaller_critical_step() {
    let r = run(
        "dtauto",
        &scenario(
            "steps = 3\ndt_safety = 0.5",
            "critical_dt = 2e-3",
            "critical_dt = 1e-3",
        ),
    );
    r.assert_code(0);
    assert!(
        r.read("summary.txt").contains("dt = 5e-4"),
        "{}",
        r.read("summary.txt")
    );
}

#[test]
fn check_reports_orchestrator_and_participant_errors() {
    let dir = tempfile::tempdir().unwrap();
    let check = |text: &str| {
        let p = dir.path().join("s.toml");
        std::fs::write(&p, text).unwrap();
        std::process::Command::new(bin("orchestrator"))
            .arg("check")
            .arg(&p)
            .output()
            .unwrap()
    };
    let ok = check(&scenario("steps = 5", "", ""));
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let bad = check(&scenario("steps = 5\nstpes = 3", "", ""));
    assert_eq!(bad.status.code(), Some(2));
    let e = String::from_utf8_lossy(&bad.stderr);
    assert!(e.contains("s.toml:3:") && e.contains("stpes"), "{e}");
    let bad = check(&scenario("steps = 5", "", "nodes = 0"));
    assert_eq!(bad.status.code(), Some(2));
    let e = String::from_utf8_lossy(&bad.stderr);
    assert!(
        e.contains("fem: ") && e.contains("nodes must be at least 1"),
        "{e}"
    );
}

/// Ctrl-C writes a checkpoint; `orchestrator resume` continues from it in the same run folder,
/// and the monitors of the resumed run equal those of an uninterrupted run bit for bit (the
/// participants restore their running checksums from their checkpoint files), in both schemes.
/// In the parallel one the FEM's checksum includes the forces it holds for its next step, which
/// a checkpoint must therefore take in before it is written.
#[test]
fn interrupted_run_resumes_bit_identically() {
    for scheme in ["serial", "parallel"] {
        interrupted_run_resumes_bit_identically_in(scheme);
    }
}

fn interrupted_run_resumes_bit_identically_in(scheme: &str) {
    let text = scenario(
        &format!("steps = 120\ndt = 1e-3\ncheckpoint_interval = 50\nscheme = \"{scheme}\""),
        "work_us = 300",
        "nodes = 20\nwork_us = 300",
    );
    let whole = run("resume-ref", &text);
    whole.assert_code(0);

    let running = start("resume-cut", &text);
    running.wait_for_lines("dem/order.log", 130, Duration::from_secs(30));
    // SAFETY: plain syscall on the orchestrator the test started.
    unsafe { libc::kill(running.child.id() as i32, libc::SIGINT) };
    let cut = running.wait(Duration::from_secs(30));
    cut.assert_code(130);
    let steps_done = cut.summary_steps();
    assert!(steps_done < 120, "the run finished before the interrupt");
    assert!(
        cut.out
            .join(format!("checkpoints/step-{steps_done}/run.toml"))
            .exists(),
        "no checkpoint at the interrupt"
    );

    cut.resume();
    assert_eq!(
        cut.read("monitors.csv"),
        whole.read("monitors.csv"),
        "{scheme} scheme"
    );
}

/// A checkpoint written by an incompatible orchestrator is refused with both versions named.
#[test]
fn incompatible_checkpoint_is_refused() {
    let r = run(
        "ckpt-version",
        &scenario("steps = 12\ndt = 1e-3\ncheckpoint_interval = 5", "", ""),
    );
    r.assert_code(0);
    let meta = r.out.join("checkpoints/step-10/run.toml");
    let text = std::fs::read_to_string(&meta)
        .unwrap()
        .replace("version = 1", "version = 7");
    std::fs::write(&meta, text).unwrap();
    let o = std::process::Command::new(bin("orchestrator"))
        .args(["resume", "--quiet"])
        .arg(&r.out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("version 7") && e.contains("reads 'cosim-checkpoint' version 1"),
        "{e}"
    );
}
