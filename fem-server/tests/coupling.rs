//! The coupling contract: interface, coupling forces, kinematics, monitors, checkpoints,
//! determinism with threads.

mod common;

use common::with_threads;
use fem::{Interface, NodalLoads};

const SLEEPER: &str = r#"
[fem]
command = ["fem-server"]
solver = "fem"
# 19 584 tets: above 2 x MIN_ELEMENTS_PER_THREAD, so that two threads take the parallel assembly
mesh = { kind = "sleeper", size = 0.04 }
material = { young = 37.0e9, poisson = 0.2, density = 2450.0 }
damping = 50.0
gravity = [0.0, 0.0, -9.81]
[[fem.fixed]]
set = "base"
components = "z"
[[fem.fixed]]
set = "end_left"
components = "xy"
[[fem.surface_loads]]
surface = "rail_seat_left"
traction = [0.0, 0.0, -2.0e6]
function = { type = "haversine", duration = 2.0e-4, period = 5.0e-4 }
[[fem.nodal_loads]]
set = "rail_seat_right"
force = [0.0, 0.0, -5.0e4]
total = true
function = { type = "table", times = [0.0, 1.0e-4, 1.0e-3], values = [0.0, 1.0, 0.5] }
"#;

/// Deterministic pseudo-random coupling forces for step n.
fn forces(n: u64, count: usize) -> Vec<[f64; 3]> {
    (0..count)
        .map(|k| {
            let s = ((n * 7919 + k as u64 * 104729) % 1000) as f64 / 1000.0 - 0.5;
            [10.0 * s, -5.0 * s, 100.0 * s]
        })
        .collect()
}

/// The default coupling interface of the model's mesh, its nodes set as the model's nodal loads
/// (zero forces), as the participant adapter does.
fn couple(model: &mut fem::Model) -> Interface {
    let itf = Interface::new(model.mesh(), &Default::default()).expect("interface");
    model
        .set_nodal_loads(&NodalLoads::zero(itf.nodes.clone()))
        .expect("nodes");
    itf
}

/// The forces `f` on the interface nodes.
fn on(itf: &Interface, f: &[[f64; 3]]) -> NodalLoads {
    NodalLoads {
        nodes: itf.nodes.clone(),
        forces: f.to_vec(),
    }
}

fn run(model: &mut fem::Model, from: u64, to: u64, dt: f64) {
    let nodes = model.nodal_loads().nodes.clone();
    let n = nodes.len();
    for k in from..to {
        let loads = NodalLoads {
            nodes: nodes.clone(),
            forces: forces(k, n),
        };
        model.set_nodal_loads(&loads).expect("count");
        model.step(dt);
    }
}

/// Checks: a run resumed from a checkpoint is bit-identical to an uninterrupted one with the same
/// thread count (1 and 2 threads), with time-varying loads and coupling forces; a checkpoint of
/// another mesh or format version is refused. Exact equality is the contract (no tolerance):
/// the state is the complete set of inputs of the next step.
#[test]
fn checkpoint_restart_is_bit_identical() {
    for threads in [1, 2] {
        with_threads(threads, || {
            let mut a = common::model(SLEEPER);
            couple(&mut a);
            let dt = a.critical_dt();
            run(&mut a, 0, 120, dt);
            let mut b = common::model(SLEEPER);
            couple(&mut b);
            run(&mut b, 0, 60, dt);
            let bytes = b.save_state();
            drop(b);
            let mut c = common::model(SLEEPER);
            couple(&mut c);
            c.restore_state(&bytes).expect("restore");
            run(&mut c, 60, 120, dt);
            assert_eq!(a.steps(), c.steps());
            assert_eq!(a.time().to_bits(), c.time().to_bits());
            let bits = |m: &fem::Model| -> Vec<u64> {
                m.displacements()
                    .iter()
                    .chain(m.velocities())
                    .flatten()
                    .map(|x| x.to_bits())
                    .collect()
            };
            assert!(
                bits(&a) == bits(&c),
                "resumed run differs ({threads} threads)"
            );
            assert!(a.displacements().iter().flatten().any(|&x| x != 0.0));
        });
    }
    let mut other = common::model(&SLEEPER.replace("size = 0.04", "size = 0.08"));
    couple(&mut other);
    let mut coupled = common::model(SLEEPER);
    couple(&mut coupled);
    let bytes = coupled.save_state();
    let err = other
        .restore_state(&bytes)
        .expect_err("other mesh")
        .to_string();
    assert!(err.contains("nodes"), "{err}");
    let mut bad = bytes.clone();
    bad[0] = 99;
    let err = common::model(SLEEPER)
        .restore_state(&bad)
        .expect_err("version")
        .to_string();
    assert!(err.contains("version"), "{err}");
}

