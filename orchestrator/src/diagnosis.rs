//! After a fault: what each participant said that nobody read yet, and where each process
//! stands, with the first cause first. A participant that fails on its own (a Failed sent
//! unasked, or an exit) usually makes the other one fail next for want of its data; the error
//! the orchestrator met first is then only the consequence.

use std::time::{Duration, Instant};

use protocol::coordinator::Coordinator;
use protocol::{FailCode, Role, Status, StatusKind};

use crate::exit::{Exit, RunError};
use crate::session::Procs;
use crate::stepping::{exit_for, log_tail};

/// How long a participant that reported a failure gets to exit before its state is reported.
const GRACE: Duration = Duration::from_millis(500);

/// `err`, completed with every participant's unread statuses and process state; when it is the
/// consequence of another participant's failure or death, that cause comes first and decides
/// the exit code.
pub(crate) fn diagnose(coord: &mut Coordinator, procs: &mut Procs, err: RunError) -> RunError {
    let mut unread: [Vec<Status>; 2] = Default::default();
    let deadline = Instant::now() + GRACE;
    loop {
        for role in Role::ALL {
            unread[role.index()].extend(coord.pending(role).unwrap_or_default());
        }
        // Wait (briefly) for those that said they failed, or that the error is about, to exit.
        let waiting = Role::ALL.into_iter().any(|r| {
            let concerned =
                unread[r.index()].iter().any(is_failed) || err.about.is_some_and(|(a, _)| a == r);
            concerned && procs.p[r.index()].exit_reason().is_none()
        });
        if !waiting || Instant::now() >= deadline {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let state: Vec<Option<String>> = Role::ALL
        .into_iter()
        .map(|r| procs.p[r.index()].exit_reason())
        .collect();
    let anything = err.about.is_some()
        || unread.iter().any(|u| !u.is_empty())
        || state.iter().any(Option::is_some);
    if !anything {
        return err;
    }

    let first = first_cause(&err, &unread, &state, procs);
    let mut lines = Vec::new();
    let (exit, about) = match &first {
        Some(c) => {
            lines.push(c.message.clone());
            lines.push(format!("then: {}", err.message));
            (c.exit, c.about)
        }
        None => {
            lines.push(err.message.clone());
            (err.exit, err.about)
        }
    };
    let report: Vec<String> = Role::ALL
        .into_iter()
        .map(|r| {
            let s = state[r.index()].clone().unwrap_or_else(|| "running".into());
            let u = &unread[r.index()];
            if u.is_empty() {
                format!("{r} {s}, no unread status")
            } else {
                let list: Vec<String> = u.iter().map(describe).collect();
                format!("{r} {s}, unread: {}", list.join("; "))
            }
        })
        .collect();
    lines.push(format!("participants: {}", report.join(" | ")));
    let mut e = RunError::new(exit, lines.join("\n  "));
    e.about = about;
    e
}

fn is_failed(s: &Status) -> bool {
    s.kind == StatusKind::Failed as u32
}

/// A status in a line: its kind, step and (for Failed) code and message.
fn describe(s: &Status) -> String {
    match StatusKind::from_u32(s.kind) {
        Some(StatusKind::Failed) => format!(
            "Failed at step {} ({}): {}",
            s.step,
            FailCode::from_u32(s.code).as_str(),
            s.message()
        ),
        Some(k) => format!("{k:?} for step {}", s.step),
        None => format!("status kind {} for step {}", s.kind, s.step),
    }
}

struct Cause {
    message: String,
    exit: Exit,
    about: Option<(Role, Option<FailCode>)>,
}

/// The other participant's failure or death when `err` is only its consequence: `err` is about
/// missing or mistagged data (its peer did not deliver), or it is not about a participant's own
/// report at all while the other said Failed unasked.
fn first_cause(
    err: &RunError,
    unread: &[Vec<Status>; 2],
    state: &[Option<String>],
    procs: &Procs,
) -> Option<Cause> {
    let consequence_of = |peer: Role| match err.about {
        Some((r, Some(FailCode::MissingData | FailCode::WrongStep))) => r != peer,
        Some((_, Some(_))) => false,
        // Died or hung, or no participant named: an unasked Failed of the other came first.
        Some((r, None)) => r != peer,
        None => true,
    };
    for peer in Role::ALL {
        if !consequence_of(peer) {
            continue;
        }
        if let Some(s) = unread[peer.index()].iter().find(|s| is_failed(s)) {
            let code = FailCode::from_u32(s.code);
            return Some(Cause {
                message: format!(
                    "{peer} participant failed at step {} ({}): {}",
                    s.step,
                    code.as_str(),
                    s.message()
                ),
                exit: exit_for(code),
                about: Some((peer, Some(code))),
            });
        }
    }
    // A peer that died without a word, when the error is that its data is missing.
    if let Some((r, Some(FailCode::MissingData | FailCode::WrongStep))) = err.about {
        let peer = r.other();
        if let Some(reason) = &state[peer.index()] {
            return Some(Cause {
                message: format!(
                    "{peer} participant {reason}{}",
                    log_tail(&procs.logs[peer.index()], 6)
                ),
                exit: Exit::ParticipantDied,
                about: Some((peer, None)),
            });
        }
    }
    None
}
