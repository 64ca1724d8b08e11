//! The participant command line of PROTOCOL.md §1, shared by every Rust participant:
//! `--run ID --role ROLE --config SCENARIO --out DIR [--transport zenoh --zenoh-connect ENDPOINT
//! [--zenoh-tls-ca PEM --zenoh-tls-cert PEM --zenoh-tls-key PEM]]`, or
//! `--role ROLE --config SCENARIO --check`.

use std::path::PathBuf;

use crate::transport::TRANSPORTS;
use crate::{Role, RunId, TlsFiles, Transport, ZenohSettings};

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
    /// The run's transport: iceoryx2 (one host, the default) or zenoh (given by the
    /// orchestrator when the scenario asks for it).
    #[arg(long, default_value = TRANSPORTS[0], value_parser = TRANSPORTS)]
    pub transport: String,
    /// zenoh: an endpoint of the orchestrator to connect to, e.g. tcp/169.254.10.1:7447
    /// (repeatable).
    #[arg(long = "zenoh-connect", value_name = "ENDPOINT")]
    pub zenoh_connect: Vec<String>,
    /// zenoh over mutual TLS: the run's certificate authority (PEM).
    #[arg(long = "zenoh-tls-ca", value_name = "PEM")]
    pub zenoh_tls_ca: Option<PathBuf>,
    /// zenoh over mutual TLS: this participant's certificate (PEM).
    #[arg(long = "zenoh-tls-cert", value_name = "PEM")]
    pub zenoh_tls_cert: Option<PathBuf>,
    /// zenoh over mutual TLS: this participant's private key (PEM).
    #[arg(long = "zenoh-tls-key", value_name = "PEM")]
    pub zenoh_tls_key: Option<PathBuf>,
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
        transport: Transport,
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
        let transport = self.transport()?;
        Ok(Mode::Run {
            run,
            config,
            out,
            transport,
        })
    }

    /// The transport the arguments name, with its endpoints.
    fn transport(&self) -> Result<Transport, String> {
        let tls_given = [
            &self.zenoh_tls_ca,
            &self.zenoh_tls_cert,
            &self.zenoh_tls_key,
        ]
        .iter()
        .filter(|p| p.is_some())
        .count();
        if self.transport != TRANSPORTS[1] {
            if !self.zenoh_connect.is_empty() || tls_given > 0 {
                return Err("--zenoh-* options need --transport zenoh".into());
            }
            return Ok(Transport::Iceoryx2);
        }
        if self.zenoh_connect.is_empty() {
            return Err(
                "--transport zenoh needs --zenoh-connect ENDPOINT (the orchestrator's)".into(),
            );
        }
        let tls = match (
            &self.zenoh_tls_ca,
            &self.zenoh_tls_cert,
            &self.zenoh_tls_key,
        ) {
            (Some(ca), Some(cert), Some(key)) => Some(TlsFiles {
                root_ca: ca.clone(),
                certificate: cert.clone(),
                private_key: key.clone(),
            }),
            (None, None, None) => None,
            _ => {
                return Err(
                    "--zenoh-tls-ca, --zenoh-tls-cert and --zenoh-tls-key go together".into(),
                );
            }
        };
        Ok(Transport::Zenoh(ZenohSettings {
            listen: Vec::new(),
            connect: self.zenoh_connect.clone(),
            tls,
        }))
    }
}
