//! The orchestrator itself killed (-9): its participants exit on their own, and what the dead run
//! left in shared memory is removed by the next process that creates a node (which says so).
//! Alone in its test binary (cargo runs test binaries one after another), so that no other test's
//! process cleans up first.

mod common;

use std::time::Duration;

use common::*;

/// Kills the orchestrator of a run once it is stepping; returns the finished run and the
/// participants' pids (as announced in their Hello).
fn kill_orchestrator_of(tag: &str, text: &str) -> (Run, [i32; 2]) {
    let running = start(tag, text);
    running.wait_for_lines("monitors.csv", 20, Duration::from_secs(20));
    let pids = [running.connected_pid("dem"), running.connected_pid("fem")];
    let orchestrator = running.child.id() as i32;
    assert_eq!(
        parent_of(pids[1]),
        orchestrator,
        "the FEM is the orchestrator's child"
    );
    if text.contains("setsid") {
        assert_ne!(parent_of(pids[0]), orchestrator, "the DEM is not detached");
    }
    // SAFETY: plain syscall on the orchestrator the test started.
    unsafe { libc::kill(orchestrator, libc::SIGKILL) };
    let r = running.wait(Duration::from_secs(10));
    assert_eq!(r.code, None, "the orchestrator was not killed");
    for (role, pid) in ["dem", "fem"].into_iter().zip(pids) {
        let took = wait_gone(pid, Duration::from_secs(2));
        assert!(
            took.is_some(),
            "{role} participant (pid {pid}) still runs 2 s after the orchestrator was killed"
        );
        eprintln!("{tag}: {role} participant gone {took:?} after the orchestrator's kill");
    }
    (r, pids)
}

/// Both participants exit within the liveness interval (250 ms slices; 2 s allowed). The FEM is
/// the orchestrator's child and gets its parent-death signal. The DEM is started detached by its
/// launcher (own session, init as its parent), as a participant started by hand or by a batch
/// system is, so only its check of the orchestrator's iceoryx2 node can notice; as its node goes,
/// iceoryx2 removes the dead nodes' resources, so nothing of the run is left.
#[test]
fn participants_exit_when_the_orchestrator_is_killed_and_the_next_run_cleans_up() {
    let tp = test_participant();
    let text = format!(
        "[simulation]\nsteps = 100000\ndt = 1e-3\n\n[dem]\ncommand = {}\nwork_us = 500\n\n[fem]\ncommand = [\"{tp}\"]\n",
        detached(tp)
    );
    let (r, _) = kill_orchestrator_of("orch-kill-detached", &text);
    r.assert_clean();
    // In the same test, not a second one: tests of a binary run at once, and another test's
    // nodes would clean this one's leftovers first.
    next_run_removes_a_dead_runs_leftovers_and_says_so();
}

/// When the whole run dies at once (the orchestrator killed, both participants with it by their
/// parent-death signal), nobody is left to clean up: the dead nodes stay until the next run's
/// orchestrator starts, which removes them and says so in its log.
fn next_run_removes_a_dead_runs_leftovers_and_says_so() {
    let text = scenario("steps = 100000\ndt = 1e-3", "work_us = 500", "");
    let (r, _) = kill_orchestrator_of("orch-kill-all", &text);
    let run_id = protocol::RunId::new(&r.run_id).unwrap();
    let left = protocol::coordinator::nodes_of_run(&run_id).unwrap();
    assert!(
        left.len() == 3 && left.iter().all(|(_, alive)| !alive),
        "expected the three dead nodes of the killed run: {left:?}"
    );
    let next = run("orch-kill-next", &scenario("steps = 5\ndt = 1e-3", "", ""));
    next.assert_code(0);
    let log = next.read("logs/orchestrator.log");
    assert!(
        log.contains("removed the iceoryx2 resources of 3 dead processes of earlier runs"),
        "{log}"
    );
    r.assert_clean();
}
