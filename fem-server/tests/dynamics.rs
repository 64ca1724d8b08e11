//! Dynamic validation: wave speed, energy conservation, stability limit.

mod common;

const CONCRETE: &str = "material = { young = 37.0e9, poisson = 0.2, density = 2500.0 }";

/// Checks: a compression pulse in a laterally free bar travels at the bar speed sqrt(E/rho).
/// A haversine pressure pulse (0.1 ms, i.e. 0.385 m = 38 elements long, ~10 bar widths) is applied
/// to the x = 0 end of a 2 m bar of 4 x 4 cm section; the speed is the distance between two
/// stations (x = 0.5 and 1.5 m) over the difference of the centroid times of their mean axial
/// velocity pulses. Tolerance 1 % (the issue's): the discrete phase error of lumped linear
/// elements with central differences at 38 elements per pulse length is ~(kh)^2/24 < 0.2 %, and the
/// Pochhammer lateral-inertia correction nu^2 pi^2 (r/lambda)^2 is < 0.1 % for this section.
#[test]
fn compression_pulse_arrives_at_bar_speed() {
    let mut model = common::model(&format!(
        r#"
[fem]
mesh = {{ kind = "box", min = [0.0, 0.0, 0.0], max = [2.0, 0.04, 0.04], divisions = [200, 4, 4] }}
{CONCRETE}
sets = [ {{ name = "a", min = [0.5, -1.0, -1.0], max = [0.5, 1.0, 1.0] }},
         {{ name = "b", min = [1.5, -1.0, -1.0], max = [1.5, 1.0, 1.0] }} ]
[[fem.surface_loads]]
surface = "xmin"
pressure = 1.0e6
function = {{ type = "haversine", duration = 1.0e-4, count = 1 }}
"#
    ));
    let c = (37.0e9f64 / 2500.0).sqrt();
    let dt = model.critical_dt();
    let t_end = 2.0 / c;
    let mut sums = [[0.0f64; 2]; 2];
    let a = model.mesh().node_sets["a"].clone();
    let b = model.mesh().node_sets["b"].clone();
    while model.time() < t_end {
        model.step(dt);
        // v_{n-1/2} lives at t - dt/2; the offset is the same at both stations.
        let t = model.time() - 0.5 * dt;
        for (k, set) in [&a, &b].iter().enumerate() {
            let v: f64 = set
                .iter()
                .map(|&i| model.velocities()[i as usize][0])
                .sum::<f64>()
                / set.len() as f64;
            sums[k][0] += t * v;
            sums[k][1] += v;
        }
    }
    let ta = sums[0][0] / sums[0][1];
    let tb = sums[1][0] / sums[1][1];
    let speed = 1.0 / (tb - ta);
    eprintln!(
        "wave: measured {speed:.1} m/s, sqrt(E/rho) = {c:.1} m/s, ratio {:.5}",
        speed / c
    );
    assert!((speed / c - 1.0).abs() < 0.01, "speed {speed} vs {c}");
}

/// Energy history E_n = kinetic(v_n) + strain(u_n) of `steps` undamped steps of size `dt`,
/// with v_n the mean of the two half-step velocities around t_n.
fn energy_history(model: &mut fem::Model, dt: f64, steps: usize) -> Vec<f64> {
    let mut e = Vec::with_capacity(steps);
    for _ in 0..steps {
        let se = model.strain_energy();
        let first = model.steps() == 0;
        let v_minus = model.velocities().to_vec();
        model.step(dt);
        let v_mean: Vec<[f64; 3]> = v_minus
            .iter()
            .zip(model.velocities())
            .map(|(a, b)| {
                [
                    0.5 * (a[0] + b[0]),
                    0.5 * (a[1] + b[1]),
                    0.5 * (a[2] + b[2]),
                ]
            })
            .collect();
        // The first step starts from v_0 = 0 exactly, not from a half-step velocity.
        let ke = if first {
            0.0
        } else {
            model.kinetic_energy_of(&v_mean)
        };
        e.push(se + ke);
    }
    e
}

