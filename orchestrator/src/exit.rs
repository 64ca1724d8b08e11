//! Exit codes of the orchestrator (documented in the README) and the error that carries one.

/// What a non-zero process exit code means (0: the run finished).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// An internal error (shared memory, file system) or bad command line.
    Internal = 1,
    /// The scenario (or a participant's part of it) is invalid.
    BadScenario = 2,
    /// A participant reported Failed (solver error, NaN, bad input found at setup, ...).
    ParticipantFailed = 3,
    /// A participant exited or crashed without being told to stop.
    ParticipantDied = 4,
    /// A participant hung: no answer within the step (or setup) timeout.
    Hung = 5,
    /// A protocol violation: version mismatch, data tagged with the wrong step, a wrong status.
    Protocol = 6,
    /// Stopped by Ctrl-C or SIGTERM (outputs are complete up to the last finished step).
    Interrupted = 130,
}

/// A failed run: the exit code and the message for the user.
#[derive(Debug)]
pub struct RunError {
    pub exit: Exit,
    pub message: String,
    /// The participant the error is about, and its failure code if it reported one (`None`: it
    /// died or hung).
    pub about: Option<(protocol::Role, Option<protocol::FailCode>)>,
}

impl RunError {
    pub fn new(exit: Exit, message: impl Into<String>) -> RunError {
        RunError {
            exit,
            message: message.into(),
            about: None,
        }
    }

    /// The same error, about participant `role` (with the code it reported).
    pub fn about(mut self, role: protocol::Role, code: Option<protocol::FailCode>) -> RunError {
        self.about = Some((role, code));
        self
    }
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}
