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
    };
    for role in [Role::Fem, Role::Dem] {
        let phase = "during setup";
        coord.send(role, setup).map_err(|e| {
            RunError::new(Exit::Internal, format!("cannot send Setup to {role}: {e}"))
        })?;
        // Setup can take minutes (a DEM depositing its ballast bed): say where its progress shows.
        tracing::info!(%role, log = %procs.logs[role.index()].display(), "participant setting up (progress in its log)");
        let r = wait_for(coord, procs, &[role], timeout, phase)?;
        expect(&r[0], StatusKind::Ready, None, phase)?;
        ready.critical[role.index()] = r[0].status.critical_dt;
        ready.monitor_names[role.index()] = monitors::role_columns(role, &r[0].status.message());
        tracing::info!(%role, critical_dt = r[0].status.critical_dt, "participant ready");
    }
    Ok(ready)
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
    let r = wait_for(coord, procs, &Role::ALL, timeout, phase)?;
    for s in &r {
        expect(s, StatusKind::Stopped, None, phase)?;
    }
    Ok(())
}