fn cantilever_at_rest() -> fem::Model {
    let mut model = common::model(&format!(
        r#"
[fem]
mesh = {{ kind = "box", min = [0.0, 0.0, 0.0], max = [0.5, 0.1, 0.1], divisions = [20, 4, 4] }}
{CONCRETE}
[[fem.fixed]]
set = "xmin"
"#
    ));
    // Euler–Bernoulli kinematics of w(x) = 1e-5 (x/L)^2: u_x = -(z - z_c) w'(x), u_z = w(x).
    let u0: Vec<[f64; 3]> = model
        .mesh()
        .nodes
        .iter()
        .map(|p| {
            [
                -(p[2] - 0.05) * 2e-5 * p[0] / 0.25,
                0.0,
                1e-5 * (p[0] / 0.5).powi(2),
            ]
        })
        .collect();
    let v0 = vec![[0.0; 3]; u0.len()];
    model.set_state(&u0, &v0).expect("state");
    model
}

/// Checks: undamped free vibration conserves energy. A cantilever (0.5 x 0.1 x 0.1 m, clamped at
/// x = 0) starts at rest from the Euler–Bernoulli bending field of w = 1e-5 (x/L)^2 m and runs
/// 10 000 steps at the critical step (about 9 periods of its first mode, f_1 ~ 250 Hz).
/// Central differences are symplectic: the energy error is a bounded oscillation of relative size
/// O((omega dt)^2) per mode, with no secular drift. So (1) the drift, the change of the mean
/// energy between the first and the last 1000 steps (which averages the oscillation out), must stay
/// below the issue's 0.1 %; a dissipative or non-symmetric update drifts by far more (an
/// artificial damping of 1e-3 of critical in mode 1 would already lose ~11 % in 9 periods); and (2) the
/// oscillation must be a time-step effect: halving dt must cut its amplitude by about 4
/// (accepted 3..5, the exact factor depends on how the energy spreads over the modes).
#[test]
fn undamped_free_vibration_conserves_energy() {
    let mut model = cantilever_at_rest();
    let dt = model.critical_dt();
    let e0 = model.strain_energy();
    let e = energy_history(&mut model, dt, 10_000);
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let drift = (mean(&e[9000..]) - mean(&e[..1000])).abs() / e0;
    let osc = e.iter().fold(0.0f64, |a, &x| a.max((x - e0).abs() / e0));
    let mut half = cantilever_at_rest();
    let e_half = energy_history(&mut half, 0.5 * dt, 10_000);
    let osc_half = e_half
        .iter()
        .fold(0.0f64, |a, &x| a.max((x - e0).abs() / e0));
    eprintln!(
        "energy: dt {dt:e} s; drift over 10000 steps {drift:e}; oscillation {osc:e} at dt, {osc_half:e} at dt/2 (ratio {:.2})",
        osc / osc_half
    );
    assert!(drift < 1e-3, "energy drift {drift:e}");
    let r = osc / osc_half;
    assert!((3.0..5.0).contains(&r), "oscillation ratio {r}");
}

/// Runs `steps` steps from a pseudo-random initial displacement and returns max |u| / max |u0|.
fn growth(model: &mut fem::Model, dt: f64, steps: usize) -> f64 {
    let mut s: u64 = 12345;
    let u0: Vec<[f64; 3]> = (0..model.mesh().n_nodes())
        .map(|_| {
            [0, 1, 2].map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-6
            })
        })
        .collect();
    let v0 = vec![[0.0; 3]; u0.len()];
    model.set_state(&u0, &v0).expect("state");
    for _ in 0..steps {
        model.step(dt);
    }
    let m = |u: &[[f64; 3]]| {
        u.iter().flatten().fold(0.0f64, |a, &x| {
            if x.is_finite() {
                a.max(x.abs())
            } else {
                f64::INFINITY
            }
        })
    };
    m(model.displacements()) / m(&u0)
}

