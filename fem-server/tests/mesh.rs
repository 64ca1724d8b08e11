//! Mesh checks: box mesher, sleeper generator, Gmsh reader, element validation, boundary faces.

mod common;

use std::path::Path;

use fem::Mesh;
use fem::mesh::{boxmesh, gmsh, sleeper};

/// Volume enclosed by the boundary faces: equals the mesh volume to round-off only if every
/// boundary face is oriented outward (see `common::enclosed_volume`).
fn boundary_volume(mesh: &Mesh) -> f64 {
    common::enclosed_volume(&mesh.nodes, &mesh.boundary_faces())
}

/// Checks: the box mesher gives 6 tets per hex, all positive, exactly filling the box, with
/// outward boundary faces (divergence theorem to 1e-12 relative: pure round-off).
#[test]
fn box_mesh_is_valid_and_closed() {
    let m = boxmesh::box_mesh([0.0, -1.0, 2.0], [2.0, 0.5, 3.0], [4, 3, 2]).expect("box");
    m.validate().expect("valid");
    assert_eq!(m.n_tets(), 6 * 4 * 3 * 2);
    let v = 2.0 * 1.5 * 1.0;
    assert!((m.volume() - v).abs() < 1e-12 * v);
    assert!((boundary_volume(&m) - v).abs() < 1e-12 * v);
    // Boundary of a 4x3x2 box: 2 triangles per boundary quad.
    assert_eq!(m.boundary_faces().len(), 2 * 2 * (4 * 3 + 3 * 2 + 4 * 2));
    assert_eq!(m.surfaces["zmax"].len(), 2 * 4 * 3);
    assert_eq!(m.node_sets["xmin"].len(), 4 * 3);
    let n = boxmesh::divisions_for_size([0.0; 3], [1.0, 0.3, 0.2], 0.1).expect("size");
    assert_eq!(n, [10, 3, 2]);
}

/// Checks: the B70-like sleeper is 2.6 m long, 0.214 m high at the rail seats, 0.175 m at
/// mid-length, about 0.30 m wide at the base under the seats, weighs 280–300 kg at
/// 2400–2500 kg/m^3 (the band), is closed and outward oriented, has the volume of its
/// profile, and rail-seat surfaces of exactly 0.15 x 0.17 m centred 1.5 m apart on the top.
#[test]
fn sleeper_geometry_mass_and_parts() {
    let m = sleeper::sleeper_mesh(0.04, false).expect("sleeper");
    m.validate().expect("valid");
    let v = m.volume();
    for rho in [2400.0, 2500.0] {
        let mass = rho * v;
        assert!((280.0..=300.0).contains(&mass), "mass {mass} kg at {rho}");
    }
    assert!((boundary_volume(&m) - v).abs() < 1e-12 * v);
    let (xmin, xmax) = m
        .nodes
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p[0]), b.max(p[0])));
    assert!((xmax - xmin - 2.6).abs() < 1e-12);
    let zmax_at = |x0: f64| {
        m.nodes
            .iter()
            .filter(|p| (p[0] - x0).abs() < 0.03)
            .fold(0.0f64, |a, p| a.max(p[2]))
    };
    assert!((zmax_at(0.75) - 0.214).abs() < 1e-9);
    assert!((zmax_at(0.0) - 0.175).abs() < 1e-9);
    let base_w = m
        .nodes
        .iter()
        .filter(|p| (p[0] - 0.75).abs() < 0.03 && p[2] == 0.0)
        .fold(0.0f64, |a, p| a.max(2.0 * p[1].abs()));
    assert!((base_w - 0.30).abs() < 1e-9);
    // Rail seats: flat 0.15 m x 0.17 m rectangles on the top face (x lines at their edges).
    for (name, xc) in [("rail_seat_left", -0.75), ("rail_seat_right", 0.75)] {
        let s = &m.surfaces[name];
        let mut area = 0.0;
        for f in s {
            let p = f.map(|i| m.nodes[i as usize]);
            for q in &p {
                assert!((q[0] - xc).abs() <= 0.075 + 1e-12 && (q[2] - 0.214).abs() < 1e-12);
            }
            let (e1, e2) = (
                [p[1][0] - p[0][0], p[1][1] - p[0][1]],
                [p[2][0] - p[0][0], p[2][1] - p[0][1]],
            );
            area += 0.5 * (e1[0] * e2[1] - e1[1] * e2[0]).abs();
        }
        assert!((area - 0.15 * 0.17).abs() < 1e-12, "{name} area {area}");
    }
    // Volume against the integral of the section area (b + t) h / 2, exact per piece by
    // Simpson (quadratic in x). The tapered sides are bilinear patches that the tets cut into
    // flat triangles: their deviation is at most twist * hx * hz / 4 ~ 0.375 * 0.04^2 / 4 m over
    // the two 0.2 m transitions, i.e. < 3e-4 of the volume; 5e-4 leaves a margin.
    let breaks = [-1.3, -0.55, -0.35, 0.35, 0.55, 1.3];
    let area = |x: f64| {
        let (b, t, h) = sleeper::section(x);
        0.5 * (b + t) * h
    };
    let exact: f64 = breaks
        .windows(2)
        .map(|w| (w[1] - w[0]) / 6.0 * (area(w[0]) + 4.0 * area(0.5 * (w[0] + w[1])) + area(w[1])))
        .sum();
    assert!((v - exact).abs() < 5e-4 * exact, "volume {v} vs {exact}");
    for name in ["base", "top", "end_left", "end_right"] {
        assert!(!m.surfaces[name].is_empty(), "{name} empty");
    }
    assert!(
        m.surfaces["base"]
            .iter()
            .flatten()
            .all(|&i| m.nodes[i as usize][2] == 0.0)
    );
}

