//! The scenario's transport keys (`[simulation] transport`, `[simulation.zenoh]`): which
//! transport carries the run, where the orchestrator listens, and what the participants' command
//! lines get appended so that they connect to it.

use std::path::{Path, PathBuf};

use protocol::{TlsFiles, Transport, ZenohSettings};
use serde::Deserialize;
use toml::Spanned;

/// `[simulation.zenoh]`: the endpoints and certificates of a run across hosts.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ZenohTable {
    /// Where the orchestrator listens: an endpoint or a list of them (`tcp/HOST:PORT`, or
    /// `quic/HOST:PORT` with TLS). The run's only listening port.
    listen: Option<Spanned<toml::Value>>,
    /// What the participants connect to. Default: `listen` (right when HOST is an address the
    /// participants' hosts reach, not 0.0.0.0).
    connect: Option<Spanned<toml::Value>>,
    /// Mutual TLS (all or none of the `tls_*` keys; paths relative to the scenario file): the
    /// certificate authority that signed every certificate of the run.
    tls_root_ca: Option<Spanned<String>>,
    /// The orchestrator's certificate and key.
    tls_certificate: Option<Spanned<String>>,
    tls_private_key: Option<Spanned<String>>,
    /// The participants' certificate and key (given to them on their command line; a
    /// participant started elsewhere may need its own copy at the same path).
    tls_participant_certificate: Option<Spanned<String>>,
    tls_participant_private_key: Option<Spanned<String>>,
    /// Seats ("dem", "fem") whose participant the orchestrator does not start: it is started
    /// by other means (by hand, on another host) and attaches to the waiting run.
    attach: Option<Spanned<Vec<String>>>,
}

/// The run's transport as the orchestrator uses it, and the arguments that tell a participant.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunTransport {
    /// The orchestrator's own settings (listening).
    pub own: Transport,
    /// Appended to each participant's command line (empty for iceoryx2, so that a scenario that
    /// says nothing starts its participants exactly as before).
    pub participant_args: Vec<String>,
    /// Seats (DEM, FEM) whose participant attaches by itself instead of being started.
    pub attach: [bool; 2],
}

/// A key's error: the line it is on (if known) and what is wrong.
pub(crate) type KeyError = (Option<std::ops::Range<usize>>, String);

/// Reads `[simulation] transport` and `[simulation.zenoh]`. `dir` is the scenario's folder.
pub(crate) fn read(
    kind: &Option<Spanned<String>>,
    zenoh: &Option<Spanned<ZenohTable>>,
    dir: &Path,
) -> Result<RunTransport, KeyError> {
    let name = kind
        .as_ref()
        .map(|k| k.get_ref().as_str())
        .unwrap_or("iceoryx2");
    match (name, zenoh) {
        ("iceoryx2", None) => Ok(RunTransport::default()),
        ("iceoryx2", Some(z)) => Err((
            Some(z.span()),
            "[simulation.zenoh] is given but simulation.transport is not \"zenoh\"".into(),
        )),
        ("zenoh", None) => Err((
            kind.as_ref().map(|k| k.span()),
            "simulation.transport = \"zenoh\" needs a [simulation.zenoh] table with `listen`"
                .into(),
        )),
        ("zenoh", Some(z)) => zenoh_transport(z, dir),
        (other, _) => Err((
            kind.as_ref().map(|k| k.span()),
            format!("simulation.transport must be \"iceoryx2\" or \"zenoh\", got \"{other}\""),
        )),
    }
}

/// One endpoint or a list of them.
fn endpoints(v: &Spanned<toml::Value>, key: &str) -> Result<Vec<String>, KeyError> {
    let bad = || {
        (
            Some(v.span()),
            format!("simulation.zenoh.{key} must be an endpoint string or a list of them"),
        )
    };
    let list = match v.get_ref() {
        toml::Value::String(s) => vec![s.clone()],
        toml::Value::Array(a) => a
            .iter()
            .map(|e| e.as_str().map(str::to_string).ok_or_else(bad))
            .collect::<Result<_, _>>()?,
        _ => return Err(bad()),
    };
    if list.is_empty() {
        return Err(bad());
    }
    Ok(list)
}

