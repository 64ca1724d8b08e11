//! Runs across hosts on one machine: two network namespaces joined by a veth pair with
//! link-local addresses, the orchestrator and the FEM in namespace A, the DEM in namespace B,
//! each side with its own private `/dev/shm` and `/tmp` (namespaces share them otherwise, and
//! shared memory would bypass the network). The run's transport is zenoh over that link.
//!
//! Each test makes its own pair of namespaces (names and a /30 subnet of 169.254.0.0/16 of its
//! own, so tests run in parallel) and removes them, with every process left in them, when it
//! ends, also when it fails. Nothing is sent beyond the two namespaces: the only addresses used
//! are the pair's two. Every wait is bounded in time.

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::*;
use e2e_tests::netns::{Hosts, ip, pids_in};

/// The scenario lines that make a run zenoh, listening on A at `port`.
fn zenoh_keys(h: &Hosts, port: u16) -> String {
    format!(
        "\n[simulation.zenoh]\nlisten = \"tcp/{}:{port}\"\n",
        h.addr_a
    )
}

/// The `[dem] command` that runs the DEM in namespace B.
fn dem_command_in_b(h: &Hosts) -> String {
    h.command_in_b(&bin("dem-server").to_string_lossy())
}

/// Starts `orchestrator run` in namespace A on the scenario text (its folder on the real
/// file system, which both namespaces see; `/tmp` is private to each).
fn start_in_a(h: &Hosts, tag: &str, text: &str, files: &[(&str, String)]) -> Running {
    let dir = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).expect("tempdir");
    start_at(dir, tag, text, files, &[], None, &Hosts::exec_in(&h.a))
}

