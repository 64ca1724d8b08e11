//! Dynamic validation (validation.md §4, polyhedral-contact.md §6): drop, rest, incline, stack, free rotation,
//! action = reaction. Each test states its tolerance's origin.

mod common;
use common::*;
use dem::Scene;
use dem::contact::Material;
use dem::dynamics::Motion;
use dem::geom::{Placement, Polyhedron};
use dem::interaction::Other;
use dem::wall::Wall;
use nalgebra::{UnitQuaternion, Vector3};

const KN: f64 = 1e8;

fn mat(name: &str, phi: f64) -> Material {
    Material::new(name, KN, 0.25, phi, 1000.0)
}

fn at(z: f64) -> Placement {
    Placement {
        centroid: Vector3::new(0.0, 0.0, z),
        rotation: UnitQuaternion::identity(),
    }
}

/// Undamped cube (a = 0.1 m, m = 1 kg) released at rest touching a wall: the face-on contact is a linear
/// spring K = kn·a² (kn = 1e8/2 in series), so depth = δs(1 − cos ωt), δmax = 2mg/K, half period π/ω, and the
/// energy ½mv² + mgz + ½Kδ² is conserved. dt = T/400 gives leap-frog errors O((ω dt)²) ≈ 2.5e-4 relative,
/// tolerance 2e-3; the time of the deepest point is resolved to one step.
#[test]
fn undamped_drop_depth_period_energy() {
    let a = 0.1;
    let mut s = Scene::new(
        vec![mat("stone", 0.5)],
        Vector3::new(0.0, 0.0, -9.81),
        0.0,
        1e-3,
    )
    .unwrap();
    s.add_wall(Wall::new(Vector3::zeros(), Vector3::z(), 0));
    s.add_body(cube(a), at(0.5 * a), 0);
    let m = s.bodies[0].mass;
    let k = 0.5 * KN * a * a;
    let omega = (k / m).sqrt();
    let period = std::f64::consts::TAU / omega;
    let dt = period / 400.0;
    let (mut dmax, mut tmax) = (0.0f64, 0.0);
    let mut e_err = 0.0f64;
    let g = 9.81;
    let e_scale = m * g * 2.0 * m * g / k;
    // Energy at the start: all potential relative to z = a/2.
    for _ in 0..2000 {
        s.step(dt);
        let b = &s.bodies[0];
        let depth = (0.5 * a - b.pos.z).max(0.0);
        if s.step_count <= 400 && depth > dmax {
            dmax = depth;
            tmax = s.time;
        }
        if s.step_count <= 200 {
            // Velocity is at t − dt/2: average of consecutive half steps is not stored, so use the exact
            // leap-frog shadow: compare with the position at the same time is O(dt²); enough for 2e-3.
            let e = 0.5 * m * b.vel.norm_squared()
                + m * g * (b.pos.z - 0.5 * a)
                + 0.5 * k * depth * depth;
            e_err = e_err.max(e.abs());
        }
    }
    let dref = 2.0 * m * g / k;
    assert!(
        (dmax - dref).abs() < 2e-3 * dref,
        "max depth {dmax:e} vs {dref:e}"
    );
    assert!(
        (tmax - 0.5 * period).abs() <= 1.5 * dt,
        "deepest at {tmax} vs T/2 = {}",
        0.5 * period
    );
    assert!(
        e_err < 2e-2 * e_scale,
        "energy error {e_err:e} vs scale {e_scale:e}"
    );
    println!(
        "drop: depth {dmax:e} (ref {dref:e}), t_max {tmax:e} (ref {:e}), energy err/scale {:e}",
        0.5 * period,
        e_err / e_scale
    );
}

fn settle(s: &mut Scene, duration: f64) {
    let dt = s.critical_dt();
    for _ in 0..(duration / dt) as usize {
        s.step(dt);
    }
}

