//! Where a zenoh run listens and connects, and with which certificates; and the zenoh
//! configuration that follows from it.

use std::path::PathBuf;

/// How long a zenoh link may stay silent before the peer counts as gone (ms). Keep-alives go
/// out four times per lease, so a link taken down, or a host that vanished, is noticed within
/// this time; a process that exits closes its link at once.
pub const LEASE_MS: u64 = 2000;

/// How long a participant keeps trying to reach the orchestrator's endpoint at start (ms): a
/// participant started by hand may come up a little before the orchestrator listens.
const CONNECT_TIMEOUT_MS: u64 = 10_000;

/// The zenoh endpoints of one process of a run (PROTOCOL.md §2).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ZenohSettings {
    /// Endpoints this process listens on, e.g. `tcp/169.254.10.1:7447`: the orchestrator's,
    /// the run's only open port. Empty for a participant.
    pub listen: Vec<String>,
    /// Endpoints this process connects to: a participant's, the orchestrator's endpoints.
    pub connect: Vec<String>,
    /// Mutual TLS: when given, only `quic/` endpoints (QUIC, whose TLS 1.3 carries the
    /// certificates) are accepted or opened, and both ends of every link must show a certificate
    /// signed by `root_ca`.
    pub tls: Option<TlsFiles>,
}

/// The PEM files of mutual TLS.
#[derive(Debug, Clone, PartialEq)]
pub struct TlsFiles {
    /// The certificate authority that signed every certificate of the run.
    pub root_ca: PathBuf,
    /// This process's certificate.
    pub certificate: PathBuf,
    /// This process's private key.
    pub private_key: PathBuf,
}

impl ZenohSettings {
    /// Checks the endpoints: some to listen on or connect to, each `tcp/` (`quic/` with TLS).
    /// The error names the endpoint.
    pub fn check_endpoints(&self) -> Result<(), String> {
        if self.listen.is_empty() && self.connect.is_empty() {
            return Err("no endpoint to listen on or to connect to".into());
        }
        for e in self.listen.iter().chain(&self.connect) {
            if e.starts_with("tls/") {
                return Err(format!(
                    "endpoint '{e}': zenoh's tls/ links are unsound under traffic in both directions (eclipse-zenoh/zenoh#2557: one rustls stream is read and written at once; a run stalls within a few hundred steps); use quic/HOST:PORT, which carries the same mutual TLS"
                ));
            }
            let ok = match &self.tls {
                Some(_) => e.starts_with("quic/"),
                None => e.starts_with("tcp/"),
            };
            if !ok {
                return Err(match &self.tls {
                    Some(_) => format!(
                        "endpoint '{e}' is not a quic/HOST:PORT endpoint, and TLS is configured"
                    ),
                    None => format!(
                        "endpoint '{e}' is not a tcp/HOST:PORT endpoint (quic/ needs the TLS files)"
                    ),
                });
            }
        }
        Ok(())
    }

    /// [`ZenohSettings::check_endpoints`], and that the TLS files exist.
    pub fn check(&self) -> Result<(), String> {
        self.check_endpoints()?;
        if let Some(t) = &self.tls {
            for (what, p) in [
                ("root CA", &t.root_ca),
                ("certificate", &t.certificate),
                ("private key", &t.private_key),
            ] {
                if !p.is_file() {
                    return Err(format!("the TLS {what} {} does not exist", p.display()));
                }
            }
        }
        Ok(())
    }