/// Checks: the half sleeper is the y >= 0 half of the full one (same mesh lines, so exactly half
/// the volume, up to round-off), and its cut face `centre_plane` is the plane y = 0 with an area of
/// the profile's side view, integral of h(x) dx (exact: h is piecewise linear and the grid has a
/// line at every kink).
#[test]
fn half_sleeper_is_the_half_with_a_centre_plane() {
    let full = sleeper::sleeper_mesh(0.05, false).expect("full");
    let half = sleeper::sleeper_mesh(0.05, true).expect("half");
    half.validate().expect("valid");
    assert!((2.0 * half.volume() - full.volume()).abs() < 1e-12 * full.volume());
    assert!(half.nodes.iter().all(|p| p[1] >= -1e-15));
    let cut = &half.surfaces["centre_plane"];
    let mut area = 0.0;
    for f in cut {
        let p = f.map(|i| half.nodes[i as usize]);
        assert!(p.iter().all(|q| q[1].abs() < 1e-15));
        let (e1, e2) = (
            [p[1][0] - p[0][0], p[1][2] - p[0][2]],
            [p[2][0] - p[0][0], p[2][2] - p[0][2]],
        );
        area += 0.5 * (e1[0] * e2[1] - e1[1] * e2[0]).abs();
    }
    let breaks = [-1.3, -0.55, -0.35, 0.35, 0.55, 1.3];
    let side: f64 = breaks
        .windows(2)
        .map(|w| 0.5 * (w[1] - w[0]) * (sleeper::section(w[0]).2 + sleeper::section(w[1]).2))
        .sum();
    assert!((area - side).abs() < 1e-12, "cut area {area} vs {side}");
    assert_eq!(
        half.node_sets["centre_plane"].len(),
        full.nodes.iter().filter(|p| p[1] == 0.0).count()
    );
}