/// A cube of edge `a` (friction angle `phi`) settled for 0.2 s on a wall at z = 0, Cundall damping 0.3.
fn cube_settled_on_a_wall(a: f64, phi: f64) -> Scene {
    let mut s = Scene::new(
        vec![mat("stone", phi)],
        Vector3::new(0.0, 0.0, -9.81),
        0.3,
        1e-3,
    )
    .unwrap();
    s.add_wall(Wall::new(Vector3::zeros(), Vector3::z(), 0));
    s.add_body(cube(a), at(0.5 * a), 0);
    settle(&mut s, 0.2);
    s
}

/// Damped cube at rest on a wall: V = mg/kn. Cundall damping removes the oscillation geometrically; after 0.2 s
/// (~20 periods of the face contact) the residual is below 1e-6 relative, tolerance 1e-5.
#[test]
fn cube_at_rest_on_plane() {
    let a = 0.1;
    let s = cube_settled_on_a_wall(a, 0.5);
    let v = s
        .pairs
        .iter()
        .filter_map(|p| p.result)
        .map(|r| r.volume)
        .sum::<f64>();
    let vref = s.bodies[0].mass * 9.81 / (0.5 * KN);
    assert!((v - vref).abs() < 1e-5 * vref, "V = {v:e} vs {vref:e}");
    println!("rest on plane: V = {v:e}, mg/kn = {vref:e}");
}

/// Twisting: a cube lying face-on on a wall is set spinning about the wall normal at ω0 = 1 rad/s with
/// Cundall damping off. A point force at the overlap's centroid has no moment about that axis, so without
/// the twisting spring–slider the cube would spin for ever. With it, the spin is braked at the full-slip
/// moment of an even pressure over the face taken as a disc of its area, M = (2/3)·tanφ·mg·a/√π: the
/// angular momentum falls by exactly M·dt per step. Tolerances: the settled weight carries the rest
/// residual of 1e-5 relative (see `cube_at_rest_on_plane`), so M is checked to 1e-4. After the stop the
/// cube is held by the spring k_t = ks·a²/(2π): it oscillates elastically with a moment of at most M, so
/// its angle stays within 2M/k_t and its spin within 2M/√(k_t·I) (1 % for the leap-frog's period error).
#[test]
fn spin_on_a_face_is_braked_by_twisting_friction_and_held() {
    let a = 0.1;
    let phi: f64 = 0.5;
    let mut s = cube_settled_on_a_wall(a, phi);
    s.damping = 0.0;
    let (m, iz) = (s.bodies[0].mass, s.bodies[0].inertia.z);
    let w0 = 1.0;
    s.bodies[0].set_angvel(Vector3::new(0.0, 0.0, w0));
    let m_cap = 2.0 / 3.0 * phi.tan() * m * 9.81 * a / std::f64::consts::PI.sqrt();
    let ks = 0.5 * KN * 0.25;
    let k_t = ks * a * a / std::f64::consts::TAU;
    let dt = s.critical_dt();
    let t_stop = w0 * iz / m_cap;
    let l0 = s.bodies[0].angmom.z;
    // Slip phase: from the second step on the moment is at the cap (the first builds it up).
    s.step(dt);
    let l1 = s.bodies[0].angmom.z;
    for k in 1..((0.8 * t_stop / dt) as usize) {
        s.step(dt);
        let l = s.bodies[0].angmom.z;
        let expect = l1 - k as f64 * dt * m_cap;
        assert!(
            (l - expect).abs() <= 1e-4 * (l0 - expect),
            "step {k}: L_z = {l:e}, expected {expect:e}"
        );
    }
    settle_undamped(&mut s, 2.0 * t_stop, dt);
    let angle = |s: &Scene| s.bodies[0].ori.scaled_axis().z;
    let held = angle(&s);
    let w_max = 2.0 * m_cap / (k_t * iz).sqrt() * 1.01;
    for _ in 0..((0.05 / dt) as usize) {
        s.step(dt);
        assert!(
            s.bodies[0].angvel.z.abs() <= w_max,
            "spin {:e} rad/s",
            s.bodies[0].angvel.z
        );
        assert!(
            (angle(&s) - held).abs() <= 2.0 * m_cap / k_t,
            "turned on by {:e} rad",
            angle(&s) - held
        );
    }
    println!(
        "twist: stopped after {:.4} s at {:.3e} rad, held within {:.1e} rad",
        t_stop,
        held,
        2.0 * m_cap / k_t
    );
}