fn zenoh_transport(z: &Spanned<ZenohTable>, dir: &Path) -> Result<RunTransport, KeyError> {
    let t = z.get_ref();
    let listen = match &t.listen {
        Some(l) => endpoints(l, "listen")?,
        None => {
            return Err((
                Some(z.span()),
                "[simulation.zenoh] needs `listen`, the orchestrator's endpoint (e.g. \"tcp/169.254.10.1:7447\")".into(),
            ));
        }
    };
    let connect = match &t.connect {
        Some(c) => endpoints(c, "connect")?,
        None => listen.clone(),
    };
    let path = |p: &Spanned<String>| -> PathBuf { dir.join(p.get_ref()) };
    let keys = [
        &t.tls_root_ca,
        &t.tls_certificate,
        &t.tls_private_key,
        &t.tls_participant_certificate,
        &t.tls_participant_private_key,
    ];
    let given = keys.iter().filter(|k| k.is_some()).count();
    let (own_tls, participant_tls) = match keys {
        [Some(ca), Some(cert), Some(key), Some(pcert), Some(pkey)] => (
            Some(TlsFiles {
                root_ca: path(ca),
                certificate: path(cert),
                private_key: path(key),
            }),
            Some(TlsFiles {
                root_ca: path(ca),
                certificate: path(pcert),
                private_key: path(pkey),
            }),
        ),
        _ if given == 0 => (None, None),
        _ => {
            return Err((
                Some(z.span()),
                "[simulation.zenoh] TLS needs all of tls_root_ca, tls_certificate, tls_private_key, tls_participant_certificate and tls_participant_private_key".into(),
            ));
        }
    };
    let own = ZenohSettings {
        listen,
        connect: Vec::new(),
        tls: own_tls,
    };
    let participant = ZenohSettings {
        listen: Vec::new(),
        connect,
        tls: participant_tls,
    };
    // Checked now, so that a typo is a scenario error, not a failed start. The participants'
    // files may live on their own hosts: only their endpoints are checked here.
    own.check()
        .and_then(|()| participant.check_endpoints())
        .map_err(|m| (Some(z.span()), format!("[simulation.zenoh]: {m}")))?;
    let mut args = vec!["--transport".to_string(), "zenoh".to_string()];
    for c in &participant.connect {
        args.extend(["--zenoh-connect".to_string(), c.clone()]);
    }
    if let Some(t) = &participant.tls {
        for (flag, p) in [
            ("--zenoh-tls-ca", &t.root_ca),
            ("--zenoh-tls-cert", &t.certificate),
            ("--zenoh-tls-key", &t.private_key),
        ] {
            args.extend([flag.to_string(), p.to_string_lossy().into_owned()]);
        }
    }
    let mut attach = [false; 2];
    if let Some(a) = &t.attach {
        for seat in a.get_ref() {
            match seat.as_str() {
                "dem" => attach[0] = true,
                "fem" => attach[1] = true,
                other => {
                    return Err((
                        Some(a.span()),
                        format!(
                            "simulation.zenoh.attach lists seats, \"dem\" or \"fem\", got \"{other}\""
                        ),
                    ));
                }
            }
        }
    }
    Ok(RunTransport {
        own: Transport::Zenoh(own),
        participant_args: args,
        attach,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    struct T {
        transport: Option<Spanned<String>>,
        zenoh: Option<Spanned<ZenohTable>>,
    }

    fn read_str(s: &str) -> Result<RunTransport, String> {
        let t: T = toml::from_str(s).map_err(|e| e.to_string())?;
        read(&t.transport, &t.zenoh, Path::new("/x")).map_err(|(_, m)| m)
    }

    /// Without the keys the run is iceoryx2 and the participants' command lines get nothing.
    #[test]
    fn silent_scenario_is_iceoryx2_with_no_arguments() {
        assert_eq!(read_str("").unwrap(), RunTransport::default());
    }

    /// zenoh: the orchestrator listens where `listen` says, the participants are told to
    /// connect there (or to `connect`).
    #[test]
    fn zenoh_listen_and_connect() {
        let r = read_str("transport = \"zenoh\"\n[zenoh]\nlisten = \"tcp/169.254.10.1:7447\"\n")
            .unwrap();
        assert_eq!(
            r.participant_args,
            [
                "--transport",
                "zenoh",
                "--zenoh-connect",
                "tcp/169.254.10.1:7447"
            ]
        );
        let r = read_str(
            "transport = \"zenoh\"\n[zenoh]\nlisten = \"tcp/0.0.0.0:7447\"\nconnect = [\"tcp/10.0.0.1:7447\"]\n",
        )
        .unwrap();
        assert_eq!(r.participant_args[3], "tcp/10.0.0.1:7447");
    }

    /// Each inconsistent combination is refused with a message naming the key.
    #[test]
    fn bad_combinations_are_named() {
        for (text, needle) in [
            ("transport = \"zenoh\"\n", "needs a [simulation.zenoh]"),
            ("[zenoh]\nlisten = \"tcp/a:1\"\n", "is not \"zenoh\""),
            ("transport = \"mpi\"\n", "\"mpi\""),
            ("transport = \"zenoh\"\n[zenoh]\n", "needs `listen`"),
            (
                "transport = \"zenoh\"\n[zenoh]\nlisten = 7447\n",
                "simulation.zenoh.listen",
            ),
            (
                "transport = \"zenoh\"\n[zenoh]\nlisten = \"udp/a:1\"\n",
                "udp/a:1",
            ),
            (
                "transport = \"zenoh\"\n[zenoh]\nlisten = \"tcp/a:1\"\nattach = [\"ballast\"]\n",
                "\"ballast\"",
            ),
            (
                "transport = \"zenoh\"\n[zenoh]\nlisten = \"quic/a:1\"\ntls_root_ca = \"ca.pem\"\n",
                "TLS needs all of",
            ),
        ] {
            let e = read_str(text).unwrap_err();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }
}
