//! Bad input through `orchestrator check` (which runs each participant's `--check`): every error
//! names the file and the place (key, line, element or stone) and exits with code 2, before any
//! shared memory or run folder is made. Then bad input only a run meets (a step count, a dt, a bed
//! that cannot reach the mesh): refused with code 2 or warned about, naming the file and key,
//! with the run folder left valid.

mod common;

use common::*;

/// drop-on-block with the block from its Gmsh file, and edits applied.
fn scenario_with(edits: &[(&str, &str)]) -> String {
    let mut s = shipped_scenario("drop-on-block-oofem.toml")
        .replace("command = [\"../plugins/oofem/oofem-participant\"]\n", "");
    for (from, to) in edits {
        assert!(s.contains(from), "scenario lacks {from:?}");
        s = s.replace(from, to);
    }
    s
}

fn files(mesh: String, stones: String) -> Vec<(&'static str, String)> {
    vec![
        ("drop-on-block-block.msh", mesh),
        ("drop-on-block-stone.json", stones),
    ]
}

fn shipped_files() -> Vec<(&'static str, String)> {
    files(
        shipped_scenario("drop-on-block-block.msh"),
        shipped_scenario("drop-on-block-stone.json"),
    )
}

fn refused(text: &str, files: &[(&str, String)], fragments: &[&str]) {
    let (code, _, stderr) = check_with_files(text, files);
    assert_eq!(code, Some(2), "{stderr}");
    for f in fragments {
        assert!(stderr.contains(f), "stderr lacks {f:?}:\n{stderr}");
    }
}

#[test]
fn the_unchanged_scenario_passes() {
    let (code, _, stderr) = check_with_files(&scenario_with(&[]), &shipped_files());
    assert_eq!(code, Some(0), "{stderr}");
}

#[test]
fn malformed_toml_names_the_line() {
    refused(
        &scenario_with(&[("[dem]", "[dem")]),
        &shipped_files(),
        &["scenario.toml:"],
    );
}

#[test]
fn negative_densities_name_the_key() {
    let text = scenario_with(&[("density = 2400.0", "density = -2400.0")]);
    refused(
        &text,
        &shipped_files(),
        &["fem: ", "fem.material.density", "-2400"],
    );
    let text = scenario_with(&[("density = 2600.0 ", "density = -2600.0 ")]);
    refused(&text, &shipped_files(), &["dem: ", "stone", "density"]);
}

/// A tet with two nodes swapped (negative volume) is refused naming the element.
#[test]
fn inverted_tet_names_the_element() {
    let mesh = shipped_scenario("drop-on-block-block.msh");
    let mut lines: Vec<String> = mesh.lines().map(String::from).collect();
    let k = lines
        .iter()
        .position(|l| l.split_whitespace().nth(1) == Some("4"))
        .unwrap();
    let mut f: Vec<String> = lines[k].split_whitespace().map(String::from).collect();
    let id = f[0].clone();
    let n = f.len();
    f.swap(n - 1, n - 2);
    lines[k] = f.join(" ");
    let stones = shipped_scenario("drop-on-block-stone.json");
    refused(
        &scenario_with(&[]),
        &files(lines.join("\n") + "\n", stones),
        &["fem: ", "inverted", &format!("source element {id}")],
    );
}

/// An 8-node hexahedron in the mesh is refused naming the file and line.
#[test]
fn unsupported_element_names_the_line() {
    let mesh = shipped_scenario("drop-on-block-block.msh");
    let mut lines: Vec<String> = mesh.lines().map(String::from).collect();
    let at = lines.iter().position(|l| l == "$Elements").unwrap();
    let count: usize = lines[at + 1].parse().unwrap();
    lines[at + 1] = (count + 1).to_string();
    lines.insert(
        at + 2 + count,
        format!("{} 5 2 1 1 1 2 7 6 26 27 32 31", count + 1),
    );
    let stones = shipped_scenario("drop-on-block-stone.json");
    refused(
        &scenario_with(&[]),
        &files(lines.join("\n") + "\n", stones),
        &["fem: ", "drop-on-block-block.msh:", "element type 5"],
    );
}

/// A flat (degenerate) stone is refused naming the file and the stone.
#[test]
fn degenerate_stone_names_the_stone() {
    let flat = r#"{"format":"dem-stones","version":1,"stones":[{"material":"stone",
        "vertices":[[0,0,0],[0.05,0,0],[0,0.05,0],[0.05,0.05,0]],"position":[0.1,0.1,0.3],
        "orientation":[1,0,0,0],"velocity":[0,0,0],"angular_velocity":[0,0,0],"motion":"free"}]}"#;
    refused(
        &scenario_with(&[]),
        &files(
            shipped_scenario("drop-on-block-block.msh"),
            flat.to_string(),
        ),
        &["dem: ", "drop-on-block-stone.json", "stones[0]"],
    );
}

