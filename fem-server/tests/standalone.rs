//! Standalone runs (`fem-server solve`): outputs, resume, configuration errors.

use std::path::Path;

use fem::Scenario;
use fem::standalone::run;

const SCENARIO: &str = r#"
[simulation]
name = "orchestrator keys are ignored here"

[dem]
anything = 1

[fem]
mesh = { kind = "box", min = [0.0, 0.0, 0.0], max = [0.4, 0.1, 0.1], size = 0.05 }
material = { young = 37.0e9, poisson = 0.2, density = 2500.0 }
damping = 100.0
[[fem.fixed]]
set = "xmin"
[[fem.nodal_loads]]
set = "xmax"
force = [0.0, 0.0, -1.0e3]
total = true
function = { type = "ramp", t_end = 1.0e-4 }
[fem.output]
displacement = ["xmax"]
reaction = ["xmin"]

[run]
steps = 40
output_interval = 10
history_interval = 5
checkpoint_interval = 20
threads = 2
"#;

fn write_scenario(dir: &Path, text: &str) -> std::path::PathBuf {
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).expect("write");
    p
}

/// Checks: a run writes a PVD listing one VTU per output step (0, 10, .., 40), a CSV history
/// with a header and one row per history step, and checkpoints; a run resumed from the step-20
/// checkpoint ends with a final checkpoint byte-identical to the uninterrupted run's.
#[test]
fn solve_writes_outputs_and_resumes_identically() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_scenario(dir.path(), SCENARIO);
    let sc = Scenario::load(&path).expect("scenario");
    let out = dir.path().join("out");
    let s = run(&sc, &out, None, &mut |_, _| {}).expect("run");
    assert_eq!(s.steps, 40);
    let pvd = std::fs::read_to_string(out.join("fem.pvd")).expect("pvd");
    assert_eq!(pvd.matches("<DataSet").count(), 5);
    for n in [0, 10, 20, 30, 40] {
        assert!(out.join(format!("fem_{n:08}.vtu")).exists());
    }
    let csv = std::fs::read_to_string(out.join("fem_history.csv")).expect("csv");
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("time,step,xmax_ux,xmax_uy,xmax_uz,xmin_rx"));
    assert_eq!(lines.len(), 1 + 1 + 8);
    let final_a = std::fs::read(out.join("checkpoint_00000040.bin")).expect("checkpoint");

    let out2 = dir.path().join("out2");
    std::fs::create_dir_all(&out2).expect("dir");
    run(
        &sc,
        &out2,
        Some(&out.join("checkpoint_00000020.bin")),
        &mut |_, _| {},
    )
    .expect("resume");
    let final_b = std::fs::read(out2.join("checkpoint_00000040.bin")).expect("checkpoint");
    assert!(final_a == final_b, "resumed run differs");

    // Resuming into the same folder: history rows after the checkpoint are replaced, not doubled,
    // and the PVD lists each output once.
    run(
        &sc,
        &out,
        Some(&out.join("checkpoint_00000020.bin")),
        &mut |_, _| {},
    )
    .expect("resume in place");
    let csv2 = std::fs::read_to_string(out.join("fem_history.csv")).expect("csv");
    assert_eq!(csv2, csv, "history after an in-place resume differs");
    let pvd2 = std::fs::read_to_string(out.join("fem.pvd")).expect("pvd");
    assert_eq!(pvd2.matches("<DataSet").count(), 5);
}

/// Checks: bad input gives errors that name the file, the line and the key or set.
#[test]
fn configuration_errors_are_precise() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cases = [
        (
            SCENARIO.replace("damping = 100.0", "dampnig = 100.0"),
            vec!["scenario.toml", "line 11", "dampnig"],
        ),
        (
            SCENARIO.replace("set = \"xmin\"", "set = \"nowhere\""),
            vec!["fem.fixed[0].set", "nowhere", "xmax"],
        ),
        (
            SCENARIO.replace("poisson = 0.2", "poisson = 0.7"),
            vec!["fem.material.poisson"],
        ),
        (
            SCENARIO.replace("kind = \"box\"", "kind = \"sphere\""),
            vec!["scenario.toml", "sphere"],
        ),
        (
            SCENARIO.replace("steps = 40", "steps = 40\ndt = 1.0"),
            vec!["run.dt", "critical"],
        ),
        (
            SCENARIO.replace("steps = 40", "steps = 40\ndt_safety = 1.5"),
            vec!["run.dt_safety", "(0, 1]"],
        ),
        (
            SCENARIO.replace(
                "type = \"ramp\", t_end = 1.0e-4",
                "type = \"table\", times = [1.0, 0.5], values = [0.0, 1.0]",
            ),
            vec!["fem.nodal_loads[0].function", "increase"],
        ),
    ];
    for (text, needles) in cases {
        let path = write_scenario(dir.path(), &text);
        let err = Scenario::load(&path)
            .and_then(|sc| run(&sc, &dir.path().join("o"), None, &mut |_, _| {}))
            .expect_err("must fail")
            .to_string();
        for n in needles {
            assert!(err.contains(n), "'{n}' not in: {err}");
        }
    }
}