/// Checks: the quarter sleeper (x >= 0, y >= 0) is the x >= 0 part of the half one: the same volume up
/// to round-off (the mesh lines are the half's from x = 0 on, and where they differ, |x| < 0.35 m, the
/// section is constant, so both fill it exactly; the whole sleeper's left half is not its right half's
/// mirror tet by tet, so the comparison is with the half's right part); its cut face `mid_plane` is the
/// plane x = 0 with the area of the centre section, the integral of the half width over the height
/// (exact for the trapezoid: b/2 + t/2 over h, halved); and it has only the right rail seat and end,
/// with the `side` part on y > 0.
#[test]
fn quarter_sleeper_is_the_quarter_with_a_mid_plane() {
    let half = sleeper::sleeper_mesh(0.05, true).expect("half");
    let q = sleeper::sleeper_part_mesh(0.05, sleeper::SleeperPart::Quarter).expect("quarter");
    q.validate().expect("valid");
    let right: f64 = half
        .tets
        .iter()
        .map(|t| t.map(|i| half.nodes[i as usize]))
        .filter(|p| p.iter().map(|r| r[0]).sum::<f64>() > 0.0)
        .map(|p| fem::mesh::tet_volume(p[0], p[1], p[2], p[3]))
        .sum();
    assert!(
        (q.volume() - right).abs() < 1e-12 * right,
        "quarter {} vs the half's right part {right}",
        q.volume()
    );
    assert!(q.nodes.iter().all(|p| p[0] >= -1e-15 && p[1] >= -1e-15));
    let mut area = 0.0;
    for f in &q.surfaces["mid_plane"] {
        let p = f.map(|i| q.nodes[i as usize]);
        assert!(p.iter().all(|r| r[0].abs() < 1e-15));
        let (e1, e2) = (
            [p[1][1] - p[0][1], p[1][2] - p[0][2]],
            [p[2][1] - p[0][1], p[2][2] - p[0][2]],
        );
        area += 0.5 * (e1[0] * e2[1] - e1[1] * e2[0]).abs();
    }
    let (b, t, h) = sleeper::section(0.0);
    let want = 0.5 * (b / 2.0 + t / 2.0) * h;
    assert!(
        (area - want).abs() < 1e-12,
        "mid-plane area {area} vs {want}"
    );
    for part in [
        "base",
        "top",
        "rail_seat_right",
        "end_right",
        "centre_plane",
        "side",
        "mid_plane",
    ] {
        assert!(!q.surfaces[part].is_empty(), "{part} missing");
    }
    for part in ["rail_seat_left", "end_left"] {
        assert!(!q.surfaces.contains_key(part), "{part} in a quarter");
    }
    assert!(
        q.node_sets["side"]
            .iter()
            .all(|&i| q.nodes[i as usize][1] > 0.0)
    );
}

/// Checks: a generated mesh written as Gmsh 2.2 and read back by our reader is the same mesh
/// (nodes bit for bit, tetrahedra, every surface and node set), so another FEM code given the file
/// solves exactly our nodes and elements.
#[test]
fn gmsh_export_round_trips() {
    let m = sleeper::sleeper_mesh(0.08, true).expect("half sleeper");
    let back = fem::mesh::gmsh::parse_msh(&fem::mesh::gmsh::msh22_text(&m)).expect("parse");
    assert_eq!(back.nodes, m.nodes);
    assert_eq!(back.tets, m.tets);
    for (name, tris) in &m.surfaces {
        assert_eq!(&back.surfaces[name], tris, "surface {name}");
    }
    for (name, set) in &m.node_sets {
        assert_eq!(&back.node_sets[name], set, "set {name}");
    }
}