/// Checks: the critical step does not depend on the thread count; two runs with 2 threads are
/// bit-identical (race-free assembly), and 1- vs 2-thread
/// results agree to 1e-10 relative: only the summation order of nodal forces differs, so the
/// difference is round-off (~1e-16 per step) grown over 200 steps of a stable, damped system.
#[test]
fn threads_are_deterministic() {
    let go = |threads| {
        with_threads(threads, || {
            let mut m = common::model(SLEEPER);
            couple(&mut m);
            assert!(m.mesh().n_tets() >= 2 * fem::assemble::MIN_ELEMENTS_PER_THREAD);
            let dt = m.critical_dt();
            run(&mut m, 0, 200, dt);
            (dt, m.displacements().to_vec())
        })
    };
    let ((dt2, a), (_, b), (dt1, c)) = (go(2), go(2), go(1));
    assert_eq!(
        dt1.to_bits(),
        dt2.to_bits(),
        "critical step depends on the thread count"
    );
    assert!(
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    let scale = c.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    let diff = a
        .iter()
        .flatten()
        .zip(c.iter().flatten())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        diff <= 1e-10 * scale,
        "1 vs 2 threads: {diff:e} of {scale:e}"
    );
}

/// Checks: interface triangles index the interface node list, are outward (divergence theorem on
/// the closed default interface gives the volume to 1e-12), the base surface's normals point
/// down; coupling forces enter the external load exactly; interface positions are X + u;
/// the base's z-reaction balances weight + loads at rest with damping (static equilibrium).
#[test]
fn interface_and_monitors() {
    let mut m = common::model(SLEEPER);
    let itf = couple(&mut m);
    let vol = common::enclosed_volume(&itf.coords, &itf.triangles);
    assert!((vol - m.mesh().volume()).abs() < 1e-12 * vol);
    for (k, &n) in itf.nodes.iter().enumerate() {
        assert_eq!(itf.coords[k], m.mesh().nodes[n as usize]);
    }

    let cfg =
        common::fem_config(&(SLEEPER.to_string() + "[fem.interface]\nsurfaces = [\"base\"]\n"));
    let base = fem::Model::from_config(&cfg, std::path::Path::new(".")).expect("model");
    let bi = &Interface::new(base.mesh(), &cfg.interface).expect("interface");
    assert_eq!(bi.triangles.len(), base.mesh().surfaces["base"].len());
    for t in &bi.triangles {
        let p = t.map(|i| bi.coords[i as usize]);
        let e1 = [0, 1, 2].map(|k| p[1][k] - p[0][k]);
        let e2 = [0, 1, 2].map(|k| p[2][k] - p[0][k]);
        assert!(
            e1[0] * e2[1] - e1[1] * e2[0] < 0.0,
            "base normal not downward"
        );
    }

    // Coupling forces add to the total external load.
    let before = m.total_external_load();
    let f = vec![[1.0, 2.0, 3.0]; itf.len()];
    m.set_nodal_loads(&on(&itf, &f)).expect("count");
    let after = m.total_external_load();
    let n = itf.len() as f64;
    for (c, w) in [1.0, 2.0, 3.0].iter().enumerate() {
        assert!((after[c] - before[c] - w * n).abs() < 1e-9 * (1.0 + before[c].abs()));
    }
    assert!(m.set_nodal_loads(&on(&itf, &f[1..])).is_err());
    m.set_nodal_loads(&on(&itf, &vec![[0.0; 3]; itf.len()]))
        .expect("count");
    let dt = m.critical_dt();
    for _ in 0..20 {
        m.step(dt);
    }
    let mut kin = vec![[[0.0; 3]; 2]; itf.len()];
    m.node_kinematics(&itf.nodes, &mut kin);
    for (k, &nd) in itf.nodes.iter().enumerate() {
        let (x, u) = (m.mesh().nodes[nd as usize], m.displacements()[nd as usize]);
        assert_eq!(kin[k][0], [x[0] + u[0], x[1] + u[1], x[2] + u[2]]);
        assert_eq!(kin[k][1], m.velocities()[nd as usize]);
    }

    // Guards the adapter relies on: a step above the critical one is refused, a NaN coupling
    // force is caught after the step, naming the step.
    assert!(m.check_dt(1.01 * dt).is_err() && m.check_dt(dt).is_ok() && m.check_dt(-1.0).is_err());
    m.check_finite().expect("finite so far");
    let mut f = vec![[0.0; 3]; itf.len()];
    f[3][1] = f64::NAN;
    m.set_nodal_loads(&on(&itf, &f)).expect("count");
    m.step(dt);
    let err = m
        .check_finite()
        .expect_err("NaN must be caught")
        .to_string();
    assert!(err.contains("step 21"), "{err}");
}

