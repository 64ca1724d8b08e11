//! Who gets into a zenoh run (issue: "No one else gets in"): mutual TLS with certificates made
//! here (a peer without a certificate of the run's authority cannot join, and a run whose
//! processes all hold one runs as on plain TCP), a sample under the run's key expressions with
//! another run's tag (refused and named by its receiver), and a participant of another run on the
//! run's endpoint (named by the orchestrator; it cannot take part).
//!
//! All on loopback (127.0.0.1), each test on a port of its own; nothing leaves the host.

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::*;
use protocol::participant::Participant;
use protocol::{Role, RunId, TlsFiles, Transport, ZenohSettings};
use rcgen::{
    BasicConstraints, CertificateParams, CertifiedIssuer, DnType, ExtendedKeyUsagePurpose, IsCa,
    KeyPair, KeyUsagePurpose,
};

/// A certificate authority and one certificate it signed for 127.0.0.1, written as PEM files
/// `<name>-ca.pem`, `<name>-cert.pem`, `<name>-key.pem` in `dir`.
fn make_certificates(dir: &Path, name: &str) -> TlsFiles {
    let mut ca = CertificateParams::new(Vec::<String>::new()).unwrap();
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca.distinguished_name
        .push(DnType::CommonName, format!("{name} test authority"));
    ca.key_usages = vec![
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::DigitalSignature,
    ];
    let ca = CertifiedIssuer::self_signed(ca, KeyPair::generate().unwrap()).unwrap();
    let mut leaf = CertificateParams::new(vec!["127.0.0.1".to_string()]).unwrap();
    leaf.distinguished_name
        .push(DnType::CommonName, format!("{name} run process"));
    leaf.extended_key_usages = vec![
        ExtendedKeyUsagePurpose::ServerAuth,
        ExtendedKeyUsagePurpose::ClientAuth,
    ];
    let key = KeyPair::generate().unwrap();
    let cert = leaf.signed_by(&key, &ca).unwrap();
    let files = TlsFiles {
        root_ca: dir.join(format!("{name}-ca.pem")),
        certificate: dir.join(format!("{name}-cert.pem")),
        private_key: dir.join(format!("{name}-key.pem")),
    };
    std::fs::write(&files.root_ca, ca.pem()).unwrap();
    std::fs::write(&files.certificate, cert.pem()).unwrap();
    std::fs::write(&files.private_key, key.serialize_pem()).unwrap();
    files
}

/// The shipped drop-on-block scenario over zenoh on `listen`, with `extra` at the end of
/// `[simulation.zenoh]` and `sim` in `[simulation]`.
fn drop_on_block_zenoh(sim: &str, listen: &str, extra: &str) -> String {
    let text = shipped_scenario("drop-on-block.toml")
        .replacen(
            "[simulation]\n",
            &format!("[simulation]\ntransport = \"zenoh\"\n{sim}\n"),
            1,
        )
        .replacen("duration = 0.15 ", "#", 1);
    format!("{text}\n[simulation.zenoh]\nlisten = \"{listen}\"\n{extra}\n")
}

fn stone() -> (&'static str, String) {
    (
        "drop-on-block-stone.json",
        shipped_scenario("drop-on-block-stone.json"),
    )
}

/// Mutual TLS (over QUIC, see PROTOCOL.md §2): a run whose processes hold certificates of the
/// run's authority completes, while processes that try to join it meanwhile are turned away at
/// the link: one with a certificate of another authority that trusts the run's authority, one of
/// another authority altogether, and one on plain TCP (the run opens no TCP port). The run is
/// not disturbed by them.
#[test]
fn tls_run_admits_only_certificates_of_the_runs_authority() {
    let dir = tempfile::tempdir().unwrap();
    let run = make_certificates(dir.path(), "run");
    let rogue = make_certificates(dir.path(), "rogue");
    let endpoint = "quic/127.0.0.1:7431";
    let p = |f: &Path| f.to_string_lossy().into_owned();
    let keys = format!(
        "tls_root_ca = \"{}\"\ntls_certificate = \"{}\"\ntls_private_key = \"{}\"\ntls_participant_certificate = \"{}\"\ntls_participant_private_key = \"{}\"\n",
        p(&run.root_ca),
        p(&run.certificate),
        p(&run.private_key),
        p(&run.certificate),
        p(&run.private_key)
    );
    let text = drop_on_block_zenoh("steps = 30000\ndt = 7e-6\n", endpoint, &keys);
    let running = start_with_files("tls", &text, &[stone()]);
    running.wait_for_lines("monitors.csv", 500, Duration::from_secs(120));

    let id = RunId::new(&running.run_id).unwrap();
    let attempts = [
        (
            "a certificate of another authority",
            ZenohSettings {
                connect: vec![endpoint.into()],
                tls: Some(TlsFiles {
                    root_ca: run.root_ca.clone(),
                    ..rogue.clone()
                }),
                ..Default::default()
            },
        ),
        (
            "another authority altogether",
            ZenohSettings {
                connect: vec![endpoint.into()],
                tls: Some(rogue.clone()),
                ..Default::default()
            },
        ),
        (
            "plain TCP to the QUIC port",
            ZenohSettings {
                connect: vec!["tcp/127.0.0.1:7431".into()],
                ..Default::default()
            },
        ),
    ];
    for (what, settings) in attempts {
        let t = Instant::now();
        let joined = Participant::connect_on(&id, Role::Dem, &Transport::Zenoh(settings));
        let e = match joined {
            Ok(_) => panic!("{what}: joined the TLS run"),
            Err(e) => e.to_string(),
        };
        println!("{what}: refused after {:?}: {e}", t.elapsed());
        assert!(e.contains("zenoh: opening the session"), "{what}: {e}");
    }

    let r = running.wait(Duration::from_secs(300));
    r.assert_code(0);
    assert_eq!(r.summary_steps(), 30_000);
    r.assert_clean();
}