const NODES: [[f64; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];
/// Unit cube in 5 tets (1-based local numbering).
const TETS: [[u32; 4]; 5] = [
    [1, 2, 4, 5],
    [2, 3, 4, 7],
    [2, 5, 6, 7],
    [4, 5, 7, 8],
    [2, 4, 5, 7],
];

fn msh22(tets: &[[u32; 4]]) -> String {
    let mut s = String::from(
        "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n2 1 \"bottom\"\n3 2 \"body\"\n$EndPhysicalNames\n$Nodes\n8\n",
    );
    for (i, p) in NODES.iter().enumerate() {
        // Sparse tags (10, 20, ...) exercise the tag map.
        s += &format!("{} {} {} {}\n", 10 * (i + 1), p[0], p[1], p[2]);
    }
    s += &format!("$EndNodes\n$Elements\n{}\n", 2 + tets.len());
    s += "1 2 2 1 1 10 20 40\n2 2 2 1 1 20 30 40\n";
    for (k, t) in tets.iter().enumerate() {
        s += &format!(
            "{} 4 2 2 1 {} {} {} {}\n",
            k + 3,
            10 * t[0],
            10 * t[1],
            10 * t[2],
            10 * t[3]
        );
    }
    s + "$EndElements\n"
}

fn msh41(tets: &[[u32; 4]]) -> String {
    let mut s = String::from(
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n2 1 \"bottom\"\n3 2 \"body\"\n$EndPhysicalNames\n\
         $Entities\n0 0 1 1\n1 0 0 0 1 1 0 1 1 0\n1 0 0 0 1 1 1 1 2 1 1\n$EndEntities\n$Nodes\n2 8 1 8\n2 1 0 4\n",
    );
    for i in 1..=4 {
        s += &format!("{i}\n");
    }
    for p in &NODES[..4] {
        s += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    s += "3 1 0 4\n";
    for i in 5..=8 {
        s += &format!("{i}\n");
    }
    for p in &NODES[4..] {
        s += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    s += &format!(
        "$EndNodes\n$Elements\n2 {} 1 {}\n2 1 2 2\n1 1 2 4\n2 2 3 4\n",
        2 + tets.len(),
        2 + tets.len()
    );
    s += &format!("3 1 4 {}\n", tets.len());
    for (k, t) in tets.iter().enumerate() {
        s += &format!("{} {} {} {} {}\n", k + 3, t[0], t[1], t[2], t[3]);
    }
    s + "$EndElements\n"
}

fn check_cube(m: &Mesh) {
    m.validate().expect("valid");
    assert_eq!(m.n_nodes(), 8);
    assert_eq!(m.n_tets(), 5);
    assert!((m.volume() - 1.0).abs() < 1e-14);
    assert_eq!(m.surfaces["bottom"].len(), 2);
    let bottom = &m.node_sets["bottom"];
    assert_eq!(bottom.len(), 4);
    assert!(bottom.iter().all(|&i| m.nodes[i as usize][2] == 0.0));
    assert_eq!(m.node_sets["body"].len(), 8);
}

/// Checks: both ASCII formats read the same cube, with physical groups as named sets (sparse
/// node tags in 2.2); an inverted tetrahedron is rejected naming its Gmsh element tag, a
/// quadratic tet and a malformed number naming file and line.
#[test]
fn gmsh_22_and_41_ascii() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, text) in [("a22.msh", msh22(&TETS)), ("a41.msh", msh41(&TETS))] {
        let p = dir.path().join(name);
        std::fs::write(&p, text).expect("write");
        check_cube(&gmsh::read_msh(&p).expect("read"));
    }
    let mut bad = TETS;
    bad[2].swap(0, 1);
    for (name, text) in [("b22.msh", msh22(&bad)), ("b41.msh", msh41(&bad))] {
        let p = dir.path().join(name);
        std::fs::write(&p, text).expect("write");
        let err = gmsh::read_msh(&p)
            .expect_err("inverted element must be rejected")
            .to_string();
        assert!(
            err.contains("source element 5") && err.contains("inverted"),
            "{err}"
        );
    }
    let p = dir.path().join("tet10.msh");
    std::fs::write(
        &p,
        msh22(&TETS).replace(
            "7 4 2 2 1 20 40 50 70",
            "7 11 2 2 1 20 40 50 70 10 20 30 40 50 60",
        ),
    )
    .expect("write");
    let err = gmsh::read_msh(&p).expect_err("tet10").to_string();
    assert!(
        err.contains("tet10.msh:") && err.contains("element type 11"),
        "{err}"
    );
    let p = dir.path().join("broken.msh");
    std::fs::write(&p, msh22(&TETS).replace("20 1 0 0", "20 1 zero 0")).expect("write");
    let err = gmsh::read_msh(&p).expect_err("bad number").to_string();
    assert!(err.contains("broken.msh:12"), "{err}");
}

/// Checks: a degenerate (flat) tetrahedron is rejected with its index.
#[test]
fn degenerate_element_rejected() {
    let mut m = boxmesh::box_mesh([0.0; 3], [1.0; 3], [1, 1, 1]).expect("box");
    m.nodes.push([0.5, 0.5, 0.0]);
    m.nodes.push([0.2, 0.7, 0.0]);
    m.tets.push([0, 1, 9, 8]);
    m.tet_ids.push(77);
    let err = m.validate().expect_err("flat tet").to_string();
    assert!(
        err.contains("tetrahedron 6") && err.contains("degenerate") && err.contains("77"),
        "{err}"
    );
}

/// Checks: real Gmsh output (tests/data, made by tests/data/make_meshes.py with Gmsh 4.15) in
/// ASCII 2.2, ASCII 4.1 and binary 4.1 gives the same unstructured mesh: all tets positive, volume 0.4 x 0.2 x 0.1 m to
/// round-off, closed outward boundary, physical groups as named sets and surfaces.
#[test]
fn real_gmsh_files_22_and_41() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let a = gmsh::read_msh(&dir.join("box_v22.msh")).expect("2.2");
    let b = gmsh::read_msh(&dir.join("box_v41.msh")).expect("4.1");
    for m in [&a, &b] {
        let v = 0.4 * 0.2 * 0.1;
        assert!((m.volume() - v).abs() < 1e-12 * v);
        assert!((boundary_volume(m) - v).abs() < 1e-12 * v);
        assert!(m.n_tets() > 100);
        assert!(
            m.node_sets["bottom"]
                .iter()
                .all(|&i| m.nodes[i as usize][2].abs() < 1e-12)
        );
        assert!(
            m.surfaces["top"]
                .iter()
                .flatten()
                .all(|&i| (m.nodes[i as usize][2] - 0.1).abs() < 1e-12)
        );
        assert_eq!(m.node_sets["corner"].len(), 1);
        assert_eq!(m.node_sets["body"].len(), m.n_nodes());
    }
    assert_eq!(a.n_tets(), b.n_tets());
    assert_eq!(a.n_nodes(), b.n_nodes());
    assert_eq!(a.surfaces["bottom"].len(), b.surfaces["bottom"].len());
    // Binary 4.1 holds the same mesh as ASCII 4.1: identical connectivity and sets, and
    // coordinates equal to the 17 significant digits Gmsh prints in ASCII.
    let c = gmsh::read_msh(&dir.join("box_v41_bin.msh")).expect("binary 4.1");
    assert_eq!(c.tets, b.tets);
    assert_eq!(c.node_sets, b.node_sets);
    assert_eq!(c.surfaces, b.surfaces);
    for (p, q) in c.nodes.iter().zip(&b.nodes) {
        for k in 0..3 {
            assert!((p[k] - q[k]).abs() <= 1e-15, "{p:?} vs {q:?}");
        }
    }
    let cut = &std::fs::read(dir.join("box_v41_bin.msh")).expect("read")[..20000];
    let tmp = tempfile::tempdir().expect("tempdir");
    let p = tmp.path().join("cut.msh");
    std::fs::write(&p, cut).expect("write");
    let err = gmsh::read_msh(&p)
        .expect_err("truncated binary")
        .to_string();
    assert!(err.contains("cut.msh") && err.contains("byte"), "{err}");
}

