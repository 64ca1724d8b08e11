//! The shipped `scenarios/track-bay-quick.toml` end to end with the real `dem-server` and
//! `fem-server` (issue 14, item 6 on the quick bay): a 0.3 m section of a concrete sleeper (half
//! model, y >= 0) in a bay deposited around it at setup — a lower bed, crib ballast up to its top and
//! a shoulder beyond each end — laid, preloaded to 2.5 kN and held; and
//! `scenarios/track-bay-push-quick.toml`, the same section on the same bay pushed along its length.

mod common;

use std::sync::Mutex;
use std::time::Duration;

use common::*;

const G: f64 = 9.81;

/// Weight of the modelled half section (N): the box [-0.15, 0.15] x [0, 0.15] x [0, 0.2] m of
/// concrete at 2400 kg/m^3 (the test checks that the scenario still says so).
const WEIGHT: f64 = 0.3 * 0.15 * 0.2 * 2400.0 * G;

/// The FEM's mass damping C = ALPHA·M (1/s; the test checks that the scenario still says so).
const ALPHA: f64 = 150.0;

/// The two scenarios share one bay (the same cache key): the second test waits for the first, so
/// that the bay is deposited once and taken from the cache after.
static ONE_BAY_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Runs the shipped scenario `file` (after checking that it still says each of `facts`, which the test's
/// bounds rest on), one bay at a time, and checks the run's common ground: exit 0, every monitor finite,
/// (b) no stone out of the bay at any step, (e) a freshly deposited bay filled to the sleeper's top.
/// Returns the run and its monitors.
fn run_bay(file: &str, tag: &str, facts: &[&str]) -> (Run, CsvTable) {
    let text = shipped_scenario(file);
    for fact in facts {
        assert!(text.contains(fact), "{file} changed: {fact}");
    }
    let r = {
        let _bay = ONE_BAY_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
        start_with_files(tag, &text, &[]).wait(Duration::from_secs(900))
    };
    r.assert_code(0);
    let csv = r.csv("monitors.csv");
    assert_monitors_finite(&csv);
    let outside = csv_column(&csv, "dem.outside");
    assert!(
        outside.iter().all(|&n| n == 0.0),
        "{} stones left the bay",
        outside.iter().fold(0.0f64, |a, &b| a.max(b))
    );
    let log = r.read("logs/dem.log");
    if let Some(line) = log.lines().find(|l| l.contains("ballast bay deposited")) {
        assert_bay_filled(line);
    }
    (r, csv)
}

/// (e) On the run that deposits the bay (the other takes it from the cache): the crib and the shoulders'
/// tops are filled to the sleeper's top. The DEM logs the bay's surface once its slopes stand free: the
/// median over columns about a stone wide of the highest stone vertex. Levelled at the top (no stone
/// centroid above it), a full column's highest vertex lies within about half a stone of it, so the bound
/// is half the largest sieve size (63 mm) below the top; the single-lift deposition this replaced filled
/// the crib to 0.08 m of the section's 0.20 m and fails it.
fn assert_bay_filled(line: &str) {
    let field = |key: &str| -> f64 {
        let at = line
            .find(&format!(" {key}="))
            .unwrap_or_else(|| panic!("no {key} in: {line}"));
        let rest = &line[at + key.len() + 2..];
        let end = rest.find(' ').unwrap_or(rest.len());
        rest[..end]
            .parse()
            .unwrap_or_else(|e| panic!("{key} in {line}: {e}"))
    };
    let (surface, top) = (field("surface"), field("top"));
    println!("bay: surface {surface:.3} m, sleeper top {top:.3} m");
    assert!(
        surface > top - 0.0315 && surface < top + 0.0315,
        "the bay is not filled to the sleeper's top: surface {surface:.3} m, top {top:.3} m"
    );
}

/// On one run of the quick bay:
/// - (f) during laying the ballast carries the section with its weight (see below);
/// - (b) no stone leaves the bay's container at any step;
/// - (d) after laying, the crib presses on the sleeper's side and the shoulders on its two ends: in
///   the hold (0.075-0.1 s) the side's contact force points into the sleeper (-y) with more than
///   10 N and each end's (x) with more than 5 N. The at-rest earth pressure of the crib, K0·γ·z with
///   K0 ≈ 0.4 and γ ≈ 16 kN/m³ (2700 kg/m³ at a solid fraction of 0.6) over the 0.2 m height, gives
///   ≈ 40 N on the 0.3 m × 0.2 m side and ≈ 20 N on a 0.15 m × 0.2 m end: the bounds are a quarter of
///   those, so that only a part that the stones do not touch fails;
/// - (a) in the hold, with the sleeper still enough that its mass damping and inertia take less than
///   1 % of the balance (from its fastest speed in the window), the ballast's total reaction on the
///   sleeper balances the preload plus the section's weight within 5 % (the bound); the crib's
///   friction on the side is part of that reaction;
/// - no value of any monitor is NaN or infinite.
#[test]
fn quick_track_bay_holds_the_sleeper_with_crib_and_shoulders() {
    let (r, csv) = run_bay(
        "track-bay-quick.toml",
        "tbq",
        &[
            "max = [0.15, 0.15, 0.2]",
            "density = 2400.0 }",
            "traction = [0.0, 0.0, -55555.56]",
            "t_end = 0.05",
            "duration = 0.1 ",
            "damping = 150.0 ",
            "contact_force = [\"ymax\", \"xmin\", \"xmax\"]",
        ],
    );
    let log = r.read("logs/dem.log");
    assert!(
        log.contains("ballast bay deposited") || log.contains("ballast bed from the cache"),
        "no bay in the DEM's log"
    );
    let time = csv_column(&csv, "time");
    // (f) The bay is handed over carrying the section with its weight, as a sleeper laid on a bed: during
    // laying (0.01-0.03 s, after the first windows in which the FEM section, undeformed at t = 0,
    // settles elastically under its weight) the ballast's reaction balances the weight within 5 %, the
    // bound of (a). Held fixed while the bay was deposited, the section was pressed up with 3 times its
    // weight (627 N against 212 N: the layers settled density-scaled springing back) and thrown off.
    let laid = window_mean(&time, &csv_column(&csv, "dem.fem_fz"), 0.01, 0.03);
    println!("laying: reaction {laid:.1} N, weight {WEIGHT:.1} N");
    assert!(
        ((laid - WEIGHT) / WEIGHT).abs() < 0.05,
        "[0.01, 0.03] s: reaction {laid:.1} N on the section laid under its weight {WEIGHT:.1} N"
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
    let reaction = mean("dem.fem_fz");
    let load: Vec<f64> = csv_column(&csv, "fem.load_z").iter().map(|l| -l).collect();
    let expected = window_mean(&time, &load, a, b) + WEIGHT;
    // The sleeper is held still enough that the forces the balance leaves out stay small: the mass
    // damping alpha·M·v and the window's mean inertia, at most M·v/(b − a), from its fastest speed v in
    // the window (its kinetic energy is M·v²/2) must stay below 1 % of load + weight, a fifth of the
    // balance's 5 %.
    let mass = WEIGHT / G;
    let kinetic = csv_column(&csv, "fem.kinetic");
    let k_max = time
        .iter()
        .zip(&kinetic)
        .filter(|(t, _)| (a..=b).contains(*t))
        .fold(0.0f64, |m, (_, &k)| m.max(k));
    let v_max = (2.0 * k_max / mass).sqrt();
    let left_out = mass * v_max * (ALPHA + 1.0 / (b - a));
    println!(
        "hold: fastest sleeper speed {v_max:.2e} m/s, damping + inertia up to {left_out:.1} N"
    );
    assert!(
        left_out < 0.01 * expected,
        "the sleeper still moves in the hold: {v_max:e} m/s, {left_out:.1} N left out of the balance"
    );
    println!("hold: reaction {reaction:.1} N, load + weight {expected:.1} N");
    assert!(
        ((reaction - expected) / expected).abs() < 0.05,
        "[{a}, {b}] s: reaction {reaction:.1} N, load + weight {expected:.1} N"
    );
    r.assert_clean();
}

/// On one run of the quick push (item 6 (b), (c)): the section, laid under its own weight, pushed
/// along +x by its top's prescribed displacement at 25 mm/s to 5 mm:
/// - (b) no stone leaves the bay at any step;
/// - (c) the resistance (the ballast's x force on the section, in 0.2 mm bins of the push, the laying
///   left out) rises from bin to bin up to its peak — each bin's mean above the one before. Over a
///   0.2 mm bin (about 470 samples) the mean's own scatter is ~0.2 N against rises of 5-30 N in this
///   bed, so a dip is a softening of the bed, not noise;
/// - (c) in every bin where the resistance exceeds a tenth of its peak, the base's (zmin), the crib's
///   and the shoulders' (xmin, xmax) shares add up to the whole within 1 % (the bound): the
///   shares are the FEM's split of the same nodal forces the DEM sums, so a miss is a part of the
///   surface counted twice or not at all. The crib's share is its force on the side (ymax) and on the
///   top (zmax): filled to the sleeper's top, the crib's uppermost stones lie over the top's edges
///   (1-3 % of the resistance measured), and no other stone reaches the top;
/// - the summary reports the resistance at 2 mm and the peak, and a resistance at 2 mm between the
///   section's sliding friction on a frictionless bed (zero) and its weight times tan 35° plus the
///   passive resistance of the shoulder: here only that it is positive and below 5 kN (a run whose
///   forces are off by orders of magnitude fails);
/// - no value of any monitor is NaN or infinite.
#[test]
fn quick_track_bay_push_rises_to_its_peak_and_its_shares_add_up() {
    let (r, csv) = run_bay(
        "track-bay-push-quick.toml",
        "tbp",
        &[
            "value = [0.005, 0.0, 0.0]",
            "t_start = 0.03, t_end = 0.23",
            "force_scale = -2.0",
            "parts = [\"fem.zmin_contact_x\", \"fem.ymax_contact_x\", \"fem.xmin_contact_x\", \"fem.xmax_contact_x\", \"fem.zmax_contact_x\"]",
        ],
    );
    let time = csv_column(&csv, "time");
    let from = time.partition_point(|&t| t < 0.03);
    let col = |name: &str| csv_column(&csv, name)[from..].to_vec();
    let (u, total) = (col("fem.zmax_ux"), col("dem.fem_fx"));
    let parts: Vec<Vec<f64>> = ["zmin", "ymax", "zmax", "xmin", "xmax"]
        .iter()
        .map(|p| col(&format!("fem.{p}_contact_x")))
        .collect();
    // Bin means of the whole-width resistance -2 fx and of the sum of the parts.
    let bin = 2e-4;
    let nbins = (u.iter().fold(0.0f64, |a, &b| a.max(b)) / bin).floor() as usize;
    let mut sums = vec![(0.0, 0.0, 0.0); nbins];
    for i in 0..u.len() {
        let k = (u[i] / bin).floor();
        if k >= 0.0 && (k as usize) < nbins {
            let s = &mut sums[k as usize];
            s.0 += -2.0 * total[i];
            s.1 += -2.0 * parts.iter().map(|p| p[i]).sum::<f64>();
            s.2 += 1.0;
        }
    }
    let force: Vec<f64> = sums.iter().map(|s| s.0 / s.2).collect();
    let shares: Vec<f64> = sums.iter().map(|s| s.1 / s.2).collect();
    let peak = (0..nbins)
        .max_by(|&a, &b| force[a].total_cmp(&force[b]))
        .expect("the push has no bins");
    println!(
        "push: resistance per 0.2 mm {:?} N, peak {:.1} N in bin {peak}",
        force.iter().map(|f| f.round()).collect::<Vec<_>>(),
        force[peak]
    );
    for k in 1..=peak {
        assert!(
            force[k] > force[k - 1],
            "the resistance falls before its peak: {:.1} N at {:.1} mm after {:.1} N",
            force[k],
            (k as f64 + 0.5) * bin * 1e3,
            force[k - 1]
        );
    }
    for k in (0..nbins).filter(|&k| force[k] > 0.1 * force[peak]) {
        assert!(
            (shares[k] - force[k]).abs() <= 0.01 * force[k],
            "at {:.1} mm the parts carry {:.1} N of {:.1} N",
            (k as f64 + 0.5) * bin * 1e3,
            shares[k],
            force[k]
        );
    }
    let summary = r.read("summary.txt");
    let at2 = summary_value(&summary, "push.at_2.0mm.force_N");
    let peak_n = summary_value(&summary, "push.peak.force_N");
    assert!(at2 > 0.0 && at2 < 5e3 && peak_n >= at2, "{summary}");
    assert!(r.out.join("lateral-resistance.png").exists());
    r.assert_clean();
}