/// A process that publishes under the run's key expressions with another run's tag (here: this
/// test, on the run's endpoint, forging forces for the FEM) is refused by the receiver's check
/// on receipt, which names the topic, the role it claims to be and both tags; the run stops as
/// it does for such a sample on shared memory (exit 6, the FEM's protocol failure).
#[test]
fn sample_with_another_runs_tag_is_refused_and_named() {
    use zenoh::Wait;
    let endpoint = "tcp/127.0.0.1:7432";
    let text = drop_on_block_zenoh("steps = 200000\ndt = 7e-6\n", endpoint, "");
    let running = start_with_files("tag", &text, &[stone()]);
    running.wait_for_lines("monitors.csv", 500, Duration::from_secs(120));

    let mut config = zenoh::Config::default();
    for (k, v) in [
        ("mode", "\"client\"".to_string()),
        ("connect/endpoints", format!("[\"{endpoint}\"]")),
        ("scouting/multicast/enabled", "false".into()),
    ] {
        config.insert_json5(k, &v).unwrap();
    }
    let session = zenoh::open(config).wait().expect("the intruder connects");
    let key = format!("cosim/{}/forces", running.run_id);
    let publisher = session.declare_publisher(key).wait().unwrap();
    let forged = protocol::names::run_tag("another-run");
    // The header of PROTOCOL.md §3 (run tag, step, time, count), then one force per
    // interface node of the block (25, the FEM's top face); the step is whatever the FEM is at.
    for _ in 0..20 {
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&forged.to_le_bytes());
        bytes.extend_from_slice(&0u64.to_le_bytes());
        bytes.extend_from_slice(&0f64.to_le_bytes());
        bytes.extend_from_slice(&25u64.to_le_bytes());
        bytes.extend(std::iter::repeat_n(0u8, 25 * 24));
        publisher.put(bytes).wait().unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    let r = running.wait(Duration::from_secs(60));
    drop(publisher);
    let _ = session.close().wait();
    r.assert_code(6);
    r.assert_message(&[
        "fem participant failed at step",
        &format!(
            "forces sample from dem belongs to another run (run tag {forged:#x}, expected {:#x})",
            protocol::names::run_tag(&r.run_id)
        ),
    ]);
    r.assert_clean();
}

/// A participant of another run started against this run's endpoint: the orchestrator names it
/// in its log, the stranger finds no orchestrator of its own run and gives up (exit non-zero,
/// saying so), and this run completes with the same monitors as without the stranger.
#[test]
fn participant_of_another_run_is_named_and_cannot_take_part() {
    let endpoint = "tcp/127.0.0.1:7433";
    let text = drop_on_block_zenoh("steps = 20000\ndt = 7e-6\n", endpoint, "");
    let reference = start_with_files("stranger-ref", &text.replace("7433", "7434"), &[stone()])
        .wait(Duration::from_secs(300));
    reference.assert_code(0);

    let running = start_with_files("stranger", &text, &[stone()]);
    running.wait_for_lines("monitors.csv", 500, Duration::from_secs(120));
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("s.toml");
    std::fs::write(&sc, &text).unwrap();
    let o = std::process::Command::new(bin("dem-server"))
        .args(["--run", "another-run", "--role", "dem", "--config"])
        .arg(&sc)
        .arg("--out")
        .arg(dir.path())
        .args(["--transport", "zenoh", "--zenoh-connect", endpoint])
        .output()
        .unwrap();
    let stranger = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "the stranger took part: {stranger}");
    assert!(
        stranger.contains("the orchestrator is gone (no control publisher)"),
        "{stranger}"
    );
    let r = running.wait(Duration::from_secs(300));
    r.assert_code(0);
    assert!(
        r.read("logs/orchestrator.log")
            .contains("cosim/another-run/dem/status/publisher"),
        "the orchestrator did not name the stranger:\n{}",
        r.read("logs/orchestrator.log")
    );
    assert!(r.read("monitors.csv") == reference.read("monitors.csv"));
    r.assert_clean();
}