/// Checks: stable at the reported critical step, divergent at 1.3 times it, on a structured box,
/// the sleeper mesh, an unstructured Gmsh mesh and the distorted MacNeal–Harder mesh split into
/// 24 tets per hex. Criterion: after 3000 steps
/// from random data, stable runs stay below 10x the initial amplitude (an undamped linear system
/// conserves energy, so amplitudes stay O(1)); at 1.3x the step the highest mode is amplified by
/// |lambda| > 2 per step, so growth exceeds 1e6 within far fewer steps.
#[test]
fn stable_at_critical_step_divergent_above() {
    let meshes = [
        r#"mesh = { kind = "box", min = [0.0, 0.0, 0.0], max = [0.3, 0.2, 0.1], divisions = [6, 5, 3] }"#,
        r#"mesh = { kind = "sleeper", size = 0.1 }"#,
    ];
    for m in meshes {
        let text = format!("[fem]\n{m}\n{CONCRETE}\n");
        assert_stable_at_critical_divergent_above(m, || common::model(&text));
    }
    let msh = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/box_v41.msh");
    let text = format!("[fem]\nmesh = {{ kind = \"gmsh\", path = \"{msh}\" }}\n{CONCRETE}\n");
    assert_stable_at_critical_divergent_above("unstructured Gmsh mesh", || common::model(&text));
    let text = format!("[fem]\nmesh = {{ kind = \"sleeper\", size = 1.0 }}\n{CONCRETE}\n");
    assert_stable_at_critical_divergent_above("distorted hex-split mesh", || {
        common::model_on(common::patch_mesh(), &text)
    });
}

/// The criterion of `stable_at_critical_step_divergent_above` on a fresh model from `make` for each
/// run: after 3000 steps from random data, below 10x the initial amplitude at the reported critical
/// step, at least 1e6 times it at 1.3 times that step.
fn assert_stable_at_critical_divergent_above(label: &str, make: impl Fn() -> fem::Model) {
    let mut model = make();
    let dt = model.critical_dt();
    let g_ok = growth(&mut model, dt, 3000);
    let g_bad = growth(&mut make(), 1.3 * dt, 3000);
    eprintln!("stability {label}: growth at dt_crit {g_ok:.3}, at 1.3 dt_crit {g_bad:e}");
    assert!(
        g_ok < 10.0,
        "{label}: unstable at the critical step: growth {g_ok}"
    );
    assert!(
        g_bad >= 1e6,
        "{label}: not divergent at 1.3x: growth {g_bad:e}"
    );
}

/// Checks: the power-iteration stability limit 2/omega_max on a free 8^3 Kuhn-tet cube equals the
/// global value in ../shared/reference/validation.md §5: 0.946–0.950 h_min/c_p for nu = 0.2.
/// Tolerance +-1.5 %: the Rayleigh quotient converges from below to omega_max^2 (stopping at a
/// relative change of 1e-5 per iteration), and the reference range itself spans 0.4 %.
#[test]
fn stability_limit_matches_reference_ratio() {
    let model = common::model(&format!(
        "[fem]\nmesh = {{ kind = \"box\", min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.0], divisions = [8, 8, 8] }}\n{CONCRETE}\n"
    ));
    let ratio =
        model.stability_limit_raw() / (model.min_height() / model.material().p_wave_speed());
    eprintln!("stability limit / (h_min / c_p) = {ratio:.4}");
    assert!((ratio - 0.948).abs() < 0.015, "ratio {ratio}");
}

/// A 1 m bar (4 × 4 cm, fixed axially at x = 0, laterally free) started from the axial shape of its
/// first mode, u_x = 1e-6·sin(πx/2L), with stiffness-proportional damping `beta` (s); returns the
/// model and the free end's mean u_x at every step of `steps` at the critical step.
fn damped_bar(beta: f64, steps: usize) -> (fem::Model, Vec<f64>) {
    let mut model = common::model(&format!(
        r#"
[fem]
mesh = {{ kind = "box", min = [0.0, 0.0, 0.0], max = [1.0, 0.04, 0.04], divisions = [50, 2, 2] }}
{CONCRETE}
stiffness_damping = {beta:e}
[[fem.fixed]]
set = "xmin"
components = "x"
"#
    ));
    let u0: Vec<[f64; 3]> = model
        .mesh()
        .nodes
        .iter()
        .map(|p| [1e-6 * (0.5 * std::f64::consts::PI * p[0]).sin(), 0.0, 0.0])
        .collect();
    let v0 = vec![[0.0; 3]; u0.len()];
    model.set_state(&u0, &v0).expect("state");
    let tip: Vec<usize> = (0..model.mesh().n_nodes())
        .filter(|&i| (model.mesh().nodes[i][0] - 1.0).abs() < 1e-9)
        .collect();
    let dt = model.critical_dt();
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        model.step(dt);
        let u = model.displacements();
        out.push(tip.iter().map(|&i| u[i][0]).sum::<f64>() / tip.len() as f64);
    }
    (model, out)
}