/// dt above the FEM's critical step is refused before the first step, naming both numbers.
#[test]
fn dt_above_the_critical_step_is_refused() {
    let text = scenario_with(&[("duration = 0.15 ", "steps = 10\ndt = 1e-3\n#")]);
    let r = start_with_files("bad-dt", &text, &shipped_files())
        .wait(std::time::Duration::from_secs(60));
    r.assert_code(2);
    r.assert_message(&["simulation.dt = 1e-3 s exceeds the", "critical time step"]);
    r.assert_clean();
}

/// An unknown key in each table is refused naming the file, its line and the key.
#[test]
fn unknown_keys_name_the_line_and_key() {
    for (anchor, bad, table) in [
        (
            "[simulation]\n",
            "[simulation]\nstep_timout = 3\n",
            "step_timout",
        ),
        ("[dem]\n", "[dem]\ndampng = 0.1\n", "dampng"),
        ("[fem]\n", "[fem]\nyoung = 1e9\n", "young"),
    ] {
        let text = scenario_with(&[(anchor, bad)]);
        let line = text.lines().position(|l| l.contains(table)).unwrap() + 1;
        refused(&text, &shipped_files(), &["scenario.toml", table]);
        // The orchestrator writes file:line, the participants toml's "at line N".
        let (_, _, stderr) = check_with_files(&text, &shipped_files());
        assert!(
            stderr.contains(&format!(":{line}")) || stderr.contains(&format!("line {line}")),
            "line {line} not named:\n{stderr}"
        );
    }
}

/// A value of the wrong type is refused naming the key.
#[test]
fn wrong_types_name_the_key() {
    refused(
        &scenario_with(&[("duration = 0.15 ", "duration = \"long\" ")]),
        &shipped_files(),
        &["scenario.toml", "duration"],
    );
    refused(
        &scenario_with(&[("damping = 100.0", "damping = [100.0]")]),
        &shipped_files(),
        &["scenario.toml", "damping"],
    );
}

/// A mesh file that does not exist is refused naming its path.
#[test]
fn missing_mesh_file_names_the_path() {
    refused(
        &scenario_with(&[("drop-on-block-block.msh", "no-such-block.msh")]),
        &shipped_files(),
        &["fem: ", "no-such-block.msh"],
    );
}

/// A stone whose vertex list is not convex (a cube with its centre as a ninth vertex: the hull
/// would silently drop it) is refused naming the file, the stone and the vertex.
#[test]
fn non_convex_stone_names_the_vertex() {
    let dented = r#"{"format":"dem-stones","version":1,"stones":[{"material":"stone",
        "vertices":[[0,0,0],[0.05,0,0],[0,0.05,0],[0.05,0.05,0],[0,0,0.05],[0.05,0,0.05],
        [0,0.05,0.05],[0.05,0.05,0.05],[0.025,0.025,0.025]],"position":[0.1,0.1,0.3],
        "orientation":[1,0,0,0],"velocity":[0,0,0],"angular_velocity":[0,0,0],"motion":"free"}]}"#;
    refused(
        &scenario_with(&[]),
        &files(
            shipped_scenario("drop-on-block-block.msh"),
            dented.to_string(),
        ),
        &[
            "dem: ",
            "drop-on-block-stone.json",
            "stones[0]: vertex 8",
            "convex",
        ],
    );
}

/// Absurd values of the ballast–sleeper scenario's own tables are refused naming the key: a
/// negative deposition time, a density scale below 1, a cycle period of zero, an element size
/// that would make a mesh of 1e16 tetrahedra.
#[test]
fn absurd_ballast_sleeper_values_name_the_key() {
    let quick = shipped_scenario("ballast-sleeper-quick.toml");
    for (from, to, key) in [
        (
            "duration = 0.4 ",
            "duration = -0.4 ",
            "[dem.deposition] duration",
        ),
        (
            "density_scale = 4.0",
            "density_scale = 0.5",
            "density_scale",
        ),
        (
            "period = 0.05\ncount = 2",
            "period = 0.0\ncount = 2",
            "cycles.period",
        ),
        // 1e-6 m elements would be ~1e16 tets: refused before any allocation.
        ("size = 0.05 }", "size = 1e-6 }", "fem.mesh"),
    ] {
        assert!(quick.contains(from), "quick scenario lacks {from:?}");
        let (code, _, stderr) = check_with_files(&quick.replace(from, to), &[]);
        assert_eq!(code, Some(2), "{key}: {stderr}");
        assert!(stderr.contains(key), "stderr lacks {key:?}:\n{stderr}");
    }
}

