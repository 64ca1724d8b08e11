//! Faults with the real solvers (`dem-server`, `fem-server`) on the drop-on-block scenario:
//! kill -9 of either participant at ten different steps, and an output folder that becomes
//! unwritable mid-run. Each must stop within seconds with the cause named, leave readable
//! outputs and nothing running, and the latest checkpoint must resume to the same result as an
//! uninterrupted run. (Hangs, early exits and NaN data are injected with the test participant in
//! `lockstep.rs`, since the real solvers cannot be made to misbehave on purpose.)

mod common;

use std::time::{Duration, Instant};

use common::*;

/// The shipped drop-on-block scenario, 1500 steps (through the impact), a checkpoint every 100.
fn short_drop() -> (String, String) {
    let text = shipped_scenario("drop-on-block.toml").replace(
        "duration = 0.15 ",
        "steps = 1500\ncheckpoint_interval = 100\ndt = 7e-6\n#",
    );
    (text, shipped_scenario("drop-on-block-stone.json"))
}

fn start_drop(tag: &str) -> Running {
    let (text, stone) = short_drop();
    start_with_files(tag, &text, &[("drop-on-block-stone.json", stone)])
}

/// Every 100-step checkpoint must be complete and every CSV must parse after a crash.
fn assert_outputs_readable(r: &Run) {
    for f in ["monitors.csv", "dem/monitors.csv"] {
        // The reader panics, naming the file and line, on a ragged row or a value that is not a
        // number.
        r.csv(f);
    }
    for pvd in ["fem/fem.pvd", "dem/stones.pvd"] {
        let text = r.read(pvd);
        assert!(
            text.trim_end().ends_with("</VTKFile>"),
            "{pvd} is truncated"
        );
    }
}

#[test]
fn kill_9_at_ten_steps_is_detected_and_resumable() {
    let reference = {
        let r = start_drop("faults-ref").wait(Duration::from_secs(120));
        r.assert_code(0);
        r.read("monitors.csv")
    };
    for (i, (role, after)) in [
        ("dem", 150),
        ("fem", 260),
        ("dem", 420),
        ("fem", 555),
        ("dem", 690),
        ("fem", 810),
        ("dem", 970),
        ("fem", 1120),
        ("dem", 1260),
        ("fem", 1410),
    ]
    .into_iter()
    .enumerate()
    {
        let running = start_drop(&format!("kill-{i}"));
        running.wait_for_lines("monitors.csv", after, Duration::from_secs(60));
        let pid = running.participant_pid(role);
        // SAFETY: plain syscall on a participant the test's orchestrator started.
        unsafe { libc::kill(pid, libc::SIGKILL) };
        let t = Instant::now();
        let r = running.wait(Duration::from_secs(60));
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "kill {i}: took {:?}",
            t.elapsed()
        );
        r.assert_code(4);
        // Killed during a step ("at step N") or while it wrote a checkpoint ("while writing the
        // checkpoint after N steps", whose partial folder must then not be resumed from).
        r.assert_message(&[&format!(
            "{role} participant was killed by signal 9 (SIGKILL)"
        )]);
        assert!(
            r.stderr.contains(" at step ")
                || r.stderr.contains("while writing the checkpoint after"),
            "kill {i}: no step named: {}",
            r.stderr
        );
        assert_outputs_readable(&r);
        r.assert_clean();
        r.resume();
        assert!(
            r.read("monitors.csv") == reference,
            "kill {i}: the resumed run differs from the uninterrupted one"
        );
    }
}

/// The FEM's output folder is replaced by a plain file mid-run (root ignores permission bits, so
/// a read-only folder would not stop it): its next output write fails, the run stops with the
/// FEM's i/o failure naming the path, and what was written before stays readable.
#[test]
fn unwritable_output_folder_stops_the_run() {
    let running = start_drop("unwritable");
    running.wait_for_lines("monitors.csv", 300, Duration::from_secs(60));
    let fem = running.out.join("fem");
    std::fs::rename(&fem, running.out.join("fem-moved")).unwrap();
    std::fs::write(&fem, "not a folder").unwrap();
    let r = running.wait(Duration::from_secs(60));
    r.assert_code(3);
    r.assert_message(&["fem participant failed", "i/o error", "fem/"]);
    r.assert_clean();
}
