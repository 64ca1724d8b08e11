//! The shipped quick ballast–sleeper scenario (`scenarios/ballast-sleeper-quick.toml`) with OOFEM
//! (`plugins/oofem`) in the FEM seat: the one-line swap of `scenarios/README.md` ("Other FEM
//! participants"). It needs what the OOFEM participant took over from our FEM for it: a generated
//! `box` mesh (through `fem-server mesh`), surface loads with ramp and haversine time functions,
//! and the `load_x/y/z` monitors that the scenario's `[cycles]` and `[[plot]]` tables read.

mod common;

use std::time::Duration;

use common::*;

fn plugin() -> String {
    repo_path("plugins/oofem/oofem-participant")
}

/// A TOML number (integers too).
fn as_num(v: &toml::Value) -> f64 {
    match v {
        toml::Value::Float(x) => *x,
        toml::Value::Integer(i) => *i as f64,
        v => panic!("not a number: {v}"),
    }
}

/// The number `key` of a TOML table.
fn num(t: &toml::Value, key: &str) -> f64 {
    as_num(&t[key])
}

/// The scenario's time function `f` at t: the formulas of `fem-server/src/timefn.rs` for the
/// two types the scenario uses (ramp, haversine), written out here as the test's reference.
fn eval(f: &toml::Value, t: f64) -> f64 {
    let get = |k: &str, default: f64| f.get(k).map_or(default, |_| num(f, k));
    match f["type"].as_str().unwrap() {
        "ramp" => {
            let (t0, t1) = (get("t_start", 0.0), num(f, "t_end"));
            get("value", 1.0) * ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
        }
        "haversine" => {
            let d = num(f, "duration");
            let (p, count) = (get("period", d), get("count", f64::INFINITY));
            let s = t - get("t_start", 0.0);
            let k = (s / p).floor();
            let tau = s - k * p;
            if s < 0.0 || k >= count || tau >= d {
                0.0
            } else {
                get("amplitude", 1.0) * (std::f64::consts::PI * tau / d).sin().powi(2)
            }
        }
        other => panic!("the quick scenario uses a {other} function; extend the test"),
    }
}

/// The quick scenario runs to its end with OOFEM in the FEM seat (its full duration: about
/// 3 minutes on 2 cores, OOFEM's step of the 432-tet box costing ~1.5 ms): exit 0, no monitor
/// is NaN or infinite, no stone leaves the box, the sleeper settles downward (its top is lower
/// at the first pulse than when the preload starts, and lower at the end than at the first
/// pulse, each by more than 0.1 mm, as `ballast_sleeper.rs` checks with our FEM), the cycle
/// report has its two pulses, the generated mesh is in the FEM's output folder, and nothing is
/// left behind. The times are read from the scenario, which is being tuned.
///
/// The applied load `fem.load_z` is checked against the scenario's surface loads on `zmax`
/// (area (max - min) in x times y of the box, tractions times their functions at the row's
/// time t_{n+1}): the same f64 operations in another order, so 1e-9 of the peak load is far
/// above round-off and far below any error of timing (one step of 4.5e-6 s late is up to
/// ~3e-4 of the peak on the pulses, pi dt / duration) or lumping (a missing triangle is 1/36 of
/// the load).
#[test]
fn quick_ballast_sleeper_runs_with_oofem() {
    let text = shipped_scenario("ballast-sleeper-quick.toml");
    let doc: toml::Table = text.parse().expect("the quick scenario is TOML");
    let fem = &doc["fem"];
    assert_eq!(fem["mesh"]["kind"].as_str(), Some("box"));
    let (lo, hi) = (
        fem["mesh"]["min"].as_array().unwrap(),
        fem["mesh"]["max"].as_array().unwrap(),
    );
    let side = |k: usize| as_num(&hi[k]) - as_num(&lo[k]);
    let area = side(0) * side(1);
    let loads = fem["surface_loads"].as_array().expect("surface_loads");
    let mut ramp_start = None;
    let mut pulse_start = None;
    for l in loads {
        assert_eq!(l["surface"].as_str(), Some("zmax"));
        let f = &l["function"];
        match f["type"].as_str() {
            Some("ramp") => ramp_start = Some(num(f, "t_start")),
            Some("haversine") => pulse_start = Some(num(f, "t_start")),
            _ => {}
        }
    }
    let (ramp_start, pulse_start) = (
        ramp_start.expect("a ramped preload"),
        pulse_start.expect("haversine pulses"),
    );
    let duration = num(&doc["simulation"], "duration");
    let expected = |t: f64| -> f64 {
        loads
            .iter()
            .map(|l| as_num(&l["traction"][2]) * eval(&l["function"], t) * area)
            .sum()
    };

    let text = text.replacen(
        "[fem]\n",
        &format!("[fem]\ncommand = [\"{}\"]\n", plugin()),
        1,
    );
    let r = start_with_files("bsq-oofem", &text, &[]).wait(Duration::from_secs(1200));
    r.assert_code(0);
    eprintln!("quick ballast-sleeper with OOFEM: {:?}", r.elapsed);
    let csv = r.csv("monitors.csv");
    assert_monitors_finite(&csv);
    let outside = csv_column(&csv, "dem.outside");
    assert!(
        outside.iter().all(|&n| n == 0.0),
        "{} stones left the box",
        outside.iter().fold(0.0f64, |a, &b| a.max(b))
    );
    let time = csv_column(&csv, "time");
    let uz = csv_column(&csv, "fem.zmax_uz");
    let at = |t: f64| uz[time.iter().rposition(|&s| s <= t).unwrap()];
    let (laid, preloaded, end) = (at(ramp_start), at(pulse_start), at(duration));
    eprintln!("zmax u_z: laid {laid:e} m, preloaded {preloaded:e} m, end {end:e} m");
    assert!(
        laid < 0.0 && preloaded < laid - 1e-4 && end < preloaded - 1e-4,
        "settlement not downward: u_z {laid} m laid, {preloaded} m preloaded, {end} m at the end"
    );

    let load = csv_column(&csv, "fem.load_z");
    let peak = load.iter().fold(0.0f64, |a, l| a.max(l.abs()));
    assert!(peak > 0.0, "no applied load");
    for (t, l) in time.iter().zip(&load) {
        assert!(
            (l - expected(*t)).abs() <= 1e-9 * peak,
            "t = {t} s: load_z {l} N, expected {} N",
            expected(*t)
        );
    }

    let cycles = r.read("cycles.csv");
    assert_eq!(cycles.lines().count(), 3, "cycles.csv:\n{cycles}");
    assert!(r.read("summary.txt").contains("cycles_completed = 2"));
    assert!(
        r.read("fem/mesh.msh").starts_with("$MeshFormat\n2.2 0 8\n"),
        "the generated mesh is not in the FEM's output folder"
    );
    r.assert_clean();
}