/// Checks: C = beta·K damps a mode of angular frequency omega at the ratio ζ = beta·omega/2. The
/// bar's first axial mode (about 1 kHz; ζ ≈ 0.6 %) is measured from the free end's history: its
/// period from the times of successive maxima, its damping from their logarithmic decrement
/// δ = ln(A_k / A_k+1) = 2πζ/√(1 − ζ²), over ten periods from the 4th maximum (a decrement of about
/// 0.38). Tolerance 2 %: the initial shape differs from the discrete first mode by O((πh/2L)²) ≈ 1e-3
/// of its amplitude (plus the lateral Poisson contraction it leaves out, smaller still), which moves
/// the ten-period decrement by about 0.5 %; central differences change a mode's damping by
/// O((ω·dt)²) with ω·dt ≈ 0.015; the maxima are located within one step of a period of about 440
/// steps (an amplitude error below 1e-4).
#[test]
fn stiffness_damping_damps_each_mode_at_beta_omega_over_two() {
    let beta = 2e-6;
    let (model, u) = damped_bar(beta, 9000);
    let dt = model.critical_dt();
    let peaks: Vec<(usize, f64)> = (1..u.len() - 1)
        .filter(|&k| u[k] > u[k - 1] && u[k] >= u[k + 1] && u[k] > 0.0)
        .map(|k| (k, u[k]))
        .collect();
    assert!(peaks.len() >= 14, "{} maxima", peaks.len());
    let (first, last) = (peaks[3], peaks[13]);
    let period = (last.0 - first.0) as f64 * dt / 10.0;
    let omega = 2.0 * std::f64::consts::PI / period;
    let delta = (first.1 / last.1).ln() / 10.0;
    let zeta = delta / (4.0 * std::f64::consts::PI * std::f64::consts::PI + delta * delta).sqrt();
    let expected = 0.5 * beta * omega;
    eprintln!(
        "damped bar: f1 = {:.1} Hz, ζ = {zeta:.5} measured, beta·ω/2 = {expected:.5}",
        omega / (2.0 * std::f64::consts::PI)
    );
    assert!(
        (zeta / expected - 1.0).abs() < 0.02,
        "ζ {zeta} against beta·ω/2 = {expected}"
    );
}

/// Checks: with stiffness-proportional damping the reported critical step is still stable and 1.3
/// times it diverges (the criterion of `stable_at_critical_step_divergent_above`). beta is chosen
/// so that the highest mode is critically damped (ζ = 1): the stable step is then √2 − 1 = 0.41 of
/// the undamped one, so the test also shows the shorter step is needed: 1.3 × 0.41 = 0.54 of the
/// undamped step diverges.
#[test]
fn stiffness_damping_shortens_the_stable_step_as_predicted() {
    let box_mesh = r#"mesh = { kind = "box", min = [0.0, 0.0, 0.0], max = [0.3, 0.2, 0.1], divisions = [6, 5, 3] }"#;
    let undamped = common::model(&format!("[fem]\n{box_mesh}\n{CONCRETE}\nsafety = 1.0\n"));
    let limit = undamped.critical_dt();
    // ζ_max = beta·omega_max/2 = beta / limit = 1.
    let text =
        format!("[fem]\n{box_mesh}\n{CONCRETE}\nsafety = 1.0\nstiffness_damping = {limit:e}\n");
    let dt = common::model(&text).critical_dt();
    assert!(
        (dt / limit - (2f64.sqrt() - 1.0)).abs() < 1e-12,
        "damped step {dt:e} against {limit:e}"
    );
    assert_stable_at_critical_divergent_above("stiffness damping ζ_max = 1", || {
        common::model(&text)
    });
}
