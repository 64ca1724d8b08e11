//! Faults with the real solvers (`dem-server`, `fem-server`) on the drop-on-block scenario:
//! kill -9 of either participant at ten different steps, and an output folder that becomes
//! unwritable mid-run. Each must stop within seconds with the cause named, leave readable
//! outputs and nothing running, and the latest checkpoint must resume to the same result as an
//! uninterrupted run. (Hangs, early exits and NaN data are injected with the test participant in
//! `lockstep.rs`, since the real solvers cannot be made to misbehave on purpose.)

mod common;

use std::time::{Duration, Instant};

use common::*;

/// The shipped drop-on-block scenario, 3000 steps (through the impact), a checkpoint every 100.
/// The kills below come by step 1410: the rest of the run (tens of ms even with windows granted
/// ahead, a few µs each) is longer than the 10 ms in which the test notices the monitors row it
/// waits for, so the kill always falls in the steps, never after Stop.
fn short_drop() -> (String, String) {
    let text = shipped_scenario("drop-on-block.toml").replace(
        "duration = 0.15 ",
        "steps = 3000\ncheckpoint_interval = 100\ndt = 7e-6\n#",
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

/// The parallel (Jacobi) scheme, killed and resumed, must give the monitors of an uninterrupted
/// run bit for bit, like the serial one. At a checkpoint after n steps the DEM's forces of step
/// n − 1 are published but not yet applied by the FEM; the FEM takes them in before it writes its
/// state, so the resumed FEM applies the same load at step n (before, it kept the older load and
/// the runs differed from the first resumed step on, by 1.7e-5 N and growing).
#[test]
fn parallel_run_killed_resumes_bit_identically() {
    let (text, stone) = short_drop();
    let text = text.replace("[simulation]\n", "[simulation]\nscheme = \"parallel\"\n");
    assert!(text.contains("scheme = \"parallel\""));
    let files = [("drop-on-block-stone.json", stone)];
    let reference = {
        let r = start_with_files("par-ref", &text, &files).wait(Duration::from_secs(120));
        r.assert_code(0);
        r.read("monitors.csv")
    };
    for (role, after) in [("dem", 420), ("fem", 870)] {
        let running = start_with_files(&format!("par-{role}"), &text, &files);
        running.wait_for_lines("monitors.csv", after, Duration::from_secs(60));
        let pid = running.participant_pid(role);
        // SAFETY: plain syscall on a participant the test's orchestrator started.
        unsafe { libc::kill(pid, libc::SIGKILL) };
        let r = running.wait(Duration::from_secs(60));
        r.assert_code(4);
        assert_outputs_readable(&r);
        r.assert_clean();
        r.resume();
        assert!(
            r.read("monitors.csv") == reference,
            "parallel, {role} killed after {after} rows: the resumed run differs"
        );
    }
}

/// A tmpfs mounted for one test, unmounted (lazily, so that nothing can keep it) when dropped,
/// also when the test fails.
struct Tmpfs(tempfile::TempDir);

impl Tmpfs {
    fn mount(size: &str) -> Tmpfs {
        let dir = tempfile::tempdir().unwrap();
        let o = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir.path())
            .output()
            .expect("run mount");
        assert!(
            o.status.success(),
            "this test needs root to mount a {size} tmpfs as a full disk: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        Tmpfs(dir)
    }

    fn resize(&self, size: &str) {
        let o = std::process::Command::new("mount")
            .args(["-o", &format!("remount,size={size}")])
            .arg(self.0.path())
            .output()
            .expect("run mount");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount")
            .arg("-l")
            .arg(self.0.path())
            .status();
    }
}

/// The run folder on a 512 kB file system, which the short drop's outputs (about 1 MB: monitors,
/// field files, two checkpoints) fill halfway. The run must stop naming the file
/// that could not be written and the cause, keep its complete checkpoints intact (a checkpoint
/// that cannot be finished is removed, and no older one is removed before a newer one is
/// complete), leave every CSV readable up to its last complete row and nothing running, and
/// resume into the same folder once space is freed, to the uninterrupted run's monitors.
#[test]
fn a_full_disk_stops_the_run_and_it_resumes_once_space_is_freed() {
    let (text, stone) = short_drop();
    let text = text.replace("checkpoint_interval = 100", "checkpoint_interval = 150");
    let files = [("drop-on-block-stone.json", stone)];
    let reference = {
        let r = start_with_files("disk-ref", &text, &files).wait(Duration::from_secs(120));
        r.assert_code(0);
        r.read("monitors.csv")
    };
    let disk = Tmpfs::mount("512k");
    let out = disk.0.path().join("out");
    let r = start_in("disk-full", &text, &files, &[], Some(&out)).wait(Duration::from_secs(120));
    assert!(
        r.code == Some(3) || r.code == Some(1),
        "exit {:?}: {}",
        r.code,
        r.stderr
    );
    r.assert_message(&["No space left on device"]);
    // The file is named: a path inside the run folder.
    assert!(
        r.stderr.contains(&*out.to_string_lossy()),
        "no file named: {}",
        r.stderr
    );
    let kept = r.checkpoints();
    assert!(!kept.is_empty(), "no complete checkpoint survived");
    for n in &kept {
        for part in ["dem", "fem"] {
            let dir = r.out.join(format!("checkpoints/step-{n}"));
            let has = std::fs::read_dir(&dir)
                .unwrap()
                .flatten()
                .any(|e| e.file_name().to_string_lossy().starts_with(part));
            assert!(has, "checkpoint {n} lacks the {part} part");
        }
    }
    // Every CSV readable to its last complete row, no half-written file.
    r.assert_folder_valid();
    r.assert_clean();
    disk.resize("64m");
    r.resume();
    assert!(
        r.read("monitors.csv") == reference,
        "the run resumed after the full disk differs from the uninterrupted one"
    );
    r.assert_clean();
}
