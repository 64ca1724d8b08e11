//! End-to-end tests of YADE 2023.02a in the DEM seat (`plugins/yade`, on the Python kit), in
//! real orchestrator runs against our FEM and OOFEM, and against our DEM in the same seat. The
//! first test to run installs YADE with apt-get where it is missing (as root, as CI runs) and
//! creates the participant's environment, through the launcher, as a user's first run does.
//!
//! drop-on-block: a 5 cm cube (0.325 kg) dropped face-down at 1 m/s from 5 mm onto a 20 cm block
//! clamped at its base; it hits at about 4.9 ms, leaves again at about 5.3 ms.

mod common;

use std::time::Duration;

use common::*;

const STONE_MASS: f64 = 2600.0 * 0.05 * 0.05 * 0.05;
const G: f64 = 9.81;

/// Installs YADE and creates the participant's environment once per test process, through the
/// launcher's `--check` on the shipped YADE scenario.
fn ensure_yade() {
    prepare_once(
        "installing YADE or the participant's environment",
        &repo_path("plugins/yade/yade-participant"),
        &[
            "--role",
            "dem",
            "--config",
            &repo_path("scenarios/drop-on-block-yade.toml"),
            "--check",
        ],
    );
}

/// A shipped scenario's text with its `duration` replaced, its relative paths made absolute (the
/// test writes it elsewhere), and `edit` applied.
fn shipped(name: &str, duration: &str, edit: impl Fn(String) -> String) -> String {
    let text = shipped_scenario(name)
        .replace("duration = 0.15 ", &format!("duration = {duration} "))
        .replace("\"../plugins/", &format!("\"{}/", repo_path("plugins")))
        .replace(
            "stones_file = \"drop-on-block-stone.json\"",
            &format!(
                "stones_file = \"{}\"",
                repo_path("scenarios/drop-on-block-stone.json")
            ),
        )
        .replace(
            "path = \"drop-on-block-block.msh\"",
            &format!(
                "path = \"{}\"",
                repo_path("scenarios/drop-on-block-block.msh")
            ),
        );
    edit(text)
}

/// The steps (row indices) of the first contact: from the first row with a force on the FEM to
/// the last row of that contact whose |force| exceeds 1 % of its peak; and the peak (N).
fn first_contact(fz: &[f64]) -> (usize, usize, f64) {
    let start = fz.iter().position(|&f| f != 0.0).expect("no contact");
    let mut end = start;
    while end + 1 < fz.len() && fz[end + 1] != 0.0 && fz[end + 1].abs() > 1e-9 {
        end += 1;
    }
    let peak = fz[start..=end].iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let last = (start..=end)
        .rev()
        .find(|&i| fz[i].abs() > 0.01 * peak)
        .unwrap();
    (start, last, peak)
}

/// With YADE in the DEM seat and no damping on the stone (drop-on-block's `damping = 0`), the
/// impulse the FEM received over the run (the sum of `fem.fext_z` times dt) equals the momentum
/// the stone gave up to the contact, -(p_z(T) - p_z(0) - m g T), from YADE's own momentum of the
/// stone. The plugin hands the FEM exactly the negative of every contact force it leaves on the
/// stone (YADE's normal force plus the plugin's dashpot and shear), and YADE's leap-frog changes
/// the momentum by exactly F dt, so the two sums differ by round-off: bound 1e-9 of the impulse.
#[test]
fn yade_gives_the_fem_the_impulse_the_stone_loses() {
    ensure_yade();
    let text = shipped("drop-on-block-yade.toml", "0.0075", |t| t);
    let r = start_with_files("yade-impulse", &text, &[]).wait(Duration::from_secs(300));
    r.assert_code(0);
    r.assert_clean();
    let m = r.csv("monitors.csv");
    let dt = csv_column(&m, "time")[0];
    assert_impulse_balance(&m, dt, STONE_MASS, -1.0, -G, 0.2);
}

/// The cube set down on the block (1 µm above it, at rest) with Cundall damping 0.3 and a
/// heavily damped block (alpha = 3000 1/s: its oscillation decays as exp(-1500 t), to 1e-9 in
/// 15 ms): at rest, the reaction at the clamped base (our FEM's `zmin_rz`) equals the stone's
/// weight m g. Static equilibrium makes them equal; what remains at 20 ms is the decaying motion,
/// far below the bound of 0.5 %.
#[test]
fn yade_base_reaction_at_rest_equals_the_stone_weight() {
    ensure_yade();
    let stone = shipped_scenario("drop-on-block-stone.json")
        .replace("[0.1, 0.1, 0.23]", "[0.1, 0.1, 0.225001]")
        .replace("[0.0, 0.0, -1.0]", "[0.0, 0.0, 0.0]");
    let text = shipped("drop-on-block-yade.toml", "0.02", |t| {
        t.replace(
            &format!(
                "stones_file = \"{}\"",
                repo_path("scenarios/drop-on-block-stone.json")
            ),
            "stones_file = \"stone.json\"",
        )
        .replace(
            "damping = 0.0            # Cundall",
            "damping = 0.3            # Cundall",
        )
        .replace("damping = 100.0", "damping = 3000.0")
        .replace("output_interval = 500", "output_interval = 100")
    });
    let r = start_with_files("yade-rest", &text, &[("stone.json", stone)])
        .wait(Duration::from_secs(600));
    r.assert_code(0);
    r.assert_clean();
    let h = r.csv("fem/fem_history.csv");
    let rz = csv_column(&h, "zmin_rz");
    let last = rz[rz.len() - 1];
    let weight = STONE_MASS * G;
    eprintln!("base reaction {last} N, weight {weight} N");
    assert!(
        (last - weight).abs() <= 5e-3 * weight,
        "base reaction {last} N, weight {weight} N"
    );
}