/// The stone file with a second copy of the stone 1 mm above the first: 98 % of it overlaps.
fn overlapping_stones() -> String {
    let one = shipped_scenario("drop-on-block-stone.json");
    let stone_start = one.find("    {").unwrap();
    let stone_end = one.rfind("    }").unwrap() + "    }".len();
    let stone = &one[stone_start..stone_end];
    let moved = stone.replace("[0.1, 0.1, 0.23]", "[0.1, 0.1, 0.231]");
    assert_ne!(stone, moved);
    format!("{},\n{moved}{}", &one[..stone_end], &one[stone_end..])
}

/// An interface that selects no triangle (a `within` box beside the block) is refused naming the
/// scenario file and `fem.interface`.
#[test]
fn an_interface_selecting_no_triangle_names_the_key() {
    let text = scenario_with(&[(
        "interface = { surfaces = [\"zmax\"] }",
        "interface = { surfaces = [\"zmax\"], within = [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]] }",
    )]);
    refused(
        &text,
        &shipped_files(),
        &["scenario.toml: fem.interface selects no boundary triangle"],
    );
}

/// Stones that interpenetrate at the start are refused, naming the stones file and both stones.
#[test]
fn overlapping_stones_name_the_stones() {
    let files = files(
        shipped_scenario("drop-on-block-block.msh"),
        overlapping_stones(),
    );
    refused(
        &scenario_with(&[]),
        &files,
        &[
            "drop-on-block-stone.json: stones[1] and stones[0] overlap by",
            "the stones must not interpenetrate",
        ],
    );
}

