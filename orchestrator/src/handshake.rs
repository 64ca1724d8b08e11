//! The protocol's phases around the step loop, from the orchestrator's side (PROTOCOL.md §4):
//! hello (both participants speak this protocol version), setup (FEM first: it publishes the
//! interface the DEM reads; each answers Ready with its critical time step and monitor names),
//! and stop (both finish their outputs and answer Stopped).

use std::time::Duration;

use protocol::coordinator::Coordinator;
use protocol::{CommandKind, PROTOCOL_VERSION, Role, StatusKind};

use crate::exit::{Exit, RunError};
use crate::monitors;
use crate::resume::Resume;
use crate::scenario::Scenario;
use crate::session::Procs;
use crate::stepping::{cmd, expect, wait_for};

/// What the participants said when ready, by [`Role::index`].
pub(crate) struct Ready {
    /// Critical time steps (s); infinite for a participant that sets no limit.
    pub critical: [f64; 2],
    /// Monitor columns, `<role>.<name>`.
    pub monitor_names: [Vec<String>; 2],
    /// Capabilities announced in Ready ([`protocol::CAP_AHEAD`]).
    pub capabilities: [u32; 2],
}

impl Ready {
    /// Whether both participants take windows granted ahead, so that the serial window's
    /// critical path can skip the orchestrator (PROTOCOL.md §4, "Windows granted ahead").
    pub fn ahead(&self) -> bool {
        self.capabilities
            .iter()
            .all(|c| c & protocol::CAP_AHEAD != 0)
    }

    /// The first participant that announced it cannot checkpoint
    /// ([`protocol::CAP_NO_CHECKPOINT`]), if any.
    pub fn cannot_checkpoint(&self) -> Option<Role> {
        Role::ALL
            .into_iter()
            .find(|r| self.capabilities[r.index()] & protocol::CAP_NO_CHECKPOINT != 0)
    }
}

/// Waits for both Hellos and refuses a participant that speaks another protocol version.
pub(crate) fn hello(
    coord: &mut Coordinator,
    procs: &mut Procs,
    timeout: Duration,
) -> Result<(), RunError> {
    let phase = "while starting";
    let hellos = wait_for(coord, procs, &Role::ALL, timeout, phase)?;
    for h in &hellos {
        expect(h, StatusKind::Hello, None, phase)?;
        if h.status.protocol_version != PROTOCOL_VERSION {
            return Err(RunError::new(
                Exit::Protocol,
                format!(
                    "{} participant ({} {}) speaks protocol version {}, this orchestrator speaks version {PROTOCOL_VERSION}",
                    h.role,
                    h.status.name(),
                    h.status.version(),
                    h.status.protocol_version
                ),
            ));
        }
        tracing::info!(role = %h.role, solver = %h.status.name(), version = %h.status.version(), pid = h.status.pid, "participant connected");
    }
    Ok(())
}

/// Sets up the FEM, then the DEM, in the scenario's scheme; a resumed run's Setup carries the
/// checkpoint's step, time and folder. Returns what they answered when ready.
pub(crate) fn setup(
    sc: &Scenario,
    resume: Option<&Resume>,
    coord: &mut Coordinator,
    procs: &mut Procs,
    timeout: Duration,
) -> Result<Ready, RunError> {
    let mut setup = cmd(CommandKind::Setup);
    setup.protocol_version = PROTOCOL_VERSION;
    setup.scheme = sc.scheme as u32;
    if let Some(r) = resume {
        setup.step = r.step;
        setup.time = r.time;
        setup
            .set_path(&r.dir.to_string_lossy())
            .map_err(|e| RunError::new(Exit::Internal, e.to_string()))?;
    }
    let mut ready = Ready {
        critical: [f64::INFINITY; 2],
        monitor_names: Default::default(),
        capabilities: [0; 2],
    };
    for role in [Role::Fem, Role::Dem] {
        let phase = "during setup";
        // What the participant logs from here on (a resumed run appends to the log).
        let log_start = std::fs::metadata(&procs.logs[role.index()]).map_or(0, |m| m.len());
        coord.send(role, setup).map_err(|e| {
            RunError::new(Exit::Internal, format!("cannot send Setup to {role}: {e}"))
        })?;
        // Setup can take minutes (a DEM depositing its ballast bed): say where its progress shows.
        tracing::info!(%role, log = %procs.logs[role.index()].display(), "participant setting up (progress in its log)");
        let r = wait_for(coord, procs, &[role], timeout, phase);
        relay_warnings(role, &procs.logs[role.index()], log_start);
        let r = r?;
        expect(&r[0], StatusKind::Ready, None, phase)?;
        ready.critical[role.index()] = r[0].status.critical_dt;
        ready.capabilities[role.index()] = r[0].status.capabilities;
        ready.monitor_names[role.index()] = monitors::role_columns(role, &r[0].status.message());
        tracing::info!(%role, critical_dt = r[0].status.critical_dt, "participant ready");
    }
    Ok(ready)
}

/// Repeats on the terminal (and in the orchestrator's log) the warnings a participant wrote to
/// its log during setup, which the user would otherwise not see: e.g. that no stone can reach
/// the FEM interface. Lines of the `tracing` format (` WARN `) and Python's (`WARNING`) count;
/// colour codes are dropped.
fn relay_warnings(role: Role, log: &std::path::Path, from: u64) {
    let Ok(bytes) = std::fs::read(log) else {
        return;
    };
    let text = String::from_utf8_lossy(bytes.get(from as usize..).unwrap_or_default());
    for line in text.lines() {
        let plain = strip_ansi(line);
        let Some(at) = plain.find(" WARN ").or_else(|| plain.find("WARNING")) else {
            continue;
        };
        let message = plain[at..]
            .trim_start_matches(" WARN ")
            .trim_start_matches("WARNING")
            .trim_start_matches(':')
            .trim();
        // Without the `tracing` target (`crate::module: `).
        let message = match message.split_once(": ") {
            Some((target, rest)) if target.contains("::") && !target.contains(' ') => rest,
            _ => message,
        };
        tracing::warn!("{role} participant: {message}");
    }
}

/// `s` without ANSI escape sequences (ESC [ … letter).
fn strip_ansi(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for d in chars.by_ref() {
                if d.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// Sends Stop to both and waits for both Stopped. From here on a Ctrl-C neither cuts the orderly
/// stop short nor (if one ended the steps) counts as the wait's failure.
pub(crate) fn stop(
    coord: &mut Coordinator,
    procs: &mut Procs,
    timeout: Duration,
) -> Result<(), RunError> {
    let phase = "while stopping";
    for role in Role::ALL {
        coord.send(role, cmd(CommandKind::Stop)).map_err(|e| {
            RunError::new(Exit::Internal, format!("cannot send Stop to {role}: {e}"))
        })?;
    }
    procs.interrupted = false;
    procs.stopping = true;
    for role in Role::ALL {
        match wait_for(coord, procs, &[role], timeout, phase) {
            Ok(r) => expect(&r[0], StatusKind::Stopped, None, phase)?,
            // A participant excused from Stop (it refused the interrupt's checkpoint, and the
            // protocol lets it exit after a Failed) that has exited answers nothing.
            Err(_)
                if procs.excused[role.index()] && procs.p[role.index()].exit_reason().is_some() => {
            }
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_codes_are_stripped() {
        let line = "\u{1b}[2m2026-12-21T14:43:51Z\u{1b}[0m \u{1b}[33m WARN\u{1b}[0m dem: far away";
        assert_eq!(strip_ansi(line), "2026-12-21T14:43:51Z  WARN dem: far away");
    }
}
