//! The `fem-server` binary on the shipped example scenario and on a small run.

use std::process::Command;

const EXE: &str = env!("CARGO_BIN_EXE_fem-server");

/// Checks: `fem-server info` builds the shipped sleeper scenario and reports a mass in the
/// issue's 280–300 kg band; `fem-server solve` runs a small scenario, prints its JSON summary
/// and writes the outputs; a bad file gives a non-zero exit and a message naming the file.
#[test]
fn info_and_solve() {
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/sleeper_standalone.toml"
    );
    let out = Command::new(EXE)
        .args(["info", scenario])
        .output()
        .expect("run info");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let mass = info["mass_kg"].as_f64().expect("mass");
    assert!((280.0..=300.0).contains(&mass), "mass {mass}");

    let dir = tempfile::tempdir().expect("tempdir");
    let small = dir.path().join("small.toml");
    std::fs::write(
        &small,
        r#"
[fem]
mesh = { kind = "box", min = [0.0, 0.0, 0.0], max = [0.2, 0.1, 0.1], size = 0.05 }
material = { young = 37.0e9, poisson = 0.2, density = 2500.0 }
[[fem.fixed]]
set = "xmin"
[run]
steps = 10
"#,
    )
    .expect("write");
    let outdir = dir.path().join("out");
    let out = Command::new(EXE)
        .args([
            "solve",
            small.to_str().expect("utf8"),
            "--out",
            outdir.to_str().expect("utf8"),
            "--quiet",
        ])
        .output()
        .expect("run solve");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(summary["steps"], 10);
    assert!(outdir.join("fem.pvd").exists() && outdir.join("fem_history.csv").exists());

    std::fs::write(&small, "[fem]\nmesh = 3\n").expect("write");
    let out = Command::new(EXE)
        .args(["info", small.to_str().expect("utf8")])
        .output()
        .expect("run");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("small.toml"));
}
