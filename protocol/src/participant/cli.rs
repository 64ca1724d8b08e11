//! The participant command line of PROTOCOL.md §1, shared by every Rust participant:
//! `--run ID --role ROLE --config SCENARIO --out DIR`, or `--role ROLE --config SCENARIO --check`.

use std::path::PathBuf;

use crate::{Role, RunId};

/// The participant arguments (flatten into a clap parser).
#[derive(Debug, Clone, clap::Args)]
pub struct ParticipantArgs {
    /// Run id (participant mode; given by the orchestrator).
    #[arg(long)]
    pub run: Option<String>,
    /// Role in the run: dem or fem.
    #[arg(long)]
    pub role: Option<Role>,
    /// The scenario file; the participant reads its own table from it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output folder of this participant.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only validate this participant's part of the scenario, then exit.
    #[arg(long)]
    pub check: bool,
}

/// What the arguments ask for.
#[derive(Debug, Clone)]
pub enum Mode {
    /// Validate the scenario's table and exit.
    Check { config: PathBuf },
    /// Take part in a run.
    Run {
        run: RunId,
        config: PathBuf,
        out: PathBuf,
    },
}

impl ParticipantArgs {
    /// Whether any participant argument was given.
    pub fn given(&self) -> bool {
        self.run.is_some() || self.role.is_some() || self.config.is_some() || self.check
    }

    /// Checks the combination for a participant of role `expected`.
    pub fn mode(&self, expected: Role) -> Result<Mode, String> {
        match self.role {
            Some(r) if r == expected => {}
            Some(r) => return Err(format!("this program plays the {expected} role, not {r}")),
            None => return Err("--role is required".into()),
        }
        let config = self.config.clone().ok_or("--config is required")?;
        if self.check {
            return Ok(Mode::Check { config });
        }
        let run = RunId::new(
            self.run
                .as_deref()
                .ok_or("--run is required (or --check)")?,
        )
        .map_err(|e| e.to_string())?;
        let out = self.out.clone().ok_or("--out is required")?;
        Ok(Mode::Run { run, config, out })
    }
}