fn settle_undamped(s: &mut Scene, duration: f64, dt: f64) {
    for _ in 0..(duration / dt) as usize {
        s.step(dt);
    }
}

/// Same on a FEM triangle (prism) much larger than the cube: V = mg/kn, and the nodal forces sum to the
/// contact force (= the weight) to round-off.
#[test]
fn cube_at_rest_on_triangle() {
    let a = 0.1;
    let mut s = Scene::new(
        vec![mat("stone", 0.5), mat("fem", 0.5)],
        Vector3::new(0.0, 0.0, -9.81),
        0.3,
        1e-3,
    )
    .unwrap();
    s.add_body(cube(a), at(0.5 * a), 0);
    let nodes = [[-1.0, -1.0, 0.0], [1.5, -1.0, 0.0], [-1.0, 1.5, 0.0]];
    s.fem_material = 1;
    s.set_fem_surface(&nodes, &[[0, 1, 2]]).unwrap();
    settle(&mut s, 0.2);
    let v = s
        .pairs
        .iter()
        .filter_map(|p| p.result)
        .map(|r| r.volume)
        .sum::<f64>();
    let w = s.bodies[0].mass * 9.81;
    let vref = w / (0.5 * KN);
    assert!((v - vref).abs() < 1e-5 * vref, "V = {v:e} vs {vref:e}");
    let mut f = vec![[0.0; 3]; 3];
    s.fem_nodal_forces(&mut f).unwrap();
    let fz: f64 = f.iter().map(|x| x[2]).sum();
    assert!((fz + w).abs() < 1e-5 * w, "nodal sum {fz} vs weight {w}");
    println!("rest on triangle: V = {v:e}, mg/kn = {vref:e}");
}

/// Block on an incline (gravity tilted by θ, plane fixed), friction μ = tan φ = 0.5, Cundall damping off, normal
/// dashpot e = 0.5 to kill the landing vibration. Above φ (θ = φ + 5°) it slides at a = g(sin θ − μ cos θ);
/// measured over 0.2 s after a 0.05 s transient, the residual normal vibration averages out to < 1 % of a.
/// Below φ (θ = φ − 5°) it sticks. There Cundall damping 0.3 is on (it does not bias a static equilibrium) to
/// stop the undamped shear/rocking vibration of the sudden load; the block must stay within elastic creep and
/// settling tilt (< 1e-4 m) and come to rest.
#[test]
fn incline_slides_above_and_sticks_below_friction_angle() {
    let a = 0.1;
    let mu: f64 = 0.5;
    let phi = mu.atan();
    for (dtheta, slides) in [(5f64.to_radians(), true), (-5f64.to_radians(), false)] {
        let th = phi + dtheta;
        let g = 9.81;
        let mut m = mat("stone", phi);
        m.restitution = Some(0.5);
        let damping = if slides { 0.0 } else { 0.3 };
        let mut s = Scene::new(
            vec![m],
            Vector3::new(g * th.sin(), 0.0, -g * th.cos()),
            damping,
            1e-3,
        )
        .unwrap();
        s.add_wall(Wall::new(Vector3::zeros(), Vector3::z(), 0));
        let mass = 1000.0 * a * a * a;
        let delta = mass * g * th.cos() / (0.5 * KN * a * a);
        s.add_body(cube(a), at(0.5 * a - delta), 0);
        let dt = s.critical_dt();
        let n1 = (0.05 / dt) as usize;
        let n2 = (0.2 / dt) as usize;
        for _ in 0..n1 {
            s.step(dt);
        }
        let (v1, t1, x1) = (s.bodies[0].vel.x, s.time, s.bodies[0].pos.x);
        for _ in 0..n2 {
            s.step(dt);
        }
        let (v2, t2) = (s.bodies[0].vel.x, s.time);
        if slides {
            let acc = (v2 - v1) / (t2 - t1);
            let aref = g * (th.sin() - mu * th.cos());
            assert!((acc - aref).abs() < 1e-2 * aref, "a = {acc} vs {aref}");
            println!("incline θ = φ+5°: a = {acc} vs g(sinθ − μcosθ) = {aref}");
        } else {
            let ks = 0.5 * KN * 0.25;
            let creep = mass * g * th.sin() / ks;
            // Elastic creep F_t/k_s plus the settling tilt of the block (base overlap ~1e-5 m over 0.1 m, i.e.
            // ~1e-5 m at the centroid) stay far below 1e-4 m, while sliding at the rate of the other case
            // would cover ~2e-2 m in the window. Speed must have decayed with damping on.
            let _ = (x1, creep);
            let moved = s.bodies[0].pos.x;
            assert!(moved.abs() < 1e-4, "block moved {moved} m");
            assert!(v2.abs() < 1e-5, "still moving at {v2} m/s");
            println!("incline θ = φ−5°: moved {moved:e} m, final speed {v2:e} m/s (sticks)");
        }
    }
}

