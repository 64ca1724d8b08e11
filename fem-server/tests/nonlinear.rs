//! Geometrically nonlinear mode (total Lagrangian, St. Venant–Kirchhoff).

mod common;

const BODY: &str = r#"
[fem]
mesh = { kind = "sleeper", size = 0.1 }
material = { young = 37.0e9, poisson = 0.2, density = 2500.0 }
"#;

/// u = (R - I) X for a rotation R by `angle` about the axis (1, 2, 3)/|..| through the origin.
fn rotation_field(nodes: &[[f64; 3]], angle: f64) -> Vec<[f64; 3]> {
    let n = 14f64.sqrt();
    let k = [1.0 / n, 2.0 / n, 3.0 / n];
    let (s, c) = angle.sin_cos();
    nodes
        .iter()
        .map(|x| {
            let kx = [
                k[1] * x[2] - k[2] * x[1],
                k[2] * x[0] - k[0] * x[2],
                k[0] * x[1] - k[1] * x[0],
            ];
            let kd = k[0] * x[0] + k[1] * x[1] + k[2] * x[2];
            [0, 1, 2].map(|i| x[i] * c + kx[i] * s + k[i] * kd * (1.0 - c) - x[i])
        })
        .collect()
}

fn max_abs_stress(m: &fem::Model) -> f64 {
    m.element_stresses()
        .iter()
        .flatten()
        .flatten()
        .fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Checks: a 40 degree rigid rotation creates no stress in nonlinear mode: Green–Lagrange strain
/// is invariant, so the stress is round-off: |H| ~ 1 and E ~ 4e10 Pa, so 1e-12 E (4e-2 Pa)
/// covers ~1e-16 relative errors amplified by the few flops of F^T F. In linear mode the same
/// field gives spurious stresses of order E theta^2 / 2 (> 1e-2 E), which the test also shows.
/// A dynamic run that starts rotated and at rest must then stay at rest (no spurious forces).
#[test]
fn rigid_rotation_is_stress_free_in_nonlinear_mode() {
    let mut nl = common::model(&format!("{BODY}nonlinear = true\n"));
    let u = rotation_field(&nl.mesh().nodes, 40f64.to_radians());
    let v = vec![[0.0; 3]; u.len()];
    nl.set_state(&u, &v).expect("state");
    let e = 37.0e9;
    let s_nl = max_abs_stress(&nl);
    assert!(s_nl < 1e-12 * e, "nonlinear: {s_nl:e} Pa");
    let dt = nl.critical_dt();
    for _ in 0..50 {
        nl.step(dt);
    }
    let vmax = nl
        .velocities()
        .iter()
        .flatten()
        .fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(vmax < 1e-9, "rotated body moves: {vmax:e} m/s");

    let mut lin = common::model(BODY);
    lin.set_state(&u, &v).expect("state");
    let s_lin = max_abs_stress(&lin);
    assert!(
        s_lin > 1e-2 * e,
        "linear mode shows the spurious stress: {s_lin:e}"
    );
}

/// Checks: for a small strain (1e-6) the nonlinear and linear stresses agree to 1e-5 relative:
/// they differ by terms of order |H|^2 / |H| = |H| = 1e-6 relative, plus round-off.
#[test]
fn small_strain_matches_linear_mode() {
    let mut nl = common::model(&format!("{BODY}nonlinear = true\n"));
    let mut lin = common::model(BODY);
    let u: Vec<[f64; 3]> = nl
        .mesh()
        .nodes
        .iter()
        .map(|x| {
            [
                1e-6 * (x[0] + 0.3 * x[1] * x[1]),
                -0.5e-6 * x[1] + 1e-6 * x[2] * x[0],
                0.7e-6 * x[2] - 0.2e-6 * x[0] * x[0],
            ]
        })
        .collect();
    let v = vec![[0.0; 3]; u.len()];
    nl.set_state(&u, &v).expect("state");
    lin.set_state(&u, &v).expect("state");
    let (a, b) = (nl.element_stresses(), lin.element_stresses());
    let scale = max_abs_stress(&lin);
    let diff = a
        .iter()
        .flatten()
        .flatten()
        .zip(b.iter().flatten().flatten())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(diff < 1e-5 * scale, "{diff:e} vs {scale:e}");
}
