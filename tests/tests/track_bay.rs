//! The shipped `scenarios/track-bay-quick.toml` end to end with the real `dem-server` and
//! `fem-server` (issue 14, item 6 on the quick bay): a 0.3 m section of a concrete sleeper (half
//! model, y >= 0) in a bay deposited around it at setup — a lower bed, crib ballast up to its top and
//! a shoulder beyond each end — laid, preloaded to 2.5 kN and held.

mod common;

use std::time::Duration;

use common::*;

const G: f64 = 9.81;

/// Weight of the modelled half section (N): the box [-0.15, 0.15] x [0, 0.15] x [0, 0.2] m of
/// concrete at 2400 kg/m^3 (the test checks that the scenario still says so).
const WEIGHT: f64 = 0.3 * 0.15 * 0.2 * 2400.0 * G;

/// On one run of the quick bay:
/// - (b) no stone leaves the bay's container at any step;
/// - (d) after laying, the crib presses on the sleeper's side and the shoulders on its two ends: in
///   the hold (0.075-0.1 s) the side's contact force points into the sleeper (-y) with more than
///   10 N and each end's (x) with more than 5 N. The at-rest earth pressure of the crib, K0·γ·z with
///   K0 ≈ 0.4 and γ ≈ 16 kN/m³ (2700 kg/m³ at a solid fraction of 0.6) over the 0.2 m height, gives
///   ≈ 40 N on the 0.3 m × 0.2 m side and ≈ 20 N on a 0.15 m × 0.2 m end: the bounds are a quarter of
///   those, so that only a part that the stones do not touch fails;
/// - (a) in the hold, once the sleeper has stopped moving (its kinetic energy below 1e-4 J, so that
///   the mass damping takes a negligible share), the ballast's total reaction on the sleeper balances
///   the preload plus the section's weight within 5 % (the bound); the crib's friction on the
///   side is part of that reaction;
/// - no value of any monitor is NaN or infinite.
#[test]
fn quick_track_bay_holds_the_sleeper_with_crib_and_shoulders() {
    let text = shipped_scenario("track-bay-quick.toml");
    for fact in [
        "max = [0.15, 0.15, 0.2]",
        "density = 2400.0 }",
        "traction = [0.0, 0.0, -55555.56]",
        "t_end = 0.05",
        "duration = 0.1 ",
        "contact_force = [\"ymax\", \"xmin\", \"xmax\"]",
    ] {
        assert!(
            text.contains(fact),
            "the quick bay scenario changed: {fact}"
        );
    }
    let r = start_with_files("tbq", &text, &[]).wait(Duration::from_secs(900));
    r.assert_code(0);
    let log = r.read("logs/dem.log");
    assert!(
        log.contains("ballast bay deposited") || log.contains("ballast bed from the cache"),
        "no bay in the DEM's log"
    );
    let csv = r.csv("monitors.csv");
    assert_monitors_finite(&csv);
    let time = csv_column(&csv, "time");
    let outside = csv_column(&csv, "dem.outside");
    assert!(
        outside.iter().all(|&n| n == 0.0),
        "{} stones left the bay",
        outside.iter().fold(0.0f64, |a, &b| a.max(b))
    );
    let (a, b) = (0.075, 0.1);
    let mean = |name: &str| window_mean(&time, &csv_column(&csv, name), a, b);
    let (side, left, right) = (
        mean("fem.ymax_contact_y"),
        mean("fem.xmin_contact_x"),
        mean("fem.xmax_contact_x"),
    );
    println!(
        "hold: crib on the side {side:.1} N (y), shoulders on the ends {left:.1} / {right:.1} N (x)"
    );
    assert!(
        side < -10.0,
        "the crib does not press on the side: {side} N"
    );
    assert!(
        left > 5.0 && right < -5.0,
        "the shoulders do not press on the ends: {left} / {right} N"
    );
    let kinetic = csv_column(&csv, "fem.kinetic");
    let last = kinetic.last().copied().unwrap_or(f64::NAN);
    assert!(
        last < 1e-4,
        "the sleeper still moves at the end: {last:e} J"
    );
    let reaction = mean("dem.fem_fz");
    let load: Vec<f64> = csv_column(&csv, "fem.load_z").iter().map(|l| -l).collect();
    let expected = window_mean(&time, &load, a, b) + WEIGHT;
    println!("hold: reaction {reaction:.1} N, load + weight {expected:.1} N");
    assert!(
        ((reaction - expected) / expected).abs() < 0.05,
        "[{a}, {b}] s: reaction {reaction:.1} N, load + weight {expected:.1} N"
    );
    r.assert_clean();
}
