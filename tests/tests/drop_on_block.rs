//! The shipped `scenarios/drop-on-block.toml` end to end, with the real `dem-server` and
//! `fem-server`: a 5 cm cube (m = 0.325 kg) dropped at 1 m/s onto a clamped concrete block.

mod common;

use common::*;

const STONE_MASS: f64 = 0.05 * 0.05 * 0.05 * 2600.0;
const G: f64 = 9.81;

/// The shipped scenario with [simulation] lines replaced, run next to its stone file.
fn run_drop(tag: &str, replace: &[(&str, &str)]) -> Run {
    let mut text = shipped_scenario("drop-on-block.toml");
    for (from, to) in replace {
        assert!(text.contains(from), "scenario lacks {from:?}");
        text = text.replace(from, to);
    }
    let stone = shipped_scenario("drop-on-block-stone.json");
    let r = start_with_files(tag, &text, &[("drop-on-block-stone.json", stone)])
        .wait(std::time::Duration::from_secs(120));
    r.assert_code(0);
    r
}

/// Impulses over the impact, from the orchestrator's monitors: (stone, block). The stone's is
/// m (v1 - v0) + m g (t1 - t0) between the last step before contact and the first after (speeds
/// from the DEM's `max_speed`, signs known: down before, up after); the block's is the sum of the
/// coupling load the FEM applied, -sum(fext_z) dt.
fn impulses(r: &Run) -> (f64, f64) {
    let csv = r.csv("monitors.csv");
    let (time, contacts) = (csv_column(&csv, "time"), csv_column(&csv, "dem.contacts"));
    let (speed, fz) = (
        csv_column(&csv, "dem.max_speed"),
        csv_column(&csv, "fem.fext_z"),
    );
    let dt = time[1] - time[0];
    let first = contacts
        .iter()
        .position(|&c| c > 0.0)
        .expect("the stone never hit");
    let last = contacts.iter().rposition(|&c| c > 0.0).unwrap();
    assert!(
        last + 1 < contacts.len(),
        "the stone is still in contact at the end"
    );
    let (n0, n1) = (first - 1, last + 1);
    let stone = STONE_MASS * (speed[n1] + speed[n0]) + STONE_MASS * G * (time[n1] - time[n0]);
    let block = -fz.iter().sum::<f64>() * dt;
    (stone, block)
}

/// Serial scheme, no local damping (Cundall damping is a non-physical force on the stone that the
/// block never feels, so it must be off for a momentum balance): the impulse the stone loses
/// equals the impulse the block receives. The two solvers exchange the same force values every
/// step, so the balance is exact up to the half-step offset of the leap-frog speeds against the
/// gravity term (m g dt / J ~ 1e-4); the 0.5 % bound is met with a wide margin.
#[test]
fn impulse_lost_by_the_stone_is_received_by_the_block() {
    let r = run_drop("dob-impulse", &[("duration = 0.15 ", "duration = 0.03 ")]);
    let (stone, block) = impulses(&r);
    assert!(
        block > 0.3,
        "impulse {block} N s is too small for a 0.325 kg stone at 1 m/s"
    );
    assert!(
        ((stone - block) / block).abs() < 5e-3,
        "stone {stone} N s, block {block} N s"
    );
    r.assert_clean();
}

/// At rest (after 0.2 s: the bounce is damped by the contact's restitution and the block's mass
/// damping), the block's base reaction equals the stone's weight within 0.5 % (the bound;
/// the remaining difference is the decaying vibration of stone and block).
#[test]
fn base_reaction_equals_the_stone_weight_at_rest() {
    let r = run_drop("dob-rest", &[("duration = 0.15 ", "duration = 0.2 ")]);
    let rz = csv_column(&r.csv("fem/fem_history.csv"), "zmin_rz");
    let weight = STONE_MASS * G;
    let last = *rz.last().unwrap();
    assert!(
        ((last - weight) / weight).abs() < 5e-3,
        "reaction {last} N, weight {weight} N"
    );
    r.assert_clean();
}

/// Parallel (Jacobi) against serial: the FEM sees each force one step late, which shifts the
/// force history by dt. Over a contact of duration T_c the received impulse then differs by
/// O(dt / T_c); with T_c = pi sqrt(m / (k_n a^2)) = 0.36 ms and dt = 7.3 us that is 2 %, and the
/// test allows 2 dt / T_c.
#[test]
fn serial_and_parallel_schemes_agree_within_the_lag() {
    let s = run_drop("dob-serial", &[("duration = 0.15 ", "duration = 0.03 ")]);
    let p = run_drop(
        "dob-parallel",
        &[(
            "duration = 0.15 ",
            "duration = 0.03\nscheme = \"parallel\" ",
        )],
    );
    let (_, js) = impulses(&s);
    let (_, jp) = impulses(&p);
    let dt = {
        let t = csv_column(&s.csv("monitors.csv"), "time");
        t[1] - t[0]
    };
    let tc = std::f64::consts::PI * (STONE_MASS / (1e10 * 0.05 * 0.05)).sqrt();
    assert!(
        ((jp - js) / js).abs() < 2.0 * dt / tc,
        "serial {js} N s, parallel {jp} N s"
    );
}

/// A key the DEM does not know is refused by `orchestrator check`, naming it; a missing stones
/// file stops `orchestrator run` at the DEM's setup with exit code 2, naming the file.
#[test]
fn bad_dem_configuration_is_reported() {
    let text = shipped_scenario("drop-on-block.toml").replace("damping = 0.0 ", "dampnig = 0.0 ");
    let (code, _, stderr) = check_with_files(&text, &[]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("dem: ") && stderr.contains("dampnig"),
        "{stderr}"
    );

    let r = start_with_files("dob-nostones", &shipped_scenario("drop-on-block.toml"), &[])
        .wait(std::time::Duration::from_secs(60));
    r.assert_code(2);
    r.assert_message(&[
        "dem participant failed during setup",
        "drop-on-block-stone.json",
    ]);
    r.assert_clean();
}