    /// The zenoh configuration: a router listening on [`ZenohSettings::listen`] if that is
    /// given (the orchestrator), else a client of [`ZenohSettings::connect`]; no scouting, the
    /// run's lease, and TLS as configured. Errors name what is wrong.
    pub(crate) fn config(&self) -> Result<zenoh::Config, String> {
        self.check()?;
        let router = !self.listen.is_empty();
        let json = |v: &[String]| serde_json::Value::from(v.to_vec()).to_string();
        let mut c = zenoh::Config::default();
        let mut set = |key: &str, value: String| {
            c.insert_json5(key, &value)
                .map_err(|e| format!("zenoh configuration {key} = {value}: {e}"))
        };
        set(
            "mode",
            if router { "\"router\"" } else { "\"client\"" }.into(),
        )?;
        set("listen/endpoints", json(&self.listen))?;
        set("connect/endpoints", json(&self.connect))?;
        set("connect/timeout_ms", CONNECT_TIMEOUT_MS.to_string())?;
        set("scouting/multicast/enabled", "false".into())?;
        set("scouting/gossip/enabled", "false".into())?;
        set("transport/link/tx/lease", LEASE_MS.to_string())?;
        set("transport/link/tx/keep_alive", "4".into())?;
        // The run's samples carry their own step and run tag; zenoh's timestamps are not used.
        set("timestamping/enabled", "false".into())?;
        set("adminspace/enabled", "false".into())?;
        if let Some(t) = &self.tls {
            let path = |p: &PathBuf| serde_json::Value::from(p.to_string_lossy()).to_string();
            set("transport/link/protocols", "[\"quic\"]".into())?;
            set("transport/link/tls/root_ca_certificate", path(&t.root_ca))?;
            set("transport/link/tls/enable_mtls", "true".into())?;
            set(
                "transport/link/tls/listen_certificate",
                path(&t.certificate),
            )?;
            set(
                "transport/link/tls/listen_private_key",
                path(&t.private_key),
            )?;
            set(
                "transport/link/tls/connect_certificate",
                path(&t.certificate),
            )?;
            set(
                "transport/link/tls/connect_private_key",
                path(&t.private_key),
            )?;
            // Identity is the run's CA's signature; link-local and ad-hoc addresses rarely
            // appear in a certificate's names.
            set("transport/link/tls/verify_name_on_connect", "false".into())?;
        } else {
            set("transport/link/protocols", "[\"tcp\"]".into())?;
        }
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A participant without an endpoint, or an endpoint of another scheme, is refused before
    /// zenoh is asked, with the endpoint named.
    #[test]
    fn bad_endpoints_are_named() {
        let s = ZenohSettings::default();
        assert!(s.config().unwrap_err().contains("no endpoint"));
        let s = ZenohSettings {
            connect: vec!["udp/169.254.10.1:7447".into()],
            ..Default::default()
        };
        assert!(s.config().unwrap_err().contains("udp/169.254.10.1:7447"));
        let s = ZenohSettings {
            listen: vec!["tcp/169.254.10.1:7447".into()],
            tls: Some(TlsFiles {
                root_ca: "/nonexistent/ca.pem".into(),
                certificate: "/nonexistent/c.pem".into(),
                private_key: "/nonexistent/k.pem".into(),
            }),
            ..Default::default()
        };
        assert!(
            s.config()
                .unwrap_err()
                .contains("not a quic/HOST:PORT endpoint")
        );
        let s = ZenohSettings {
            listen: vec!["tls/169.254.10.1:7447".into()],
            ..Default::default()
        };
        assert!(s.config().unwrap_err().contains("zenoh#2557"));
    }

    /// The orchestrator is a router on its endpoint, a participant a client of it.
    #[test]
    fn orchestrator_routes_and_participants_connect() {
        let o = ZenohSettings {
            listen: vec!["tcp/127.0.0.1:7447".into()],
            ..Default::default()
        };
        let c = o.config().unwrap();
        assert_eq!(c.get_json("mode").unwrap(), "\"router\"");
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        let p = ZenohSettings {
            connect: vec!["tcp/127.0.0.1:7447".into()],
            ..Default::default()
        };
        let c = p.config().unwrap();
        assert_eq!(c.get_json("mode").unwrap(), "\"client\"");
        assert_eq!(c.get_json("listen/endpoints").unwrap(), "[]");
    }
}