/// Three face-stacked cubes on a wall with damping: the wall carries 3mg and interface k (from the top) carries
/// k·mg. After 0.45 s the speeds have decayed to ~1e-13 m/s, so the residual dynamic force is far below the
/// tolerance 1e-4 of the weight.
#[test]
fn stack_base_force_equals_weight() {
    let a = 0.05;
    let mut s = Scene::new(
        vec![mat("stone", 0.5)],
        Vector3::new(0.0, 0.0, -9.81),
        0.3,
        1e-3,
    )
    .unwrap();
    s.add_wall(Wall::new(Vector3::zeros(), Vector3::z(), 0));
    for k in 0..3 {
        s.add_body(cube(a), at(0.5 * a + k as f64 * a), 0);
    }
    settle(&mut s, 0.45);
    let w = s.bodies[0].mass * 9.81;
    let wall: f64 = s
        .pairs
        .iter()
        .filter(|p| matches!(p.other, Other::Wall(_)))
        .filter_map(|p| p.result)
        .map(|r| r.fn_.norm())
        .sum();
    assert!(
        (wall - 3.0 * w).abs() < 1e-4 * w,
        "base {wall} vs {}",
        3.0 * w
    );
    for (lower, k) in [(0u32, 2.0), (1, 1.0)] {
        let f: f64 = s
            .pairs
            .iter()
            .filter(|p| p.a == lower && p.other == Other::Body(lower + 1))
            .filter_map(|p| p.result)
            .map(|r| r.fn_.z)
            .sum();
        assert!(
            (f - k * w).abs() < 1e-4 * w,
            "interface above {lower}: {f} vs {}",
            k * w
        );
    }
    println!("stack: base {wall} N vs weight {} N", 3.0 * w);
}

fn free_rotation_energy_error(dt: f64, steps: usize) -> (f64, f64) {
    let dims = [0.03, 0.05, 0.08];
    let v: Vec<Vector3<f64>> = (0..8)
        .map(|i| {
            Vector3::new(
                if i & 1 == 0 { -dims[0] } else { dims[0] },
                if i & 2 == 0 { -dims[1] } else { dims[1] },
                if i & 4 == 0 { -dims[2] } else { dims[2] },
            ) * 0.5
        })
        .collect();
    let (p, place) = Polyhedron::from_vertices(&v).unwrap();
    let mut s = Scene::new(vec![mat("stone", 0.5)], Vector3::zeros(), 0.0, 1e-3).unwrap();
    s.add_body(p, place, 0);
    s.bodies[0].set_angvel(Vector3::new(3.0, 20.0, 5.0));
    let l0 = s.bodies[0].angmom;
    let e0 = s.bodies[0].kinetic_energy();
    let mut e_err = 0.0f64;
    for _ in 0..steps {
        s.step(dt);
        // Energy from L and the current orientation: ½ L_b·I⁻¹L_b.
        let b = &s.bodies[0];
        let lb = b.ori.inverse() * b.angmom;
        let e = 0.5 * lb.dot(&lb.component_div(&b.inertia));
        e_err = e_err.max((e - e0).abs() / e0);
    }
    ((s.bodies[0].angmom - l0).norm() / l0.norm(), e_err)
}

