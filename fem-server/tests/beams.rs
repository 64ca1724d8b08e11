//! Static and modal beam checks: cantilever tip deflection vs Timoshenko, free–free bending
//! frequency of a sleeper-sized prism vs beam theory.

mod common;

/// Tip deflection / Timoshenko of a clamped cantilever L x 1 x 1 m (E = 1e9 Pa) under a tip
/// shear force, reached quasi-statically by dynamic relaxation: damping alpha = 2 omega_1
/// (critical for mode 1), run for 2 first-mode periods, so the transient has decayed by
/// exp(-4 pi) ~ 4e-6. Timoshenko: delta = P L^3 / (3 E I) + P L / (kappa G A), with
/// kappa = 10 (1 + nu) / (12 + 11 nu).
fn cantilever_ratio(l: f64, nu: f64, divisions: [usize; 3]) -> f64 {
    let (h, w) = (1.0f64, 1.0f64);
    let (e, rho) = (1.0e9f64, 1000.0f64);
    let p = -1.0e5;
    let i = w * h * h * h / 12.0;
    let a = w * h;
    let g = e / (2.0 * (1.0 + nu));
    let kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
    let timoshenko = p * l * l * l / (3.0 * e * i) + p * l / (kappa * g * a);
    let omega1 = 1.875f64.powi(2) * (e * i / (rho * a * l.powi(4))).sqrt();
    let [nl, nw, nh] = divisions;
    let mut model = common::model(&format!(
        r#"
[fem]
mesh = {{ kind = "box", min = [0.0, 0.0, 0.0], max = [{l}, {w}, {h}], divisions = [{nl}, {nw}, {nh}] }}
material = {{ young = {e:e}, poisson = {nu}, density = {rho} }}
damping = {alpha:e}
[[fem.fixed]]
set = "xmin"
[[fem.nodal_loads]]
set = "xmax"
force = [0.0, 0.0, {p:e}]
total = true
"#,
        alpha = 2.0 * omega1
    ));
    let dt = model.critical_dt();
    let t_end = 2.0 * 2.0 * std::f64::consts::PI / omega1;
    let steps = (t_end / dt).ceil() as usize;
    for _ in 0..steps {
        model.step(dt);
    }
    let tip = model.mean_displacement("xmax").expect("set")[2];
    let ratio = tip / timoshenko;
    eprintln!(
        "cantilever L/H = {l}, nu = {nu}, {divisions:?}: {steps} steps, tip {tip:e} m, Timoshenko {timoshenko:e} m, ratio {ratio:.4}"
    );
    ratio
}

/// Checks: cantilever L/H = 5, nu = 0, 12 elements through the depth, 60 along, 2 across, within
/// 5 % of Timoshenko (the issue's tolerance). With nu = 0 the clamped face imposes no lateral
/// (Poisson) constraint and kappa = 5/6 is exact for the rectangle, so the remaining error is the
/// linear tets' bending locking: ~3 % at 12 elements through the depth
/// (../shared/reference/validation.md §5).
#[test]
fn cantilever_tip_deflection_matches_timoshenko() {
    let r = cantilever_ratio(5.0, 0.0, [60, 2, 12]);
    assert!((r - 1.0).abs() < 0.05, "tip/Timoshenko = {r}");
}

/// Checks: the same beam with nu = 0.3 and 4 elements across the width, within 5 % of
/// Timoshenko: locking (~3-4 %) plus the stiffening of the fully clamped face, which at nu = 0.3
/// also blocks the lateral contraction (~1 % at L/H = 10, more at L/H = 5), is still below 5 %.
#[test]
fn cantilever_poisson_tip_deflection_matches_timoshenko() {
    let r = cantilever_ratio(5.0, 0.3, [60, 4, 12]);
    assert!((r - 1.0).abs() < 0.05, "tip/Timoshenko = {r}");
}

