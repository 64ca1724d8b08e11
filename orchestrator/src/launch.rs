//! Starting and stopping participant processes.
//!
//! Each participant runs `EXE ... --run ID --role ROLE --config SCENARIO --out DIR [TRANSPORT]`
//! (TRANSPORT: `--transport zenoh --zenoh-connect ENDPOINT ...` on a zenoh run) in its own
//! process group (so a Ctrl-C in the terminal reaches only the orchestrator, which then stops the
//! run in order), with stdout and stderr in `logs/<role>.log`, and with the parent-death signal
//! set to SIGKILL (so it cannot outlive an orchestrator that was killed).

use std::ffi::OsString;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use protocol::{Role, RunId};

/// A running participant.
pub struct Participant {
    pub role: Role,
    pub program: String,
    /// The process; `None` for a participant that attaches by itself (started by other means,
    /// on another host: `[simulation.zenoh] attach`), watched through the transport only.
    child: Option<Child>,
    exited: Option<std::process::ExitStatus>,
}

/// The command line of a participant: the scenario's `command`, or the built-in server
/// (`dem-server` / `fem-server`) next to the orchestrator executable.
pub fn command_line(
    role: Role,
    configured: &Option<Vec<String>>,
    scenario_dir: &Path,
) -> Result<Vec<String>, String> {
    match configured {
        Some(c) => {
            let mut c = c.clone();
            // A relative program path with a separator is relative to the scenario folder;
            // a bare name is looked up on PATH.
            if c[0].contains('/') && Path::new(&c[0]).is_relative() {
                c[0] = scenario_dir.join(&c[0]).to_string_lossy().into_owned();
            }
            Ok(c)
        }
        None => {
            let exe = std::env::current_exe()
                .map_err(|e| format!("cannot locate the orchestrator executable: {e}"))?;
            let dir = exe.parent().unwrap_or(Path::new("."));
            let server = dir.join(format!("{role}-server"));
            if !server.exists() {
                return Err(format!(
                    "the built-in {role} participant {} does not exist; build it (cargo build --release) or set {role}.command",
                    server.display()
                ));
            }
            Ok(vec![server.to_string_lossy().into_owned()])
        }
    }
}

/// What follows a participant's command line (PROTOCOL.md §1): `--run ID --role ROLE --config
/// SCENARIO --out DIR`, then `extra` (the transport's arguments).
pub fn participant_args(
    role: Role,
    run: &RunId,
    scenario: &Path,
    out: &Path,
    extra: &[String],
) -> Vec<OsString> {
    let mut a: Vec<OsString> = ["--run", run.as_str(), "--role", role.as_str(), "--config"]
        .map(OsString::from)
        .to_vec();
    a.push(scenario.into());
    a.push("--out".into());
    a.push(out.into());
    a.extend(extra.iter().map(OsString::from));
    a
}

/// How a participant is started, besides its command line and paths.
#[derive(Debug, Clone, Copy, Default)]
pub struct SpawnOptions<'a> {
    /// Append to the log (a resumed run) instead of starting it afresh.
    pub append_log: bool,
    /// Ask the participant to place its threads (`cosim_util::threads::PIN_ENV`).
    pub pin_threads: bool,
    /// Appended after `--out DIR`: the transport's arguments (`--transport zenoh ...`).
    pub extra_args: &'a [String],
}