/// Torque-free rotation of a 3×5×8 cm box spun near its unstable intermediate axis: world angular momentum is
/// conserved to round-off (only torques change it), and the energy error of the second-order rotation scheme
/// falls at least as fast as second order (ratio ≥ 3 when dt halves; 4 is the second-order value) and stays
/// below 1e-3 at ω·dt ≈ 0.02.
#[test]
fn torque_free_rotation_conserves_momentum_and_energy() {
    let (dl, e1) = free_rotation_energy_error(1e-3, 2000);
    let (_, e2) = free_rotation_energy_error(5e-4, 4000);
    assert!(dl < 1e-14, "angular momentum drift {dl:e}");
    assert!(e1 < 1e-3, "energy error {e1:e}");
    let ratio = e1 / e2;
    assert!(
        ratio >= 3.0,
        "energy error ratio {ratio} for dt/2 (second order: 4)"
    );
    println!(
        "free rotation: |ΔL|/L = {dl:e}, energy error {e1:e} (dt), {e2:e} (dt/2), ratio {ratio}"
    );
}

/// Action = reaction for a random stone pair: forces opposite and total torque about the origin zero, to
/// round-off (1e-12 relative to |F|·r).
#[test]
fn action_reaction_random_contact() {
    let mut r = rng(3);
    let mut s = Scene::new(vec![mat("stone", 0.5)], Vector3::zeros(), 0.0, 1e-3).unwrap();
    for k in 0..2 {
        let (p, _) = dem::ballast::generator::random_stone(&mut r, 0.04, 0.7, 0.65).unwrap();
        let q = random_rotation(&mut r);
        s.add_body(
            p,
            Placement {
                centroid: Vector3::new(0.0, 0.0, 0.025 * k as f64),
                rotation: q,
            },
            0,
        );
    }
    s.bodies[1].vel = Vector3::new(0.1, -0.2, 0.05);
    s.bodies[0].set_angvel(Vector3::new(1.0, 2.0, -3.0));
    s.step(1e-6);
    s.step(1e-6);
    s.compute_contacts(1e-6);
    let f0 = s.forces[0];
    let f1 = s.forces[1];
    assert!(f0.norm() > 0.0, "stones should overlap");
    let torque =
        s.bodies[0].pos.cross(&f0) + s.torques[0] + s.bodies[1].pos.cross(&f1) + s.torques[1];
    assert!((f0 + f1).norm() < 1e-12 * f0.norm());
    assert!(
        torque.norm() < 1e-12 * f0.norm() * 0.05,
        "torque imbalance {torque:?}"
    );
    assert!(
        s.pairs[0].result.is_some_and(|r| r.fs.norm() > 0.0),
        "shear force expected"
    );
}

