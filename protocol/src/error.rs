use crate::Role;

/// Codes of a `Failed` status ([`crate::Status::code`]); stable wire values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum FailCode {
    /// The participant's configuration is invalid.
    Config = 1,
    /// Setup failed (mesh, stones, restore).
    Setup = 2,
    /// A data sample carried another step (or run) than expected.
    WrongStep = 3,
    /// Received data or the solver's own state contains NaN or infinity.
    NonFinite = 4,
    /// Data that the protocol guarantees to be there was missing.
    MissingData = 5,
    /// The solver failed numerically or otherwise during a step.
    Solver = 6,
    /// Protocol versions differ.
    VersionMismatch = 7,
    /// Writing output or a checkpoint failed.
    Io = 8,
    /// A command arrived that is not allowed in the current state.
    Protocol = 9,
    /// The requested feature (e.g. checkpoints) is not supported by this participant.
    Unsupported = 10,
    /// Anything else.
    Internal = 11,
}

impl FailCode {
    /// Decodes a wire value (unknown values become `Internal`).
    pub fn from_u32(v: u32) -> FailCode {
        use FailCode::*;
        match v {
            1 => Config,
            2 => Setup,
            3 => WrongStep,
            4 => NonFinite,
            5 => MissingData,
            6 => Solver,
            7 => VersionMismatch,
            8 => Io,
            9 => Protocol,
            10 => Unsupported,
            _ => Internal,
        }
    }

    /// A short lower-case name.
    pub fn as_str(self) -> &'static str {
        use FailCode::*;
        match self {
            Config => "configuration error",
            Setup => "setup error",
            WrongStep => "wrong step tag",
            NonFinite => "non-finite value",
            MissingData => "missing data",
            Solver => "solver error",
            VersionMismatch => "protocol version mismatch",
            Io => "i/o error",
            Protocol => "protocol violation",
            Unsupported => "unsupported",
            Internal => "internal error",
        }
    }
}

/// Errors of the transport and the handshake.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The transport failed while `context`; `detail` is its own description.
    #[error("{transport}: {context}: {detail}")]
    Ipc {
        /// The transport's name ("iceoryx2", "zenoh").
        transport: &'static str,
        context: String,
        detail: String,
    },
    #[error("invalid run id '{0}': use 1 to 64 characters from [A-Za-z0-9_-]")]
    InvalidRunId(String),
    #[error("{what} is {len} bytes long, at most {max} fit")]
    TooLong {
        what: &'static str,
        len: usize,
        max: usize,
    },
    #[error("{topic} sample from {from} is tagged step {got}, expected step {expected}")]
    WrongStep {
        topic: &'static str,
        from: Role,
        expected: u64,
        got: u64,
    },
    #[error(
        "{topic} sample from {from} belongs to another run (run tag {got:#x}, expected {expected:#x})"
    )]
    WrongRun {
        topic: &'static str,
        from: Role,
        expected: u64,
        got: u64,
    },
    /// The header's element count disagrees with the payload's length.
    #[error(
        "{topic} sample from {from} for step {step}: the header's count is {header}, but the payload holds {payload} elements{}",
        expected_note(.expected)
    )]
    CountMismatch {
        topic: &'static str,
        from: Role,
        step: u64,
        header: u64,
        payload: usize,
        /// The count the receiver expects, if it knows one.
        expected: Option<usize>,
    },
    /// A sample whose element count is consistent but not one per interface node.
    #[error(
        "{topic} sample from {from} for step {step}: {got} elements, expected {expected} (one per interface node)"
    )]
    WrongCount {
        topic: &'static str,
        from: Role,
        step: u64,
        expected: usize,
        got: usize,
    },
    #[error("{topic} from {from} for step {step}: element {index} is not finite ({value})")]
    NonFinite {
        topic: &'static str,
        from: Role,
        step: u64,
        index: usize,
        value: f64,
    },
    #[error("no {topic} sample from {from} for step {step} (the protocol guarantees it is there)")]
    Missing {
        topic: &'static str,
        from: Role,
        step: u64,
    },
    #[error("{topic}: {count} elements exceed the publisher's capacity of {capacity}")]
    Capacity {
        topic: &'static str,
        count: usize,
        capacity: usize,
    },
    #[error("the orchestrator is gone ({0})")]
    OrchestratorGone(String),
    #[error("protocol violation: {0}")]
    Protocol(String),
}

fn expected_note(expected: &Option<usize>) -> String {
    expected.map_or(String::new(), |e| {
        format!("; {e} expected (one per interface node)")
    })
}

impl Error {
    /// The `Failed` code a participant reports for this error.
    pub fn fail_code(&self) -> FailCode {
        match self {
            Error::WrongStep { .. }
            | Error::WrongRun { .. }
            | Error::CountMismatch { .. }
            | Error::WrongCount { .. } => FailCode::WrongStep,
            Error::NonFinite { .. } => FailCode::NonFinite,
            Error::Missing { .. } => FailCode::MissingData,
            Error::Protocol(_) => FailCode::Protocol,
            _ => FailCode::Internal,
        }
    }
}
