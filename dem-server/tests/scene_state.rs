//! Whole-scene properties: determinism across thread counts, bit-identical checkpoint/restart (shear histories
//! included), stones file round trip, output writing, configuration errors.

use std::path::Path;

use dem::Scene;
use dem::config::read_scenario;

const SCENARIO: &str = r#"
[simulation]
name = "orchestrator's table, ignored"

[dem]
command = ["dem-server"]
solver = "dem"
damping = 0.3

[[dem.materials]]
name = "ballast"
kn = 1e10
ks_ratio = 1e-4
friction_angle = 0.6
density = 2700.0

[dem.container]
lo = [0.0, 0.0, 0.0]
hi = [0.3, 0.3, 0.5]

[dem.ballast]
count = 40
seed = 3
"#;

fn scene_from(text: &str, dir: &Path) -> Scene {
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    let f = read_scenario(&p).unwrap();
    f.dem.unwrap().build(dir).unwrap()
}

fn run(s: &mut Scene, steps: usize) {
    let dt = s.critical_dt();
    for _ in 0..steps {
        s.step(dt);
    }
}

fn fingerprint(s: &Scene) -> Vec<u64> {
    s.bodies
        .iter()
        .flat_map(|b| {
            b.pos
                .iter()
                .chain(b.vel.iter())
                .chain(b.ori.coords.iter())
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The same deposition with 1 and 2 threads is bit-identical (pairs are evaluated independently and summed in a
/// fixed order), and contacts do form within the run.
#[test]
fn deterministic_for_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let base = scene_from(SCENARIO, dir.path());
    let mut prints = Vec::new();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut s = base.clone();
        let mut seen = 0;
        pool.install(|| {
            while s.time < 0.3 {
                run(&mut s, 100);
                let stone_stone = s
                    .pairs
                    .iter()
                    .filter(|p| {
                        p.result.is_some() && matches!(p.other, dem::interaction::Other::Body(_))
                    })
                    .count();
                seen = seen.max(stone_stone);
            }
        });
        assert!(seen > 0, "stones should have landed on each other");
        prints.push(fingerprint(&s));
    }
    assert_eq!(prints[0], prints[1]);
}

/// Checkpoint once stones rest on each other (shear histories non-zero), restore into a fresh scene, continue: bit-identical to the uninterrupted run.
#[test]
fn checkpoint_restart_is_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = scene_from(SCENARIO, dir.path());
    // Deposit until some contact carries a shear history (stones landed on each other), at most 0.3 s.
    while a.time < 0.3
        && !a
            .pairs
            .iter()
            .any(|p| p.shear.fs.norm() > 0.0 && matches!(p.other, dem::interaction::Other::Body(_)))
    {
        run(&mut a, 1000);
    }
    let blob = a.save_state();
    assert!(
        a.pairs.iter().any(|p| p.shear.fs.norm() > 0.0),
        "shear histories exist at the checkpoint"
    );
    let mut b = scene_from(SCENARIO, dir.path());
    b.restore_state(&blob).unwrap();
    run(&mut a, 2000);
    run(&mut b, 2000);
    assert_eq!(fingerprint(&a), fingerprint(&b));
    assert!(
        b.restore_state(&blob[..blob.len() / 2]).is_err(),
        "truncated blob is rejected"
    );
}

/// Stones file round trip keeps positions and velocities; outputs are written.
#[test]
fn stones_file_and_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = scene_from(SCENARIO, dir.path());
    run(&mut a, 200);
    let path = dir.path().join("stones.json");
    dem::stones_file::save(&a, &path).unwrap();
    let text = SCENARIO.replace("[dem.ballast]\ncount = 40\nseed = 3\n", "") + "\n";
    let text = text.replace(
        "damping = 0.3",
        "damping = 0.3\nstones_file = \"stones.json\"",
    );
    let b = scene_from(&text, dir.path());
    assert_eq!(b.bodies.len(), a.bodies.len());
    for (x, y) in a.bodies.iter().zip(&b.bodies) {
        // Re-hulling the saved vertices recomputes the principal frame: equal to round-off.
        assert!((x.pos - y.pos).norm() < 1e-12 && (x.vel - y.vel).norm() < 1e-12);
        assert!((x.mass - y.mass).abs() < 1e-12 * x.mass);
    }
    let mut w = dem::output::OutputWriter::new(&dir.path().join("out")).unwrap();
    w.write(&a).unwrap();
    w.write(&a).unwrap();
    for f in [
        "stones.pvd",
        "contacts.pvd",
        "monitors.csv",
        "stones_000001.vtu",
        "contacts_000001.vtu",
    ] {
        assert!(dir.path().join("out").join(f).exists(), "{f} missing");
    }
}

/// Bad input: the error names the file, the key and the line.
#[test]
fn configuration_errors_name_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(
        &p,
        SCENARIO.replace("damping = 0.3", "damping = 0.3\ndampnig = 1"),
    )
    .unwrap();
    let e = read_scenario(&p).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml") && e.contains("dampnig") && e.contains("line"),
        "{e}"
    );
    std::fs::write(
        &p,
        SCENARIO.replace("seed = 3", "seed = 3\nmaterial = \"granit\""),
    )
    .unwrap();
    let e = read_scenario(&p)
        .unwrap()
        .dem
        .unwrap()
        .build(dir.path())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("ballast.material") && e.contains("granit"),
        "{e}"
    );
}
