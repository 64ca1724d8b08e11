//! `dem-server contact FILE.json` against the closed-form face-face overlap (V = a²d, F = kn·V along +z with
//! kn = E/2 for equal materials) and the triangle variant; round-off tolerance 1e-9 relative on printed values.

use std::process::Command;

fn run(json: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("c.json");
    std::fs::write(&p, json).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dem-server"))
        .arg("contact")
        .arg(&p)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn cube(a: f64, z0: f64) -> String {
    let mut v = Vec::new();
    for i in 0..8 {
        v.push(format!(
            "[{},{},{}]",
            (i & 1) as f64 * a,
            ((i >> 1) & 1) as f64 * a,
            ((i >> 2) & 1) as f64 * a + z0
        ));
    }
    format!("[{}]", v.join(","))
}

#[test]
fn contact_command_face_face_and_triangle() {
    let (a, d, e) = (0.1, 0.002, 1e8);
    let j = format!(
        r#"{{"a": {{"vertices": {}, "young": {e}, "poisson": 0.25, "friction_angle": 0.5}}, "b": {{"vertices": {}, "young": {e}, "poisson": 0.25, "friction_angle": 0.5}}}}"#,
        cube(a, 0.0),
        cube(a, a - d)
    );
    let r = run(&j);
    assert_eq!(r["contact"], true);
    let v = r["volume"].as_f64().unwrap();
    assert!((v - a * a * d).abs() < 1e-9 * a * a * d);
    let n: Vec<f64> = r["normal"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(n, vec![0.0, 0.0, 1.0]);
    let fz = r["normal_force"][2].as_f64().unwrap();
    assert!((fz - 0.5 * e * a * a * d).abs() < 1e-9 * fz);
    // Triangle under the cube (outward normal +z), cube 2 mm into it.
    let j = format!(
        r#"{{"a": {{"vertices": {}, "young": {e}}}, "b": {{"triangle": [[-1,-1,0],[2,-1,0],[-1,2,0]], "young": {e}}}}}"#,
        cube(a, -d)
    );
    let r = run(&j);
    let v = r["volume"].as_f64().unwrap();
    assert!((v - a * a * d).abs() < 1e-9 * a * a * d);
    assert_eq!(
        r["normal"][2].as_f64().unwrap(),
        -1.0,
        "from the stone into the FEM body"
    );
    // Separated pair.
    let j = format!(
        r#"{{"a": {{"vertices": {}, "young": {e}}}, "b": {{"vertices": {}, "young": {e}}}}}"#,
        cube(a, 0.0),
        cube(a, 2.0 * a)
    );
    assert_eq!(run(&j)["contact"], false);
}

/// `dem-server simulate` refuses a `[run] dt` above the scene's critical step, by the rule and with the
/// message the orchestrator uses (`cosim_timestep::choose_dt`), naming the table; nothing is simulated.
#[test]
fn simulate_refuses_a_dt_above_the_critical_step() {
    let dir = tempfile::tempdir().unwrap();
    let example =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/deposition.toml");
    let text = std::fs::read_to_string(&example).unwrap();
    let text = text
        .replace("count = 150", "count = 5")
        .replace("[run]\n", "[run]\ndt = 1e-3\n");
    assert!(text.contains("dt = 1e-3"));
    let cfg = dir.path().join("sim.toml");
    std::fs::write(&cfg, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dem-server"))
        .arg("simulate")
        .arg(&cfg)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "accepted: {err}");
    assert!(
        err.contains("[run] dt = 1e-3 s exceeds the critical time step"),
        "{err}"
    );
}