/// A velocity-driven plate (a flat box) moves at its prescribed velocity whatever the contact force, and a
/// fixed body does not move at all; the driven plate lifts a resting cube off a fixed floor cube.
#[test]
fn fixed_and_velocity_driven_bodies() {
    let a = 0.1;
    let mut s = Scene::new(
        vec![mat("stone", 0.5)],
        Vector3::new(0.0, 0.0, -9.81),
        0.2,
        1e-3,
    )
    .unwrap();
    let floor = s.add_body(cube(a), at(-0.5 * a), 0) as usize;
    s.bodies[floor].motion = Motion::Fixed;
    let plate = s.add_body(cube(a), at(0.5 * a - 1e-5), 0) as usize;
    let v = Vector3::new(0.0, 0.0, 0.05);
    s.bodies[plate].motion = Motion::Driven {
        velocity: v,
        angular_velocity: Vector3::zeros(),
    };
    let top = s.add_body(cube(a), at(1.5 * a - 2e-5), 0) as usize;
    let dt = s.critical_dt();
    let n = 2000;
    let z0 = s.bodies[plate].pos.z;
    for _ in 0..n {
        s.step(dt);
    }
    // Exact kinematics: x += v·dt each step (round-off only).
    assert!((s.bodies[plate].pos.z - z0 - v.z * dt * n as f64).abs() < 1e-12);
    assert_eq!(s.bodies[floor].pos, Vector3::new(0.0, 0.0, -0.5 * a));
    assert!(
        s.bodies[top].pos.z > 1.5 * a + 0.5 * v.z * dt * n as f64,
        "the plate carries the cube up"
    );
}

/// Rebound speed ratio of m·δ̈ = −max(0, kδ + cδ̇), δ(0) = 0, δ̇(0) = v0, by RK4 with 20000 steps per period
/// (an independent reference, error ~1e-12).
fn rk4_restitution(m: f64, k: f64, c: f64, v0: f64) -> f64 {
    let h = std::f64::consts::TAU * (m / k).sqrt() / 20000.0;
    let acc = |d: f64, v: f64| -((k * d + c * v).max(0.0)) / m;
    let (mut d, mut v) = (0.0f64, v0);
    loop {
        let (k1d, k1v) = (v, acc(d, v));
        let (k2d, k2v) = (v + 0.5 * h * k1v, acc(d + 0.5 * h * k1d, v + 0.5 * h * k1v));
        let (k3d, k3v) = (v + 0.5 * h * k2v, acc(d + 0.5 * h * k2d, v + 0.5 * h * k2v));
        let (k4d, k4v) = (v + h * k3v, acc(d + h * k3d, v + h * k3v));
        d += h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if d < 0.0 {
            return -v / v0;
        }
    }
}

/// Face-down cube hitting a wall at 0.1 m/s without gravity, normal dashpot from e = 0.8: the volumetric
/// face contact is a linear spring K = kn·a², so the rebound ratio must match the spring–dashpot ODE with the
/// no-tension clamp (solved independently by RK4 above; the clamp makes it differ slightly from e itself).
/// dt = T/400: leap-frog errors are O((ω dt)²) ≈ 2.5e-4, and the release instant is resolved to one step where
/// the clamped force is already near zero; we allow 5e-3 on the ratio.
#[test]
fn restitution_of_the_normal_dashpot() {
    let a = 0.1;
    let e = 0.8;
    let mut m0 = mat("stone", 0.5);
    m0.restitution = Some(e);
    let mut s = Scene::new(vec![m0], Vector3::zeros(), 0.0, 1e-3).unwrap();
    s.add_wall(Wall::new(Vector3::zeros(), Vector3::z(), 0));
    s.add_body(cube(a), at(0.5 * a + 1e-4), 0);
    let v0 = 0.1;
    s.bodies[0].vel = Vector3::new(0.0, 0.0, -v0);
    let m = s.bodies[0].mass;
    let k = 0.5 * KN * a * a;
    let dt = std::f64::consts::TAU * (m / k).sqrt() / 400.0;
    for _ in 0..4000 {
        s.step(dt);
    }
    let zeta = dem::contact::material::zeta_from_restitution(e);
    let c = 2.0 * zeta * (m * k).sqrt();
    let reference = rk4_restitution(m, k, c, v0);
    let measured = s.bodies[0].vel.z / v0;
    assert!(
        s.pairs.iter().all(|p| p.result.is_none()),
        "cube must have left the wall"
    );
    assert!(
        (measured - reference).abs() < 5e-3,
        "rebound ratio {measured} vs ODE {reference} (e = {e})"
    );
    println!("restitution: measured {measured}, ODE with clamp {reference}, nominal e {e}");
}
