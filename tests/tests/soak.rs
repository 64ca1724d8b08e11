//! Soak: many coupled runs back to back must leave nothing behind, with the test participants and
//! with the real solvers on the quick ballast–sleeper scenario. After a warm-up run (which
//! creates iceoryx2's per-domain management files, kept by design), 20 more runs must not grow the
//! number of iceoryx2 files in /dev/shm and /tmp/iceoryx2, this process's open file descriptors,
//! or the number of participant processes. This file holds one test so that no other test of
//! the suite runs at the same time and disturbs the counts.

mod common;

use std::path::Path;

use common::*;

/// Number of files under `dir` (recursively) whose name contains `iox2`, or all files for
/// /tmp/iceoryx2.
fn count_files(dir: &Path, all: bool) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            n += count_files(&p, all);
        } else if all || e.file_name().to_string_lossy().contains("iox2") {
            n += 1;
        }
    }
    n
}

fn open_fds() -> usize {
    std::fs::read_dir("/proc/self/fd")
        .map(|d| d.count())
        .unwrap_or(0)
}

/// Processes whose command line names one of our participant programs.
fn participant_processes() -> usize {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return 0;
    };
    entries
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .chars()
                .all(|c| c.is_ascii_digit())
        })
        .filter(|e| {
            std::fs::read(e.path().join("cmdline"))
                .map(|c| {
                    let c = String::from_utf8_lossy(&c);
                    ["test-participant", "dem-server", "fem-server"]
                        .iter()
                        .any(|p| c.contains(p))
                })
                .unwrap_or(false)
        })
        .count()
}

fn snapshot() -> (usize, usize, usize, usize) {
    (
        count_files(Path::new("/dev/shm"), false),
        count_files(Path::new("/tmp/iceoryx2"), true),
        open_fds(),
        participant_processes(),
    )
}

#[test]
fn twenty_runs_leave_no_growth() {
    let text = scenario(
        "steps = 200\ndt = 1e-3\ncheckpoint_interval = 100",
        "",
        "nodes = 500",
    );
    run("soak-warmup", &text).assert_code(0);
    let before = snapshot();
    for i in 0..20 {
        let r = run(&format!("soak-{i}"), &text);
        r.assert_code(0);
        r.assert_clean();
    }
    let after = snapshot();
    assert!(
        after.0 <= before.0 && after.1 <= before.1 && after.2 <= before.2 && after.3 <= before.3,
        "growth over 20 runs: (shm files, /tmp/iceoryx2 files, own fds, participant processes) {before:?} -> {after:?}"
    );

    // The same with the real solvers on the quick ballast–sleeper scenario (200 steps of it: what
    // could leak is per run, not per step; the bed comes from the cache after the warm-up run).
    let quick = shipped_scenario("ballast-sleeper-quick.toml").replace(
        "duration = 0.23 ",
        "steps = 200\ncheckpoint_interval = 100\n#",
    );
    let run_quick = |tag: &str| {
        let r = start_with_files(tag, &quick, &[]).wait(std::time::Duration::from_secs(600));
        r.assert_code(0);
        r.assert_clean();
    };
    run_quick("soak-quick-warmup");
    let before = snapshot();
    for i in 0..20 {
        run_quick(&format!("soak-quick-{i}"));
    }
    let after = snapshot();
    assert!(
        after.0 <= before.0 && after.1 <= before.1 && after.2 <= before.2 && after.3 <= before.3,
        "growth over 20 quick ballast-sleeper runs: (shm files, /tmp/iceoryx2 files, own fds, participant processes) {before:?} -> {after:?}"
    );
}