/// The shipped drop-on-block scenario with `sim` added to `[simulation]`, the DEM in
/// namespace B over zenoh (`hosts`, `port`), or on iceoryx2 on this host (`hosts` None).
fn drop_on_block(
    sim: &str,
    across: Option<(&Hosts, u16)>,
) -> (String, Vec<(&'static str, String)>) {
    let mut text = shipped_scenario("drop-on-block.toml").replacen(
        "[simulation]\n",
        &format!("[simulation]\n{sim}\n"),
        1,
    );
    if let Some((h, port)) = across {
        text = text.replacen("[dem]\n", &format!("[dem]\n{}\n", dem_command_in_b(h)), 1);
        text = text.replacen("[simulation]\n", "[simulation]\ntransport = \"zenoh\"\n", 1);
        text.push_str(&zenoh_keys(h, port));
    }
    (
        text,
        vec![(
            "drop-on-block-stone.json",
            shipped_scenario("drop-on-block-stone.json"),
        )],
    )
}

/// Drop-on-block for 200 000 steps (minutes) with the DEM in B over zenoh on `port`, started
/// and past its first 2000 steps: a run to break.
fn long_run_across(h: &Hosts, tag: &str, port: u16) -> Running {
    let (text, files) = drop_on_block("steps = 200000\ndt = 7e-6\n", Some((h, port)));
    let text = text.replacen("duration = 0.15 ", "#", 1);
    assert!(
        text.contains("step_timeout = 30 "),
        "the shipped step timeout changed"
    );
    let running = start_in_a(h, tag, &text, &files);
    running.wait_for_lines("monitors.csv", 2000, Duration::from_secs(120));
    running
}

/// (a) The DEM in the other namespace, over zenoh: the monitors are byte for byte those of the
/// same run on iceoryx2 on one host. The transport carries the same bytes and the schedule is
/// the same, so nothing may differ, not even in the last bit.
#[test]
fn drop_on_block_across_namespaces_matches_shared_memory_byte_for_byte() {
    let (text, files) = drop_on_block("", None);
    let local = start_with_files("2h-ipc", &text, &files).wait(Duration::from_secs(120));
    local.assert_code(0);

    let h = Hosts::new(11);
    let (text, files) = drop_on_block("", Some((&h, 7411)));
    let r = start_in_a(&h, "2h-zenoh", &text, &files).wait(Duration::from_secs(300));
    r.assert_code(0);
    assert!(
        r.read("scenario.toml").contains("transport = \"zenoh\""),
        "the run was not on zenoh"
    );
    // The DEM ran in B and reached A over the link: its log says where it connected.
    assert!(
        r.read("logs/dem.log")
            .contains(&format!("connected to [\"tcp/{}:7411\"]", h.addr_a)),
        "{}",
        r.read("logs/dem.log")
    );
    let monitors = r.read("monitors.csv");
    assert!(
        monitors.lines().count() > 20_000,
        "{} rows",
        monitors.lines().count()
    );
    assert!(
        monitors == local.read("monitors.csv"),
        "monitors.csv differs between zenoh across namespaces and iceoryx2"
    );
    h.assert_empty();
    r.assert_clean();
}

/// (b) kill -9 of the remote DEM mid-run: its link closes, its liveliness tokens go, and the
/// orchestrator stops the run within 2 s with the exit code and message of a participant killed
/// on one host; nothing is left running in either namespace.
#[test]
fn killed_remote_participant_stops_the_run_within_two_seconds() {
    let h = Hosts::new(12);
    let running = long_run_across(&h, "2h-kill", 7412);
    let dem = pids_in(&h.b);
    assert_eq!(dem.len(), 1, "one process (the DEM) in B: {dem:?}");
    // The run listens on its one endpoint and nowhere else: in A the orchestrator's port, in B
    // nothing (no scouting port, no participant listener), TCP and UDP alike.
    let listening = |ns: &str| -> Vec<String> {
        let o = std::process::Command::new("ip")
            .args(["netns", "exec", ns, "ss", "-H", "-l", "-t", "-u", "-n"])
            .output()
            .expect("ss");
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
            .collect()
    };
    let in_a = listening(&h.a);
    assert!(
        in_a.len() == 1 && in_a[0].contains(&format!("{}:7412", h.addr_a)),
        "listening in A: {in_a:?}"
    );
    assert_eq!(listening(&h.b), Vec::<String>::new(), "listening in B");
    // SAFETY: plain syscall on the DEM this test's orchestrator started.
    unsafe { libc::kill(dem[0], libc::SIGKILL) };
    let t = Instant::now();
    let r = running.wait(Duration::from_secs(60));
    let took = t.elapsed();
    println!("kill -9 of the remote DEM: the orchestrator exited after {took:?}");
    assert!(took < Duration::from_secs(2), "took {took:?}");
    r.assert_code(4);
    r.assert_message(&[
        "dem participant was killed by signal 9 (SIGKILL)",
        " at step ",
    ]);
    h.assert_empty();
    r.assert_clean();
}

/// (c) The link taken down mid-run (`ip link set ... down` on B's end): no message crosses any
/// more, the zenoh lease expires, and the run stops well within its step timeout naming the DEM;
/// nothing is left running in either namespace.
#[test]
fn link_down_mid_run_is_detected_within_the_step_timeout_and_named() {
    let h = Hosts::new(13);
    // The shipped scenario's step timeout (checked in `long_run_across`).
    let timeout = 30.0;
    let running = long_run_across(&h, "2h-link", 7413);
    ip(&["-n", &h.b, "link", "set", &h.veth_b, "down"]);
    let t = Instant::now();
    let r = running.wait(Duration::from_secs(120));
    let took = t.elapsed();
    println!(
        "link down: the orchestrator exited after {took:?}; stderr:\n{}",
        r.stderr
    );
    assert!(
        took < Duration::from_secs_f64(timeout),
        "took {took:?}, the step timeout is {timeout} s"
    );
    // A participant gone without a word: exit 4, as for a participant killed on one host.
    r.assert_code(4);
    r.assert_message(&["dem participant"]);
    assert!(
        r.stderr.contains("zenoh session is gone") || r.stderr.contains("sent no status"),
        "the cause is not named: {}",
        r.stderr
    );
    h.assert_empty();
    r.assert_clean();
}

/// (d) The quick ballast–sleeper scenario runs to its end with the DEM in the other namespace:
/// both load cycles, finite monitors, the DEM's outputs written in B's view of the run folder.
#[test]
fn quick_ballast_sleeper_runs_across_namespaces() {
    let h = Hosts::new(14);
    let mut text = shipped_scenario("ballast-sleeper-quick.toml");
    text = text.replacen("[dem]\n", &format!("[dem]\n{}\n", dem_command_in_b(&h)), 1);
    text = text.replacen("[simulation]\n", "[simulation]\ntransport = \"zenoh\"\n", 1);
    text.push_str(&zenoh_keys(&h, 7414));
    let r = start_in_a(&h, "2h-quick", &text, &[]).wait(Duration::from_secs(900));
    r.assert_code(0);
    let csv = r.csv("monitors.csv");
    assert_monitors_finite(&csv);
    assert!(r.read("summary.txt").contains("cycles_completed = 2"));
    h.assert_empty();
    r.assert_clean();
    assert!(Path::new(&r.out).join("dem/stones.pvd").exists());
}

/// The recipe of scenarios/README.md for a participant started by hand on another host: with
/// `attach = ["dem"]` the orchestrator starts no DEM, logs the command line to start it with,
/// and waits; the DEM is started in namespace B with exactly that line (here by this test). The
/// run attaches it, runs to the end with the monitors of the same run in shared memory, and
/// succeeds without waiting for a process it does not own; nothing is left in either namespace.
#[test]
fn participant_started_by_hand_attaches_to_a_waiting_orchestrator() {
    let (text, files) = drop_on_block("steps = 3000\ndt = 7e-6\n", None);
    let text = text.replacen("duration = 0.15 ", "#", 1);
    let local = start_with_files("2h-hand-ipc", &text, &files).wait(Duration::from_secs(120));
    local.assert_code(0);

    let h = Hosts::new(15);
    let mut text = text.replacen("[simulation]\n", "[simulation]\ntransport = \"zenoh\"\n", 1);
    text.push_str(&zenoh_keys(&h, 7415));
    text.push_str("attach = [\"dem\"]\n");
    let running = start_in_a(&h, "2h-hand", &text, &files);
    let log = running.out.join("logs/orchestrator.log");
    let marker = "waiting for the dem participant to attach; start it on its host with: ";
    let t = Instant::now();
    let line = loop {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        if let Some(l) = text
            .lines()
            .find_map(|l| l.split_once(marker).map(|(_, c)| c.to_string()))
        {
            break l;
        }
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "no attach line in {}",
            log.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    println!("the orchestrator says: {line}");
    let args: Vec<&str> = line.split_whitespace().collect();
    assert!(args.contains(&"--zenoh-connect"), "{line}");
    let mut dem = std::process::Command::new("ip")
        .args(["netns", "exec", &h.b])
        .args(&args)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start the DEM by hand");
    let r = running.wait(Duration::from_secs(120));
    let t = Instant::now();
    while dem.try_wait().expect("try_wait").is_none() && t.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = dem.kill();
    let dem = dem.wait_with_output().expect("the DEM's output");
    r.assert_code(0);
    assert!(
        dem.status.success(),
        "the DEM started by hand: {}",
        String::from_utf8_lossy(&dem.stderr)
    );
    assert!(r.read("monitors.csv") == local.read("monitors.csv"));
    h.assert_empty();
    r.assert_clean();
}