/// A mesh the stone cannot reach (the block moved 1 m aside): the run goes on (a user may mean
/// it), but the terminal shows the DEM's warning naming the scenario file and `fem.interface`.
#[test]
fn a_mesh_out_of_the_stones_reach_is_warned_about() {
    let text = scenario_with(&[("duration = 0.15 ", "steps = 200\n#")]);
    let mesh = shipped_scenario("drop-on-block-block.msh");
    // Every node's x moved by 1 m: the node lines of a Gmsh 2.2 file are "id x y z".
    let mut moved = String::new();
    let mut in_nodes = false;
    for line in mesh.lines() {
        match line {
            "$Nodes" => in_nodes = true,
            "$EndNodes" => in_nodes = false,
            _ => {}
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        if in_nodes && f.len() == 4 {
            let x: f64 = f[1].parse().unwrap();
            moved.push_str(&format!("{} {} {} {}\n", f[0], x + 1.0, f[2], f[3]));
        } else {
            moved.push_str(line);
            moved.push('\n');
        }
    }
    let files = files(moved, shipped_scenario("drop-on-block-stone.json"));
    let r =
        start_with_files("out-of-reach", &text, &files).wait(std::time::Duration::from_secs(60));
    r.assert_code(0);
    r.assert_message(&[
        "dem participant:",
        "scenario.toml: no stone can reach the FEM interface (fem.interface: 32 triangles",
    ]);
    r.assert_folder_valid();
    r.assert_clean();
}

/// A dt of 1e-9 s, far below both critical steps: the run starts, warns at once with the step
/// count, and once its first steps are timed with the projected wall time; Ctrl-C then stops it
/// in order (exit 130) with a valid run folder.
#[test]
fn a_needlessly_small_dt_is_warned_about_with_the_projected_wall_time() {
    let text = scenario_with(&[("duration = 0.15 ", "duration = 0.15\ndt = 1e-9\n#")]);
    let running = start_with_files("tiny-dt", &text, &shipped_files());
    let log = running.out.join("logs/orchestrator.log");
    let t = std::time::Instant::now();
    while !std::fs::read_to_string(&log)
        .unwrap_or_default()
        .contains("projected wall time of the remaining")
    {
        assert!(
            t.elapsed() < std::time::Duration::from_secs(60),
            "no projection in {}",
            log.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // SAFETY: plain syscall on the orchestrator the test started.
    unsafe { libc::kill(running.child.id() as i32, libc::SIGINT) };
    let r = running.wait(std::time::Duration::from_secs(60));
    r.assert_code(130);
    r.assert_message(&[
        "scenario.toml: simulation.dt = 1e-9 s is 1/",
        "150000000 steps",
        "projected wall time of the remaining",
    ]);
    r.assert_folder_valid();
    r.assert_clean();
}

/// A duration of 1e6 s is refused before the first step, naming the key and the step count.
#[test]
fn an_endless_duration_is_refused() {
    let text = scenario_with(&[("duration = 0.15 ", "duration = 1e6 ")]);
    let r = start_with_files("endless", &text, &shipped_files())
        .wait(std::time::Duration::from_secs(60));
    r.assert_code(2);
    r.assert_message(&[
        "scenario.toml: simulation.duration = 1e6 s at dt = ",
        "choose a shorter run",
    ]);
    assert!(!r.out.join("monitors.csv").exists() || r.read("monitors.csv").lines().count() <= 1);
    r.assert_folder_valid();
    r.assert_clean();
}

/// Bad values of the quick track bay's tables are refused at check, naming the key: a bay with a
/// box container too (the bay makes its own walls), a stone count (the bay fills itself), a negative
/// slope, an unknown wall material.
#[test]
fn bad_track_bay_values_name_the_key() {
    let bay = shipped_scenario("track-bay-quick.toml");
    for (from, to, key) in [
        (
            "[dem.bay]\n",
            "[dem.container]\nlo = [0.0, 0.0, 0.0]\nhi = [1.0, 1.0, 1.0]\n\n[dem.bay]\n",
            "[dem.container] and [dem.bay] exclude each other",
        ),
        (
            "seed = 7\n",
            "seed = 7\ncount = 100\n",
            "[dem.ballast] count",
        ),
        (
            "shoulder_slope = 1.5 ",
            "shoulder_slope = -1.5 ",
            "[dem.bay] shoulder_slope",
        ),
        (
            "wall_material = \"symmetry\"",
            "wall_material = \"glass\"",
            "[dem.bay] wall_material: unknown material 'glass'",
        ),
    ] {
        assert!(bay.contains(from), "quick bay scenario lacks {from:?}");
        let (code, _, stderr) = check_with_files(&bay.replacen(from, to, 1), &[]);
        assert_eq!(code, Some(2), "{key}: {stderr}");
        assert!(stderr.contains(key), "stderr lacks {key:?}:\n{stderr}");
    }
}

/// `orchestrator check` refuses the reports' bad values, naming the key: a `[push]` with a zero bin, and a
/// `[cycles]` fit of a column that the cycle report does not hold. (Monitor names are checked when the
/// participants have said which they report, before the first step; unit-tested in
/// `orchestrator/src/reports/`.)
#[test]
fn bad_report_tables_name_the_key() {
    let push = shipped_scenario("track-bay-push-quick.toml");
    let quick = shipped_scenario("ballast-sleeper-quick.toml");
    for (text, from, to, key) in [
        (
            &push,
            "at = [0.002]\n",
            "at = [0.002]\nbin = 0.0\n",
            "push.bin must be a positive length",
        ),
        (
            &quick,
            "fit_log = [\"fem.zmax_uz\"]",
            "fit_log = [\"fem.zmin_uz\"]",
            "cycles.fit_log: 'fem.zmin_uz' is not one of cycles.columns",
        ),
    ] {
        assert!(text.contains(from), "scenario lacks {from:?}");
        let (code, _, stderr) = check_with_files(&text.replacen(from, to, 1), &[]);
        assert_eq!(code, Some(2), "{key}: {stderr}");
        assert!(stderr.contains(key), "stderr lacks {key:?}:\n{stderr}");
    }
}

/// Every shipped scenario that runs the built-in participants passes `orchestrator check` as shipped
/// (with the scenario folder's other files beside it): a scenario a user is pointed to must not fail on
/// its own keys. The plug-in scenarios (a `command`) need their venvs and are checked by their own tests.
#[test]
fn every_shipped_scenario_passes_check() {
    let dir = std::path::PathBuf::from(repo_path("scenarios"));
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("read scenarios/")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let others = shipped_files();
    let mut checked = 0;
    for name in names.iter().filter(|n| n.ends_with(".toml")) {
        let text = shipped_scenario(name);
        if text.contains("command = [") {
            continue;
        }
        let (code, _, stderr) = check_with_files(&text, &others);
        assert_eq!(code, Some(0), "{name}: {stderr}");
        checked += 1;
    }
    assert!(checked >= 6, "only {checked} scenarios checked");
}

/// More FEM monitors than a status carries are refused at check (not only when the run sets up),
/// naming `fem.output` and the count.
#[test]
fn too_many_fem_monitors_are_refused_at_check() {
    let push = shipped_scenario("lateral-push.toml");
    let from = "\"top\", \"rail_seat_left\"], contact_components";
    assert!(push.contains(from), "lateral-push.toml lacks {from:?}");
    let text = push.replacen(
        from,
        "\"top\", \"rail_seat_left\", \"rail_seat_right\"], contact_components",
        1,
    );
    let (code, _, stderr) = check_with_files(&text, &[]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("fem.output: 17 monitors") && stderr.contains("at most 16"),
        "{stderr}"
    );
}