/// YADE against our DEM in the DEM seat, on drop-on-block with our FEM (same dt, 7.5 ms: the
/// impact and the rebound). Our law is the plugin's per-contact law on YADE's geometry (V, its
/// centroid and normal from CGAL's dual-space hull, against our clipper's), so they differ by
/// what YADE's geometry does differently:
/// - YADE misses overlaps thinner than about 10 µm for a few steps as they start or end: at
///   1 m/s that is 10 µs, under 2 steps of 7.3 µs. Time of impact and the end of the contact
///   (the last step above 1 % of the peak) agree within 2 steps.
/// - On a contact's first step YADE's volume can be off by up to 8 %, and its normal tilts by up
///   to 0.6° where a contact straddles a triangle edge (cos 0.6° = 1 - 5e-5): the peak contact
///   force (one step's impulse is 2 % of the contact's) within 1 %.
/// - The rebound speed, the impulse over the whole contact divided by the mass, within 1 %.
///
/// Measured: the same step of impact and of the end, peak within 4e-9, rebound speed within 1e-5.
#[test]
fn yade_against_our_dem_on_drop_on_block() {
    ensure_yade();
    let y = start_with_files(
        "yade-vs-y",
        &shipped("drop-on-block-yade.toml", "0.0075", |t| t),
        &[],
    )
    .wait(Duration::from_secs(300));
    y.assert_code(0);
    let o = start_with_files(
        "yade-vs-o",
        &shipped("drop-on-block.toml", "0.0075", |t| t),
        &[],
    )
    .wait(Duration::from_secs(60));
    o.assert_code(0);
    let (my, mo) = (y.csv("monitors.csv"), o.csv("monitors.csv"));
    let (fy, fo) = (csv_column(&my, "dem.fem_fz"), csv_column(&mo, "dem.fem_fz"));
    let (sy, ey, py) = first_contact(&fy);
    let (so, eo, po) = first_contact(&fo);
    assert!(
        sy.abs_diff(so) <= 2,
        "impact at step {sy} (YADE), {so} (ours)"
    );
    assert!(
        ey.abs_diff(eo) <= 2,
        "contact ends at step {ey} (YADE), {eo} (ours)"
    );
    assert!(
        (py - po).abs() <= 0.01 * po,
        "peak force {py} N (YADE), {po} N (ours)"
    );
    let rebound = |m: &CsvTable, end: usize| csv_column(m, "dem.max_speed")[end + 1];
    let (ry, ro) = (rebound(&my, ey), rebound(&mo, eo));
    assert!(ro > 0.1, "no rebound: {ro} m/s");
    assert!(
        (ry - ro).abs() <= 0.01 * ro,
        "rebound {ry} m/s (YADE), {ro} m/s (ours)"
    );
    eprintln!(
        "impact step {sy}/{so}, end {ey}/{eo}, peak {py}/{po} N, rebound {ry}/{ro} m/s (YADE/ours)"
    );
}

/// The original pair as separate processes, YADE and OOFEM (scenarios/drop-on-block-yade-oofem.toml),
/// runs through the impact to the end and shuts down cleanly: exit 0, every participant stopped,
/// nothing left behind; the block received the stone's force.
#[test]
fn yade_with_oofem_runs_to_the_end_and_stops_cleanly() {
    ensure_yade();
    let text = shipped("drop-on-block-yade-oofem.toml", "0.006", |t| t);
    let r = start_with_files("yade-oofem", &text, &[]).wait(Duration::from_secs(600));
    r.assert_code(0);
    r.assert_clean();
    let fz = csv_column(&r.csv("monitors.csv"), "fem.fext_z");
    assert!(
        fz.iter().any(|&f| f < -1000.0),
        "no impact on the OOFEM block"
    );
}

/// Keys of our `[dem]` table that YADE cannot honour are refused by `orchestrator check`, naming
/// the file, the line and the key; so are unknown keys, and a restitution with YADE's shipped law.
#[test]
fn yade_refuses_bad_and_unsupported_dem_keys_by_name() {
    ensure_yade();
    let base = shipped("drop-on-block-yade.toml", "0.001", |t| t);
    let cases = [
        ("margin = 0.001", "dem.margin: a broad-phase margin"),
        (
            "deposition = { duration = 0.1 }",
            "dem.deposition: our deposition",
        ),
        ("frobnicate = 1", "dem.frobnicate: unknown key"),
        (
            "law = \"yade\"",
            "dem.materials[0].restitution: normal damping is not part of YADE's shipped",
        ),
        (
            "law = \"exact\"",
            "dem.law: must be \"per-contact\" or \"yade\"",
        ),
    ];
    for (line, want) in cases {
        let text = base.replace("damping = 0.0 ", &format!("{line}\ndamping = 0.0 "));
        let (code, _, stderr) = check_with_files(&text, &[]);
        assert_eq!(code, Some(2), "{line}: {stderr}");
        assert!(
            stderr.contains("scenario.toml:") && stderr.contains(want),
            "{line}: {stderr}"
        );
    }
}

/// YADE's process dying mid-run (`crash_at`: it aborts in window 50, as a segfault in YADE would
/// end it) stops the run with exit 4 naming the DEM and the step; the FEM is stopped and nothing
/// is left behind.
#[test]
fn a_yade_crash_mid_run_is_reported_naming_the_dem() {
    ensure_yade();
    let text = shipped("drop-on-block-yade.toml", "0.003", |t| {
        t.replace("damping = 0.0 ", "crash_at = 50\ndamping = 0.0 ")
    });
    let r = start_with_files("yade-crash", &text, &[]).wait(Duration::from_secs(300));
    r.assert_code(4);
    r.assert_message(&["dem participant was killed by signal 6", "at step 50"]);
    r.assert_clean();
}
