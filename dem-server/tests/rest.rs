//! Coming to rest: a loose heap of stones we did not design, dropped into a box, settles under Cundall
//! damping and stays where it settled.

mod common;
use common::hull_heap;
use dem::Scene;
use nalgebra::Vector3;
use rand::SeedableRng;

/// 200 random hulls (20–30 points on ellipsoids 1 : 0.8 : 0.6 of length 31.5–50 mm), dropped from a
/// lattice up to 0.4 m high into an open 0.25 m × 0.25 m box (kn = 1e10 N/m³, ks/kn = 1e-4, friction
/// 0.6 rad, density 2700, Cundall damping 0.3) at the reported critical step. Within 1.5 s they must be
/// at rest — fastest stone below 0.01 m/s and kinetic energy below 1e-4 J, the bed's rest criterion (a
/// 40 mm stone at 0.01 m/s has 4e-6 J; 1e-4 J is the whole bed moving at about that speed) — and stay
/// at rest by that criterion for the next 0.2 s, no stone moving by more than 1e-5 m in that time (the
/// issue's creep bound: a quarter of a percent of the smallest stone). Before the contacts resisted
/// twisting, stones lying on a face kept turning about its normal, and stones held by two contacts about
/// the line through them, by 2.1e-5 m in 0.2 s: a point force has no moment about those axes, and
/// Cundall's damping cannot stop a motion that meets no force.
#[test]
fn heap_of_random_hulls_comes_to_rest_within_1_5_s_and_stays() {
    let mut s = hull_heap(&mut rand_pcg::Pcg64::seed_from_u64(2026), 200, 0.25);
    let dt = s.critical_dt();
    let rest = |s: &Scene| {
        let m = s.monitors();
        m.max_speed < 0.01 && m.kinetic_energy < 1e-4
    };
    // The time from which on the bed stayed at rest (the stones start at rest on the lattice).
    let mut at_rest = None;
    for _ in 0..cosim_timestep::steps_in(1.5, dt) {
        s.step(dt);
        match (rest(&s), at_rest) {
            (true, None) => at_rest = Some(s.time),
            (false, _) => at_rest = None,
            _ => {}
        }
    }
    let m = s.monitors();
    println!(
        "dt {dt:e} s; first at rest at {at_rest:?} s; at 1.5 s: KE {:e} J, max speed {:e} m/s, {} contacts",
        m.kinetic_energy, m.max_speed, m.n_contacts
    );
    assert!(rest(&s));
    let before: Vec<Vector3<f64>> = s.bodies.iter().map(|b| b.pos).collect();
    for _ in 0..cosim_timestep::steps_in(0.2, dt) {
        s.step(dt);
        assert!(rest(&s), "moving again at {} s", s.time);
    }
    let creep = s
        .bodies
        .iter()
        .zip(&before)
        .map(|(b, p)| (b.pos - p).norm())
        .fold(0.0, f64::max);
    println!("largest displacement over the next 0.2 s: {creep:e} m");
    assert!(creep <= 1e-5, "a stone crept by {creep:e} m in 0.2 s");
}