/// Checks: a generated mesh written as Gmsh 4.1 ASCII and read back by our reader is the same
/// mesh (nodes bit for bit, tetrahedra, every surface and node set), for the box and the half
/// sleeper, and with a node set that has no surface (written as a point group).
#[test]
fn gmsh41_export_round_trips() {
    let mut boxm = boxmesh::box_mesh([0.0, -1.0, 2.0], [2.0, 0.5, 3.0], [4, 3, 2]).expect("box");
    boxm.node_sets.insert("corner".into(), vec![0, 5]);
    for m in [
        boxm,
        sleeper::sleeper_mesh(0.08, true).expect("half sleeper"),
    ] {
        let back = gmsh::parse_msh(&gmsh::msh41_text(&m)).expect("parse");
        assert_eq!(back.nodes, m.nodes);
        assert_eq!(back.tets, m.tets);
        assert_eq!(back.surfaces.len(), m.surfaces.len());
        for (name, tris) in &m.surfaces {
            assert_eq!(&back.surfaces[name], tris, "surface {name}");
        }
        for (name, set) in &m.node_sets {
            assert_eq!(&back.node_sets[name], set, "set {name}");
        }
        // The two writers describe the same mesh.
        let b22 = gmsh::parse_msh(&gmsh::msh22_text(&m)).expect("parse 2.2");
        assert_eq!(b22.node_sets, back.node_sets);
        assert_eq!(b22.surfaces, back.surfaces);
    }
}
