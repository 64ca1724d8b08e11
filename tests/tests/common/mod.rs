//! Harness for end-to-end tests: writes a scenario, runs the real `orchestrator` binary with the
//! test participants, and checks that nothing is left behind.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

pub use cosim_io::csv::CsvTable;

/// The folder holding the workspace's binaries (`target/release` for `cargo test --release`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test>-<hash>
    exe.parent()
        .and_then(Path::parent)
        .expect("target dir")
        .to_path_buf()
}

/// Path of a workspace binary; panics with the build command if it is missing.
pub fn bin(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    assert!(
        p.exists(),
        "{} is missing: build the workspace binaries first (scripts/test does: cargo build --release --workspace --bins)",
        p.display()
    );
    p
}

pub fn test_participant() -> &'static str {
    env!("CARGO_BIN_EXE_test-participant")
}

/// A scenario with the test participant in both seats. `sim` is extra `[simulation]` lines,
/// `dem` and `fem` extra lines of the participant tables.
pub fn scenario(sim: &str, dem: &str, fem: &str) -> String {
    let tp = test_participant();
    format!(
        "[simulation]\n{sim}\n\n[dem]\ncommand = [\"{tp}\"]\n{dem}\n\n[fem]\ncommand = [\"{tp}\"]\n{fem}\n"
    )
}

/// A finished orchestrator run.
pub struct Run {
    pub _dir: tempfile::TempDir,
    pub out: PathBuf,
    pub run_id: String,
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
    pub elapsed: Duration,
}

/// A run in progress.
pub struct Running {
    pub dir: tempfile::TempDir,
    pub out: PathBuf,
    pub run_id: String,
    pub child: Child,
    pub start: Instant,
}

fn unique_id(tag: &str) -> String {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "t-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    )
}

/// Starts `orchestrator run` on the scenario text.
pub fn start(tag: &str, text: &str) -> Running {
    start_with_files(tag, text, &[])
}

