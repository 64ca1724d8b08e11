//! MacNeal–Harder (1985) solid patch test, reached quasi-statically with damped explicit dynamics.

mod common;

/// The linear field u = 1e-3 (2x + y + z)/2, v = 1e-3 (x + 2y + z)/2, w = 1e-3 (x + y + 2z)/2.
fn field(p: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = p;
    [
        1e-3 * (2.0 * x + y + z) / 2.0,
        1e-3 * (x + 2.0 * y + z) / 2.0,
        1e-3 * (x + y + 2.0 * z) / 2.0,
    ]
}

/// Checks: with the linear field prescribed on the cube's surface (ramped, then held) and strong
/// damping, every element's stress converges to sigma_xx = sigma_yy = sigma_zz = 2000,
/// tau = 400 (E = 1e6, nu = 0.25, all strains 1e-3) and the interior nodes to the field.
/// Tolerance: linear tets reproduce a linear field exactly, so the only errors are f64 round-off
/// (~1e-16 amplified by the conditioning of this small, distorted mesh, < 1e-12) and the
/// dynamic-relaxation residual, which decays like exp(-omega_1 t) and is below 1e-12 after the
/// 0.2 s simulated here (omega_1 ~ 5e3 rad/s, alpha near critical). 1e-10 of the stress scale
/// leaves a margin over both and is far below any discretisation error (a non-conforming or
/// wrong element would be off by >1e-3).
#[test]
fn macneal_harder_patch_test_stress_exact() {
    let mesh = common::patch_mesh();
    // Prescribe the field on the outer nodes via the library's prescribed-displacement path.
    let mut fixed = String::from(
        "[fem]\nmesh = { kind = \"sleeper\", size = 1.0 }\nmaterial = { young = 1.0e6, poisson = 0.25, density = 1.0 }\ndamping = 6000.0\n",
    );
    let outer = mesh.node_sets["outer"].clone();
    let mut m2 = mesh.clone();
    for &n in &outer {
        let name = format!("n{n}");
        m2.node_sets.insert(name.clone(), vec![n]);
        let v = field(mesh.nodes[n as usize]);
        fixed.push_str(&format!(
            "[[fem.fixed]]\nset = \"{name}\"\nvalue = [{:e}, {:e}, {:e}]\nfunction = {{ type = \"ramp\", t_end = 0.02 }}\n",
            v[0], v[1], v[2]
        ));
    }
    let mut model = common::model_on(m2, &fixed);
    let dt = model.critical_dt();
    let steps = (0.2 / dt).ceil() as usize;
    for _ in 0..steps {
        model.step(dt);
    }
    let exact = [
        [2000.0, 400.0, 400.0],
        [400.0, 2000.0, 400.0],
        [400.0, 400.0, 2000.0],
    ];
    let mut err: f64 = 0.0;
    for s in model.element_stresses() {
        for i in 0..3 {
            for j in 0..3 {
                err = err.max((s[i][j] - exact[i][j]).abs() / 2000.0);
            }
        }
    }
    eprintln!("patch test: {steps} steps, max relative stress error {err:e}");
    assert!(err < 1e-10, "max relative stress error {err:e}");
    let mut uerr: f64 = 0.0;
    for (p, u) in model.mesh().nodes.iter().zip(model.displacements()) {
        let e = field(*p);
        for c in 0..3 {
            uerr = uerr.max((u[c] - e[c]).abs() / 2e-3);
        }
    }
    assert!(uerr < 1e-10, "max relative displacement error {uerr:e}");
}
