//! The critical time step ([`Scene::critical_dt`]): that the leap-frog limit it is built on holds for the
//! volumetric law (a face-on contact is a linear spring kn·A, stable up to ω·dt = 2 and unstable above),
//! and that the step it reports keeps a bed of stones we did not design bounded in energy.

mod common;
use common::*;
use dem::Scene;
use dem::contact::Material;
use dem::contact::material::combine;
use dem::geom::Placement;
use dem::scene::DT_SAFETY;
use dem::wall::Wall;
use nalgebra::{UnitQuaternion, Vector3};

/// Largest deviation (m) of an undamped cube (edge a, resting face-down on a wall under gravity) from
/// its equilibrium depth over `steps` steps of `dt`, released 0.01·δ_eq above it (so that it stays in
/// contact while stable), with the equilibrium depth and the contact stiffness.
fn cube_oscillation(a: f64, kn: f64, dt: f64, steps: usize) -> (f64, f64, f64) {
    let m = Material::new("stone", kn, 1e-4, 0.5, 2700.0);
    let k = combine(&m, &m).kn * a * a;
    let mut s = Scene::new(vec![m], Vector3::new(0.0, 0.0, -9.81), 0.0, 1e-3).unwrap();
    s.add_wall(Wall::new(Vector3::zeros(), Vector3::z(), 0));
    let mass = 2700.0 * a * a * a;
    let d_eq = mass * 9.81 / k;
    s.add_body(
        cube(a),
        Placement {
            centroid: Vector3::new(0.0, 0.0, 0.5 * a - 0.99 * d_eq),
            rotation: UnitQuaternion::identity(),
        },
        0,
    );
    let mut dev = 0.0f64;
    for _ in 0..steps {
        s.step(dt);
        let z = s.bodies[0].pos.z;
        if !z.is_finite() {
            return (f64::INFINITY, d_eq, k);
        }
        dev = dev.max((0.5 * a - z - d_eq).abs());
    }
    (dev, d_eq, k)
}

/// A face-on contact of the volumetric law is the linear spring K = kn·A (the overlap is a slab of the
/// face's area), so the cube's vertical oscillation is that of a mass on a spring, ω = √(K/m), and
/// leap-frog is stable exactly for ω·dt < 2: at 0.97 of that limit the amplitude stays within the
/// method's bound 1/√(1 − (ω dt/2)²) ≈ 4.1 times the initial 0.01·δ_eq (checked at 5×); at 1.03 the
/// amplification per step is |λ| ≈ 1.6, beyond 100× within 200 steps by far (checked at 100×). The reported
/// critical step lies below the limit by the documented factors: safety 0.5, a partner as mobile as the
/// stone (√2) and the rotation at the face's corner (for a cube w = 4/m instead of 1/m: 2).
#[test]
fn face_on_contact_is_stable_below_and_unstable_above_the_leapfrog_limit() {
    let (a, kn): (f64, f64) = (0.04, 1e10);
    let m = 2700.0 * a * a * a;
    let k = 0.5 * kn * a * a;
    let limit = 2.0 / (k / m).sqrt();
    let (below, d_eq, k_used) = cube_oscillation(a, kn, 0.97 * limit, 2000);
    assert!((k_used - k).abs() <= 1e-12 * k);
    assert!(below <= 5.0 * 0.01 * d_eq, "{below:e} vs {d_eq:e}");
    let (above, d_eq, _) = cube_oscillation(a, kn, 1.03 * limit, 200);
    assert!(above > 100.0 * 0.01 * d_eq, "{above:e} vs {d_eq:e}");

    let mat = Material::new("stone", kn, 1e-4, 0.5, 2700.0);
    let mut s = Scene::new(vec![mat], Vector3::zeros(), 0.0, 1e-3).unwrap();
    s.add_body(
        cube(a),
        Placement {
            centroid: Vector3::zeros(),
            rotation: UnitQuaternion::identity(),
        },
        0,
    );
    let expected = DT_SAFETY * limit / (2.0_f64.sqrt() * 2.0);
    let reported = s.critical_dt();
    assert!(
        (reported - expected).abs() <= 1e-12 * expected,
        "reported {reported:e}, expected {expected:e}"
    );
}

/// 60 random-hull stones (36–56 triangles, nothing we designed) dropped into a box with Cundall damping
/// 0.3 and stepped 1e5 times at the reported critical step: an unstable step pumps energy in
/// exponentially, so the mechanical energy KE + Σ m g z, which damping and the stored elastic energy can
/// only lower, must never exceed its value at release (plus 1e-12 relative for round-off), and the
/// stones must stay in the box.
#[test]
fn reported_step_keeps_a_bed_of_random_hulls_bounded_for_1e5_steps() {
    let g = 9.81;
    let mut s = hull_heap(&mut rng(11), 60, 0.12);
    let energy = |s: &Scene| -> f64 {
        s.monitors().kinetic_energy + s.bodies.iter().map(|b| b.mass * g * b.pos.z).sum::<f64>()
    };
    let e0 = energy(&s);
    let dt = s.critical_dt();
    let mut worst = f64::NEG_INFINITY;
    for k in 0..100_000 {
        s.step(dt);
        if k % 100 == 0 {
            worst = worst.max(energy(&s) - e0);
        }
    }
    let m = s.monitors();
    println!(
        "dt {dt:e} s: worst E − E0 {worst:e} J of E0 {e0:e} J; final KE {:e} J, max speed {:e} m/s",
        m.kinetic_energy, m.max_speed
    );
    assert!(worst <= 1e-12 * e0.abs(), "energy grew by {worst:e} J");
    assert!(
        s.bodies
            .iter()
            .all(|b| b.pos.z > 0.0 && b.pos.x > 0.0 && b.pos.x < 0.12)
    );
}