/// Checks: first free–free bending frequency of a 2.6 x 0.3 x 0.2 m concrete prism (E = 37 GPa,
/// nu = 0.2, rho = 2500) about its weak axis. The prism starts undeformed with an initial velocity
/// proportional to the Euler–Bernoulli free–free mode shape (rigid part removed), and the period is taken from two
/// successive zero crossings of the modal coordinate (mass- and mode-shape-weighted sum of u_z).
/// Reference: Euler–Bernoulli f_1 = (4.730^2 / (2 pi L^2)) sqrt(E I / (rho A)) = 117.0 Hz.
/// Tolerance 5 % (the issue's): shear and rotary inertia (Timoshenko) lower f_1 by ~2 % at this
/// slenderness, and linear tets with 8 elements through the height are ~7 % too stiff in
/// bending, i.e. ~3.5 % too high in frequency; the net is within a few percent.
#[test]
fn free_free_bending_frequency_of_sleeper_prism() {
    let (l, b, h): (f64, f64, f64) = (2.6, 0.3, 0.2);
    let (e, rho): (f64, f64) = (37.0e9, 2500.0);
    let mut model = common::model(&format!(
        r#"
[fem]
mesh = {{ kind = "box", min = [0.0, 0.0, 0.0], max = [{l}, {b}, {h}], divisions = [104, 3, 8] }}
material = {{ young = {e:e}, poisson = 0.2, density = {rho} }}
"#
    ));
    let beta = 4.730040744862704;
    let f_eb = beta * beta / (2.0 * std::f64::consts::PI * l * l) * (e * h * h / 12.0 / rho).sqrt();
    // Free–free mode shape phi(x), x in [0, L].
    let sigma = (beta.cosh() - beta.cos()) / (beta.sinh() - beta.sin());
    let phi = |x: f64| {
        let k = beta * x / l;
        k.cosh() + k.cos() - sigma * (k.sinh() + k.sin())
    };
    let nodes = model.mesh().nodes.clone();
    let weights: Vec<f64> = nodes.iter().map(|p| phi(p[0])).collect();
    // Remove the rigid part (translation in z, rotation about y) in the lumped-mass inner product,
    // so that the modal coordinate below sees the vibration only.
    let mass = model.masses().to_vec();
    let mt: f64 = mass.iter().sum();
    let xc = mass.iter().zip(&nodes).map(|(m, p)| m * p[0]).sum::<f64>() / mt;
    let a0 = mass.iter().zip(&weights).map(|(m, w)| m * w).sum::<f64>() / mt;
    let b0 = mass
        .iter()
        .zip(&weights)
        .zip(&nodes)
        .map(|((m, w), p)| m * w * (p[0] - xc))
        .sum::<f64>()
        / mass
            .iter()
            .zip(&nodes)
            .map(|(m, p)| m * (p[0] - xc).powi(2))
            .sum::<f64>();
    let weights: Vec<f64> = weights
        .iter()
        .zip(&nodes)
        .map(|(w, p)| w - a0 - b0 * (p[0] - xc))
        .collect();
    let v0: Vec<[f64; 3]> = weights.iter().map(|&wt| [0.0, 0.0, 1e-3 * wt]).collect();
    let u0 = vec![[0.0; 3]; nodes.len()];
    model.set_state(&u0, &v0).expect("state");
    let dt = model.critical_dt();
    let modal = |m: &fem::Model| -> f64 {
        m.displacements()
            .iter()
            .zip(&weights)
            .zip(&mass)
            .map(|((u, w), ms)| ms * u[2] * w)
            .sum::<f64>()
    };
    let mut crossings = Vec::new();
    let mut prev = modal(&model);
    let mut t_prev = 0.0;
    // The coordinate starts at 0 going up: crossings at T/2 (down) and T (up).
    while crossings.len() < 2 && model.time() < 3.0 / f_eb {
        model.step(dt);
        let q = modal(&model);
        if model.steps() > 10 && (prev > 0.0) != (q > 0.0) {
            crossings.push(t_prev + (model.time() - t_prev) * prev / (prev - q));
        }
        prev = q;
        t_prev = model.time();
    }
    assert_eq!(crossings.len(), 2, "no two zero crossings");
    let f = 1.0 / crossings[1];
    let f_half = 0.5 / crossings[0];
    eprintln!(
        "free-free: f1 = {f:.2} Hz (from T/2: {f_half:.2} Hz), Euler-Bernoulli {f_eb:.2} Hz, ratio {:.4}",
        f / f_eb
    );
    assert!((f / f_eb - 1.0).abs() < 0.05, "f1 {f} vs {f_eb}");
}