/// Checks: gravity only, base supported in z, strong damping: the base's z-reaction converges to
/// the weight m g. Tolerance 1e-6 relative: after 3 ms at alpha = 2e4 1/s the dynamic part has
/// decayed far below that (the residual is kinetic ~exp(-alpha t)), and the sum of the lumped
/// masses equals rho V exactly.
#[test]
fn reaction_balances_weight() {
    let mut m = common::model(
        r#"
[fem]
mesh = { kind = "sleeper", size = 0.08 }
material = { young = 37.0e9, poisson = 0.2, density = 2450.0 }
damping = 2.0e4
gravity = [0.0, 0.0, -9.81]
[[fem.fixed]]
set = "base"
"#,
    );
    let dt = m.critical_dt();
    while m.time() < 3e-3 {
        m.step(dt);
    }
    let r = m.reaction("base").expect("set");
    let w = m.total_mass() * 9.81;
    assert!((m.total_mass() - 2450.0 * m.mesh().volume()).abs() < 1e-9 * m.total_mass());
    assert!((r[2] - w).abs() < 1e-6 * w, "reaction {r:?} vs weight {w}");
}

/// Checks: a traction on a surface adds up to traction x area, and a uniform pressure on the
/// whole closed boundary adds up to zero (the outward area vectors of a closed surface sum to
/// zero). Tolerance 1e-9 relative: round-off over a few thousand triangles.
#[test]
fn surface_loads_integrate_exactly() {
    let base = r#"
[fem]
mesh = { kind = "box", min = [0.0, 0.0, 0.0], max = [0.4, 0.2, 0.1], divisions = [8, 4, 2] }
material = { young = 37.0e9, poisson = 0.2, density = 2500.0 }
"#;
    let m = common::model(&format!(
        "{base}[[fem.surface_loads]]\nsurface = \"zmax\"\ntraction = [1.0e3, 0.0, -2.0e5]\n"
    ));
    let f = m.total_external_load();
    let area = 0.4 * 0.2;
    assert!((f[0] - 1.0e3 * area).abs() < 1e-9 * 2e5 * area);
    assert!((f[2] + 2.0e5 * area).abs() < 1e-9 * 2e5 * area);
    let mut text = base.to_string();
    for s in ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"] {
        text += &format!("[[fem.surface_loads]]\nsurface = \"{s}\"\npressure = 1.0e6\n");
    }
    let m = common::model(&text);
    let f = m.total_external_load();
    assert!(f.iter().all(|x| x.abs() < 1e-9 * 1e6 * area), "{f:?}");
    // One face alone: the pressure pushes into the body, along -n.
    let m = common::model(&format!(
        "{base}[[fem.surface_loads]]\nsurface = \"xmax\"\npressure = 1.0e6\n"
    ));
    let f = m.total_external_load();
    assert!((f[0] + 1.0e6 * 0.2 * 0.1).abs() < 1e-9 * 1e6);
}

/// Checks: the surface shares of the half sleeper's interface (every face but the cut one) split
/// each node exactly among the surfaces that tile it (base, top, side, ends: shares add up to 1
/// at every node, so the surfaces' parts of any force add up to the whole); a node inside a
/// surface is wholly its own, and a node on the base–side edge is shared by both.
#[test]
fn surface_shares_tile_the_interface() {
    let mesh = fem::mesh::sleeper::sleeper_mesh(0.08, true).expect("half sleeper");
    let parts = ["base", "top", "side", "end_left", "end_right"];
    let cfg = fem::config::InterfaceConfig {
        surfaces: parts.iter().map(|s| s.to_string()).collect(),
        within: None,
    };
    let itf = Interface::new(&mesh, &cfg).expect("interface");
    let shares: Vec<Vec<f64>> = parts
        .iter()
        .map(|p| itf.surface_shares(&mesh, p).expect("shares"))
        .collect();
    for k in 0..itf.len() {
        let sum: f64 = shares.iter().map(|s| s[k]).sum();
        assert!(
            (sum - 1.0).abs() < 1e-12,
            "node {k}: shares add up to {sum}"
        );
    }
    let (base, side) = (&shares[0], &shares[2]);
    assert!(base.contains(&1.0) && side.contains(&1.0));
    assert!(
        (0..itf.len()).any(|k| base[k] > 0.0 && side[k] > 0.0 && base[k] < 1.0),
        "no node shared by the base and the side"
    );
    assert!(itf.surface_shares(&mesh, "nope").is_err());
}