impl Participant {
    /// Starts a participant of `run`.
    pub fn spawn(
        role: Role,
        cmdline: &[String],
        run: &RunId,
        scenario: &Path,
        out: &Path,
        log: &Path,
        options: SpawnOptions,
    ) -> Result<Participant, String> {
        let SpawnOptions {
            append_log,
            pin_threads,
            extra_args,
        } = options;
        let log_file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append_log)
            .truncate(!append_log)
            .open(log)
            .map_err(|e| format!("cannot create {}: {e}", log.display()))?;
        let log_err = log_file
            .try_clone()
            .map_err(|e| format!("cannot open {}: {e}", log.display()))?;
        let mut cmd = Command::new(&cmdline[0]);
        cmd.args(&cmdline[1..])
            .args(participant_args(role, run, scenario, out, extra_args))
            .stdin(Stdio::null())
            .stdout(log_file)
            .stderr(log_err)
            .process_group(0);
        if pin_threads {
            cmd.env(cosim_util::threads::PIN_ENV, "1");
        }
        // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                if libc::prctl(
                    libc::PR_SET_PDEATHSIG,
                    libc::SIGKILL as libc::c_ulong,
                    0,
                    0,
                    0,
                ) != 0
                {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let child = cmd
            .spawn()
            .map_err(|e| format!("cannot start the {role} participant '{}': {e}", cmdline[0]))?;
        Ok(Participant {
            role,
            program: cmdline[0].clone(),
            child: Some(child),
            exited: None,
        })
    }

    /// A participant that is started by other means and attaches to the run by itself; the
    /// orchestrator has no process of it (it watches it through the transport's liveness).
    pub fn attached(role: Role, program: &str) -> Participant {
        Participant {
            role,
            program: program.to_string(),
            child: None,
            exited: None,
        }
    }

    /// The process id (0 for an attached participant, whose process is not ours).
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// If the process has exited: how (e.g. "exited with code 3", "was killed by signal 9
    /// (SIGKILL)"). Never for an attached participant.
    pub fn exit_reason(&mut self) -> Option<String> {
        if self.exited.is_none() {
            self.exited = self
                .child
                .as_mut()
                .and_then(|c| c.try_wait().ok().flatten());
        }
        self.exited.map(describe)
    }

    /// Waits up to `grace` for the process to exit by itself, then kills it. Always reaps it.
    /// An attached participant is not ours to wait for or kill: it has ended its part once it
    /// acknowledged Stop (or it is gone), so this returns at once.
    pub fn finish(&mut self, grace: Duration) -> Option<String> {
        if self.child.is_none() {
            return Some("attached".into());
        }
        let deadline = Instant::now() + grace;
        while Instant::now() < deadline {
            if let Some(r) = self.exit_reason() {
                return Some(r);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        self.kill();
        None
    }

    /// Kills the process (and its process group) with SIGKILL and reaps it.
    pub fn kill(&mut self) {
        let Some(child) = self.child.as_mut() else {
            return;
        };
        if self.exited.is_some() {
            return;
        }
        // SAFETY: plain syscall; the group id is the child's pid (process_group(0)).
        unsafe {
            libc::kill(-(child.id() as i32), libc::SIGKILL);
        }
        let _ = child.kill();
        self.exited = child.wait().ok();
    }

    /// Whether it exited with status 0 (an attached participant's exit status is not ours to
    /// see: it counts as succeeded once it acknowledged Stop).
    pub fn succeeded(&mut self) -> bool {
        if self.child.is_none() {
            return true;
        }
        self.exit_reason();
        self.exited.is_some_and(|s| s.success())
    }
}

impl Drop for Participant {
    fn drop(&mut self) {
        self.kill();
    }
}

fn describe(s: std::process::ExitStatus) -> String {
    if let Some(code) = s.code() {
        format!("exited with code {code}")
    } else if let Some(sig) = s.signal() {
        let name = match sig {
            libc::SIGKILL => " (SIGKILL)",
            libc::SIGSEGV => " (SIGSEGV)",
            libc::SIGABRT => " (SIGABRT)",
            libc::SIGTERM => " (SIGTERM)",
            libc::SIGINT => " (SIGINT)",
            libc::SIGBUS => " (SIGBUS)",
            _ => "",
        };
        format!("was killed by signal {sig}{name}")
    } else {
        "ended".into()
    }
}

/// Path of a participant's log in the run folder.
pub fn log_path(run_dir: &Path, role: Role) -> PathBuf {
    run_dir.join("logs").join(format!("{role}.log"))
}