impl Running {
    /// Waits for the orchestrator to exit (at most `limit`, then it is killed and the test fails).
    pub fn wait(mut self, limit: Duration) -> Run {
        while self.start.elapsed() < limit {
            if self.child.try_wait().expect("try_wait").is_some() {
                let elapsed = self.start.elapsed();
                let o = self.child.wait_with_output().expect("output");
                return finished(self.dir, self.out, self.run_id, o, elapsed);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let o = self.child.wait_with_output().expect("output");
        panic!(
            "orchestrator did not finish within {limit:?}; stderr:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }

    /// The process id of a participant, from the orchestrator's log ("started participant role=...").
    pub fn participant_pid(&self, role: &str) -> i32 {
        let log = std::fs::read_to_string(self.out.join("logs/orchestrator.log")).unwrap();
        let line = log
            .lines()
            .find(|l| l.contains("started participant") && l.contains(&format!("role={role}")))
            .expect("start line in orchestrator.log");
        line.split("pid=")
            .nth(1)
            .unwrap()
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    }

    /// The process id a participant announced in its Hello, from the orchestrator's log
    /// ("participant connected role=..."): the participant itself, also when a launcher
    /// started it.
    pub fn connected_pid(&self, role: &str) -> i32 {
        let log = std::fs::read_to_string(self.out.join("logs/orchestrator.log")).unwrap();
        let line = log
            .lines()
            .find(|l| l.contains("participant connected") && l.contains(&format!("role={role}")))
            .expect("connect line in orchestrator.log");
        line.split("pid=")
            .nth(1)
            .and_then(|p| p.split_whitespace().next())
            .and_then(|p| p.parse().ok())
            .unwrap_or_else(|| panic!("no pid in: {line}"))
    }

    /// Waits until `file` (relative to the run folder) has at least `lines` lines.
    pub fn wait_for_lines(&self, file: &str, lines: usize, limit: Duration) {
        let p = self.out.join(file);
        let t = Instant::now();
        while t.elapsed() < limit {
            if std::fs::read_to_string(&p)
                .map(|s| s.lines().count())
                .unwrap_or(0)
                >= lines
            {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!(
            "{} did not reach {lines} lines within {limit:?}",
            p.display()
        );
    }
}

fn finished(
    dir: tempfile::TempDir,
    out: PathBuf,
    run_id: String,
    o: Output,
    elapsed: Duration,
) -> Run {
    Run {
        _dir: dir,
        out,
        run_id,
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        elapsed,
    }
}

/// Runs a scenario to its end (at most 60 s).
pub fn run(tag: &str, text: &str) -> Run {
    start(tag, text).wait(Duration::from_secs(60))
}

impl Run {
    /// Asserts the exit code, showing stderr on failure.
    pub fn assert_code(&self, code: i32) {
        assert_eq!(self.code, Some(code), "exit code; stderr:\n{}", self.stderr);
    }

    /// Asserts that stderr contains every fragment.
    pub fn assert_message(&self, fragments: &[&str]) {
        for f in fragments {
            assert!(
                self.stderr.contains(f),
                "stderr lacks {f:?}:\n{}",
                self.stderr
            );
        }
    }

    /// Reads a participant's pid file.
    pub fn pid(&self, role: &str) -> Option<i32> {
        std::fs::read_to_string(self.out.join(role).join("pid"))
            .ok()
            .and_then(|s| s.trim().parse().ok())
    }

    /// Begin/end times of each step from a participant's order log: (step, begin_ns, end_ns).
    pub fn order(&self, role: &str) -> Vec<(u64, u64, u64)> {
        let text =
            std::fs::read_to_string(self.out.join(role).join("order.log")).expect("order.log");
        let mut v: Vec<(u64, u64, u64)> = Vec::new();
        for l in text.lines() {
            let f: Vec<&str> = l.split_whitespace().collect();
            let (step, t): (u64, u64) = (f[1].parse().unwrap(), f[2].parse().unwrap());
            match f[0] {
                "begin" => v.push((step, t, 0)),
                "end" => {
                    let last = v.last_mut().expect("end without begin");
                    assert_eq!(last.0, step);
                    last.2 = t;
                }
                _ => panic!("bad line {l}"),
            }
        }
        v
    }

    /// Asserts that no participant process, iceoryx2 node or service of this run is left.
    pub fn assert_clean(&self) {
        for role in ["dem", "fem"] {
            if let Some(pid) = self.pid(role) {
                // A zombie is gone: a detached participant's parent is init, which reaps it
                // whenever it does (and not at all in some containers).
                assert!(
                    !alive(pid),
                    "{role} participant (pid {pid}) is still running"
                );
            }
        }
        let run = protocol::RunId::new(&self.run_id).unwrap();
        let services = protocol::coordinator::services_of_run(&run).expect("list services");
        assert!(services.is_empty(), "services left behind: {services:?}");
        let nodes = protocol::coordinator::nodes_of_run(&run).expect("list nodes");
        assert!(nodes.is_empty(), "iceoryx2 nodes left behind: {nodes:?}");
    }

    /// The number of completed steps from `summary.txt`.
    pub fn summary_steps(&self) -> u64 {
        let summary = self.read("summary.txt");
        summary
            .lines()
            .find_map(|l| l.strip_prefix("steps = "))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no step count in summary.txt:\n{summary}"))
    }

    /// Runs `orchestrator resume` on this run's folder; panics (with stderr) unless it succeeds.
    pub fn resume(&self) {
        let o = Command::new(bin("orchestrator"))
            .env("COSIM_CACHE_DIR", bin_dir().join("cosim-test-cache"))
            .args(["resume", "--quiet"])
            .arg(&self.out)
            .output()
            .expect("run orchestrator resume");
        assert!(
            o.status.success(),
            "resume failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }

    /// Asserts that every CSV of the run folder reads back whole (no torn row) and that no
    /// half-written file is left (temporary files of atomic writes, partial checkpoints or plots).
    pub fn assert_folder_valid(&self) {
        let mut stack = vec![self.out.clone()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap().flatten() {
                let p = e.path();
                let name = e.file_name().to_string_lossy().into_owned();
                assert!(
                    !name.contains(".partial") && !name.contains(".tmp"),
                    "left behind: {}",
                    p.display()
                );
                if p.is_dir() {
                    stack.push(p);
                } else if name.ends_with(".csv") {
                    CsvTable::read(&p).unwrap_or_else(|e| panic!("{e}"));
                }
            }
        }
    }

    /// The complete checkpoints (`step-N`) of the run folder, by N, after checking that each
    /// has its metadata and that no partial one is left.
    pub fn checkpoints(&self) -> Vec<u64> {
        let dir = self.out.join("checkpoints");
        let mut steps = Vec::new();
        for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let n = name
                .strip_prefix("step-")
                .and_then(|n| n.parse::<u64>().ok())
                .unwrap_or_else(|| panic!("{}: unexpected entry {name}", dir.display()));
            assert!(e.path().join("run.toml").exists(), "{name} has no run.toml");
            steps.push(n);
        }
        steps.sort_unstable();
        steps
    }

    pub fn read(&self, file: &str) -> String {
        std::fs::read_to_string(self.out.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
    }

    /// A CSV with a header line of the run folder (`monitors.csv`, `fem/fem_history.csv`, ...),
    /// read by `cosim_io`'s reader; panics with its error (file and line) unless every row has a
    /// number per column.
    pub fn csv(&self, file: &str) -> CsvTable {
        CsvTable::read(&self.out.join(file)).unwrap_or_else(|e| panic!("{e}"))
    }

    /// A CSV without a header line of the run folder (the test DEM's `dem/kinematics.csv`), as
    /// [`Run::csv`].
    pub fn csv_rows(&self, file: &str) -> CsvTable {
        CsvTable::read_rows(&self.out.join(file)).unwrap_or_else(|e| panic!("{e}"))
    }
}

/// Like [`start`], but first writes `files` (name, content) next to the scenario, so that the
/// scenario can name them by relative paths (e.g. a mesh).
pub fn start_with_files(tag: &str, text: &str, files: &[(&str, String)]) -> Running {
    start_with_args(tag, text, files, &[])
}

/// Like [`start_with_files`], with more arguments for `orchestrator run` (e.g.
/// `--checkpoint-period`).
pub fn start_with_args(tag: &str, text: &str, files: &[(&str, String)], args: &[&str]) -> Running {
    start_in(tag, text, files, args, None)
}

/// Like [`start_with_args`], with the run folder at `out` (e.g. on a small file system) instead
/// of in the test's temporary folder.
pub fn start_in(
    tag: &str,
    text: &str,
    files: &[(&str, String)],
    args: &[&str],
    out: Option<&Path>,
) -> Running {
    let dir = tempfile::tempdir().expect("tempdir");
    start_at(dir, tag, text, files, args, out, &[])
}

/// Like [`start_in`], with the scenario and run folder in `dir`, and the orchestrator started
/// through `wrapper` (a launcher's command line that ends where the program's begins, e.g.
/// `ip netns exec hA`).
pub fn start_at(
    dir: tempfile::TempDir,
    tag: &str,
    text: &str,
    files: &[(&str, String)],
    args: &[&str],
    out: Option<&Path>,
    wrapper: &[String],
) -> Running {
    for (name, content) in files {
        std::fs::write(dir.path().join(name), content).expect("write scenario file");
    }
    let sc = dir.path().join("scenario.toml");
    std::fs::write(&sc, text).expect("write scenario");
    let out = out.map_or_else(|| dir.path().join("out"), Path::to_path_buf);
    let run_id = unique_id(tag);
    let orchestrator = bin("orchestrator");
    let mut cmd = match wrapper.split_first() {
        Some((program, rest)) => {
            let mut c = Command::new(program);
            c.args(rest).arg(&orchestrator);
            c
        }
        None => Command::new(&orchestrator),
    };
    let child = cmd
        // Deposited ballast beds are cached next to the binaries, shared by the tests of a build and
        // never in the user's own cache.
        .env("COSIM_CACHE_DIR", bin_dir().join("cosim-test-cache"))
        .args(["run", "--quiet", "--run-id", &run_id])
        .args(args)
        .arg("--out")
        .arg(&out)
        .arg(&sc)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start orchestrator");
    Running {
        dir,
        out,
        run_id,
        child,
        start: Instant::now(),
    }
}

/// Runs `orchestrator check` on the scenario text with `files` written next to it; returns
/// (exit code, stdout, stderr).
pub fn check_with_files(text: &str, files: &[(&str, String)]) -> (Option<i32>, String, String) {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, content) in files {
        std::fs::write(dir.path().join(name), content).expect("write scenario file");
    }
    let sc = dir.path().join("scenario.toml");
    std::fs::write(&sc, text).expect("write scenario");
    let o = Command::new(bin("orchestrator"))
        .arg("check")
        .arg(&sc)
        .stdin(Stdio::null())
        .output()
        .expect("run orchestrator check");
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The absolute path of `rel`, a path relative to the repository's root (e.g.
/// `plugins/oofem/oofem-participant`), as a string for command lines and scenario files.
pub fn repo_path(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel)
        .to_string_lossy()
        .into_owned()
}

/// The text of a file of the repository's `scenarios/` folder.
pub fn shipped_scenario(name: &str) -> String {
    let p = repo_path(&format!("scenarios/{name}"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

/// Asserts that every value of every column of a monitors CSV is finite.
pub fn assert_monitors_finite(csv: &CsvTable) {
    for name in &csv.header {
        let col = csv_column(csv, name);
        assert!(
            col.iter().all(|v| v.is_finite()),
            "monitor {name} has a non-finite value"
        );
    }
}

/// Mean of `v` over the rows whose time lies in [a, b].
pub fn window_mean(time: &[f64], v: &[f64], a: f64, b: f64) -> f64 {
    let w: Vec<f64> = time
        .iter()
        .zip(v)
        .filter(|(t, _)| (a..=b).contains(*t))
        .map(|(_, x)| *x)
        .collect();
    assert!(!w.is_empty(), "no rows in [{a}, {b}] s");
    w.iter().sum::<f64>() / w.len() as f64
}

/// Column `name` of a CSV, as numbers; panics naming the file and its columns if there is none.
pub fn csv_column(csv: &CsvTable, name: &str) -> Vec<f64> {
    csv.column(name).unwrap_or_else(|e| panic!("{e}"))
}

/// A `command` (TOML array) that starts `program` detached from the orchestrator: in its own
/// session, with init as its parent, as a participant started by other means than the
/// orchestrator would be (by hand, by a batch system). The launcher itself stays, as the
/// process the orchestrator watches, until it is stopped or the orchestrator dies.
pub fn detached(program: &str) -> String {
    format!("[\"sh\", \"-c\", \"setsid -f \\\"$@\\\"; exec sleep 3600\", \"sh\", \"{program}\"]")
}

/// Whether process `pid` exists (a zombie counts as gone).
pub fn alive(pid: i32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the command name in parentheses: Z is a zombie.
        Ok(stat) => !stat
            .rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z'),
        Err(_) => false,
    }
}

/// The parent process id of `pid`, from /proc.
pub fn parent_of(pid: i32) -> i32 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("read /proc stat");
    stat.rsplit(')')
        .next()
        .and_then(|rest| rest.split_whitespace().nth(1))
        .and_then(|p| p.parse().ok())
        .expect("ppid in /proc stat")
}

/// Waits up to `limit` for process `pid` to be gone; returns how long it took, or `None`.
pub fn wait_gone(pid: i32, limit: Duration) -> Option<Duration> {
    let t = Instant::now();
    while t.elapsed() < limit {
        if !alive(pid) {
            return Some(t.elapsed());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}

/// Runs `program args` once per test process and panics with its stderr, naming `what`, if it
/// fails: for launchers that create an environment (or install a solver) on first use. Concurrent
/// callers wait for the first one.
pub fn prepare_once(what: &str, program: &str, args: &[&str]) {
    use std::collections::BTreeMap;
    use std::sync::Mutex;
    static DONE: Mutex<BTreeMap<String, Result<(), String>>> = Mutex::new(BTreeMap::new());
    let mut done = DONE.lock().unwrap_or_else(|e| e.into_inner());
    let r = done.entry(program.to_string()).or_insert_with(|| {
        let o = Command::new(program)
            .args(args)
            .stdin(Stdio::null())
            .output()
            .map_err(|e| format!("cannot run {program}: {e}"))?;
        if o.status.success() {
            Ok(())
        } else {
            Err(String::from_utf8_lossy(&o.stderr).into_owned())
        }
    });
    if let Err(e) = r {
        panic!("{what} failed:\n{e}");
    }
}

/// The impulse balance of a body dropped onto the FEM under gravity alone besides the contact
/// (no damping on it): the impulse the FEM received over the run, the sum of `fem.fext_z` times
/// the window `dt`, equals the momentum the body gave up to the contact, -(p_z(T) - m v0 - m g T),
/// from the DEM's `dem.momentum_z`. Both are sums of the same contact forces, so they agree to
/// round-off: asserted to 1e-9 of the impulse, and the impulse must exceed `least` (N s) in
/// magnitude (there was an impact). Returns the impulse received (N s).
pub fn assert_impulse_balance(
    m: &CsvTable,
    dt: f64,
    mass: f64,
    v0: f64,
    g: f64,
    least: f64,
) -> f64 {
    let received: f64 = csv_column(m, "fem.fext_z").iter().sum::<f64>() * dt;
    let pz = csv_column(m, "dem.momentum_z");
    let duration = pz.len() as f64 * dt;
    let given = -(pz[pz.len() - 1] - mass * v0 - mass * g * duration);
    assert!(received.abs() > least, "no impact: impulse {received} N s");
    assert!(
        (received - given).abs() <= 1e-9 * given.abs(),
        "the FEM received {received:e} N s, the body gave {given:e} N s"
    );
    received
}

/// The number after `key = ` on the first line of `summary` (a `summary.txt`) that starts with `key`;
/// panics, showing the summary, if there is none.
pub fn summary_value(summary: &str, key: &str) -> f64 {
    let line = summary.lines().find(|l| l.starts_with(key));
    let line = line.unwrap_or_else(|| panic!("no {key} in summary.txt:\n{summary}"));
    let v = line
        .split('=')
        .nth(1)
        .and_then(|v| v.split_whitespace().next());
    v.and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("summary.txt: no number in {line}"))
}
