//! FEM particles: nodal force split, interpolated velocity, thin-prism deep first contact, reshaping.

mod common;
use common::*;
use dem::Scene;
use dem::contact::Material;
use dem::geom::Placement;
use dem::interaction::Other;
use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;

fn scene() -> Scene {
    Scene::new(
        vec![
            Material::new("stone", 1e8, 0.25, 0.5, 1000.0),
            Material::new("fem", 1e8, 0.25, 0.5, 1000.0),
        ],
        Vector3::new(0.0, 0.0, -9.81),
        0.0,
        1e-3,
    )
    .unwrap()
}

/// A random cloud of stones pressed into a wavy triangulated surface: Σ nodal forces = Σ contact forces on the
/// FEM particles. The split uses weights summing to 1, so the difference is round-off: 1e-12 relative.
#[test]
fn nodal_forces_sum_to_contact_forces() {
    let mut s = scene();
    let mut r = rng(11);
    // 6×6 grid of nodes over [0, 0.5]², z a gentle wave, two triangles per cell (counter-clockwise from +z).
    let n = 6;
    let h = 0.1;
    let mut nodes = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64 * h, j as f64 * h);
            nodes.push([x, y, 0.01 * (7.0 * x).sin() * (5.0 * y).cos()]);
        }
    }
    let mut tris = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = (j * n + i) as u32;
            tris.push([a, a + 1, a + n as u32 + 1]);
            tris.push([a, a + n as u32 + 1, a + n as u32]);
        }
    }
    s.fem_material = 1;
    s.set_fem_surface(&nodes, &tris).unwrap();
    let vel: Vec<[f64; 3]> = (0..nodes.len())
        .map(|_| [r.random_range(-0.1..0.1), r.random_range(-0.1..0.1), 0.0])
        .collect();
    let kin: Vec<[[f64; 3]; 2]> = nodes.iter().zip(&vel).map(|(x, v)| [*x, *v]).collect();
    s.set_fem_kinematics(&kin).unwrap();
    for k in 0..12 {
        let (p, _) = dem::ballast::generator::random_stone(&mut r, 0.04, 0.7, 0.65).unwrap();
        let c = Vector3::new(
            0.05 + 0.1 * (k % 4) as f64,
            0.08 + 0.12 * (k / 4) as f64,
            0.0,
        );
        s.add_body(
            p,
            Placement {
                centroid: c,
                rotation: random_rotation(&mut r),
            },
            0,
        );
    }
    for b in s.bodies.iter_mut() {
        b.vel = Vector3::new(0.2, -0.1, -0.3);
    }
    for _ in 0..3 {
        s.step(1e-5);
    }
    let contact_sum: Vector3<f64> = s
        .pairs
        .iter()
        .filter(|p| matches!(p.other, Other::Tri(_)))
        .filter_map(|p| p.result)
        .map(|r| r.fn_ + r.fs)
        .sum();
    let mut out = vec![[0.0; 3]; nodes.len()];
    s.fem_nodal_forces(&mut out).unwrap();
    let nodal: Vector3<f64> = out.iter().map(|f| Vector3::from(*f)).sum();
    let n_tri = s
        .pairs
        .iter()
        .filter(|p| matches!(p.other, Other::Tri(_)) && p.result.is_some())
        .count();
    assert!(
        n_tri >= 12,
        "expected many stone–triangle contacts, got {n_tri}"
    );
    assert!(
        (nodal - contact_sum).norm() < 1e-12 * contact_sum.norm(),
        "{nodal:?} vs {contact_sum:?}"
    );
    assert!(
        s.pairs
            .iter()
            .filter_map(|p| p.result)
            .any(|r| r.fs.norm() > 0.0),
        "sliding against moving nodes gives shear"
    );
    assert_eq!(s.monitors().fem_force, nodal);
}

/// A cube appearing 30 mm deep in a triangle whose prism is 5 mm thick is not missed: the overlap is the
/// prism part under the cube, V = a²·t (exact clipping; tolerance round-off 1e-10). YADE returns no contact.
#[test]
fn first_contact_deeper_than_thin_prism_is_found() {
    let mut s = scene();
    s.fem_thickness_factor = 0.005; // t = 0.005·√(2A) = 0.005·2 = 1e-2 m for the 2 m × 2 m right triangle
    let nodes = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, 1.0, 0.0]];
    s.fem_material = 1;
    s.set_fem_surface(&nodes, &[[0, 1, 2]]).unwrap();
    let t = s.fem.thickness[0];
    let a = 0.1;
    s.add_body(
        cube(a),
        Placement {
            centroid: Vector3::new(-0.5, -0.5, 0.5 * a - 0.03),
            rotation: UnitQuaternion::identity(),
        },
        0,
    );
    s.compute_contacts(1e-5);
    let r = s
        .pairs
        .iter()
        .find_map(|p| p.result)
        .expect("deep first contact must be found");
    let v = a * a * t;
    assert!(
        (r.volume - v).abs() < 1e-10 * v,
        "V = {} vs a²t = {v}",
        r.volume
    );
    assert!(
        (r.normal + Vector3::z()).norm() < 1e-15,
        "normal from stone into the FEM body"
    );
}

/// Moving the nodes moves the particle: a triangle lifted by 2 mm under a cube hovering 1 mm above it now
/// overlaps it by 1 mm, V = a²·1 mm exactly (round-off 1e-10).
#[test]
fn triangles_follow_received_positions() {
    let mut s = scene();
    let nodes = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, 1.0, 0.0]];
    s.fem_material = 1;
    s.set_fem_surface(&nodes, &[[0, 1, 2]]).unwrap();
    let a = 0.1;
    s.add_body(
        cube(a),
        Placement {
            centroid: Vector3::new(-0.5, -0.5, 0.5 * a + 1e-3),
            rotation: UnitQuaternion::identity(),
        },
        0,
    );
    s.compute_contacts(1e-5);
    assert!(
        s.pairs.iter().all(|p| p.result.is_none()),
        "1 mm gap: no contact"
    );
    let lifted: Vec<[[f64; 3]; 2]> = nodes
        .iter()
        .map(|p| [[p[0], p[1], 2e-3], [0.0; 3]])
        .collect();
    s.set_fem_kinematics(&lifted).unwrap();
    s.compute_contacts(1e-5);
    let r = s
        .pairs
        .iter()
        .find_map(|p| p.result)
        .expect("contact after lifting");
    assert!((r.volume - a * a * 1e-3).abs() < 1e-10 * a * a * 1e-3);
}

/// A sharp convex edge of the FEM surface, as along a sleeper's base: a horizontal base (z = 0, outward
/// normal −z, y ≤ 0.15 m) meeting a side face that rises inwards at 16.9° from the vertical (to y = 0.1175
/// m at z = 0.107 m), an interior angle of 73.1°. Extruded along their inward normals, the prisms reach past
/// the other face: the side face's (t = 75 mm) by a wedge under the base, z ≥ 0.303 (y − 0.15), the base's
/// (t = 87 mm) beyond the sloped face. Their sides at the edge are the bisector of the two faces, so they stay
/// in the body and do not overlap. Checks:
/// - a cube 2 mm under the base at the edge (y 0.125–0.145 m) touches nothing (a prism along the normal: the
///   wedge, 4.5–7.6 mm deep there, overlaps it by 1.8e-6 m³);
/// - a cube beside the sloped face, outside the body, touches nothing;
/// - a cube entering the base 2 mm at the edge overlaps the prisms by its slab in the body, a²·2 mm, counted
///   once (prisms along the normals share the body's corner and count it twice, 2·a²·2 mm);
/// - the same cube away from the edge overlaps the base prisms only, a²·2 mm.
///
/// The volumes are exact clippings: tolerance round-off, 1e-9 relative.
#[test]
fn prisms_at_a_sharp_edge_stay_inside_the_body() {
    let mut s = scene();
    let nodes = [
        [-0.1, 0.0, 0.0],
        [0.1, 0.0, 0.0],
        [0.1, 0.15, 0.0],
        [-0.1, 0.15, 0.0],
        [0.1, 0.1175, 0.107],
        [-0.1, 0.1175, 0.107],
    ];
    // Base (outward −z) and side face (outward +y, +z), consistently oriented: edge 3→2 of the base is
    // edge 2→3 of the side.
    let tris = [[0, 2, 1], [0, 3, 2], [3, 4, 2], [3, 5, 4]];
    s.fem_material = 1;
    s.set_fem_surface(&nodes, &tris).unwrap();
    assert!(s.fem.thickness[0] > 0.08 && s.fem.thickness[2] > 0.07);
    let a = 0.02;
    let volume_at = |c: [f64; 3]| {
        let mut s = s.clone();
        s.add_body(
            cube(a),
            Placement {
                centroid: Vector3::from(c),
                rotation: UnitQuaternion::identity(),
            },
            0,
        );
        s.compute_contacts(1e-5);
        s.pairs
            .iter()
            .filter_map(|p| p.result.map(|r| r.volume))
            .sum::<f64>()
    };
    let slab = a * a * 2e-3;
    let under = volume_at([0.0, 0.135, -0.002 - 0.5 * a]);
    assert_eq!(under, 0.0, "2 mm under the base at the edge");
    let beside = volume_at([0.0, 0.152, 0.045]);
    assert_eq!(beside, 0.0, "outside the sloped face");
    let edge = volume_at([0.0, 0.135, 2e-3 - 0.5 * a]);
    assert!(
        (edge - slab).abs() < 1e-9 * slab,
        "at the edge: V = {edge} vs a² 2 mm = {slab}"
    );
    let inner = volume_at([0.0, 0.04, 2e-3 - 0.5 * a]);
    assert!(
        (inner - slab).abs() < 1e-9 * slab,
        "away from the edge: V = {inner} vs a² 2 mm = {slab}"
    );
}

/// The 12 triangles of the cube [−h, h]³ (node k at (±h, ±h, ±h), bit 0 → x, bit 1 → y, bit 2 → z), wound
/// counter-clockwise seen from outside (`inward`: reversed, the surface of a box's inside).
fn cube_surface(h: f64, inward: bool) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let nodes: Vec<[f64; 3]> = (0..8)
        .map(|i| {
            [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]
                .map(|b| h * (2.0 * b - 1.0))
        })
        .collect();
    // Each face as a quad counter-clockwise from outside.
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut tris = Vec::new();
    for q in quads {
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            tris.push(if inward { [t[0], t[2], t[1]] } else { t });
        }
    }
    (nodes, tris)
}

/// A stone's kinetic energy after each of its contacts with a fixed FEM surface, relative to before: `shots`
/// stones of the random generator (45 mm, random orientation and spin) started at `start(rng)` (position,
/// velocity), no gravity, friction or damping, stepped at a tenth of the critical step until they have
/// left the surface `bounces` times. Returns each shot's energy ratio after its last bounce.
fn bounce_energy(
    nodes: &[[f64; 3]],
    tris: &[[u32; 3]],
    shots: usize,
    bounces: usize,
    start: impl Fn(&mut rand_pcg::Pcg64) -> (Vector3<f64>, Vector3<f64>),
) -> Vec<f64> {
    let mut r = rng(5);
    (0..shots)
        .map(|_| {
            let mut s = Scene::new(
                vec![
                    Material::new("stone", 1e10, 0.25, 0.0, 2700.0),
                    Material::new("fem", 1e10, 0.25, 0.0, 2400.0),
                ],
                Vector3::zeros(),
                0.0,
                1e-3,
            )
            .unwrap();
            s.fem_material = 1;
            s.set_fem_surface(nodes, tris).unwrap();
            let (p, _) = dem::ballast::generator::random_stone(&mut r, 0.045, 0.7, 0.65).unwrap();
            let (x0, v0) = start(&mut r);
            let rotation = random_rotation(&mut r);
            s.add_body(
                p,
                Placement {
                    centroid: x0,
                    rotation,
                },
                0,
            );
            s.bodies[0].vel = v0;
            let w = Vector3::from_fn(|_, _| r.random_range(-10.0..10.0));
            s.bodies[0].set_angvel(w);
            let e0 = s.bodies[0].kinetic_energy();
            let dt = 0.1 * s.critical_dt();
            let (mut left, mut touching) = (0, false);
            for _ in 0..3_000_000 {
                s.step(dt);
                let now = s.pairs.iter().any(|p| p.result.is_some());
                if touching && !now {
                    left += 1;
                    if left == bounces {
                        break;
                    }
                }
                touching = now;
            }
            assert_eq!(left, bounces, "the stone did not bounce {bounces} times");
            s.bodies[0].kinetic_energy() / e0
        })
        .collect()
}

/// Without friction or damping, contact with the FEM surface is elastic: a stone thrown at the edges and
/// corners of a closed FEM block (every edge convex, 90°) and one bounced five times around the inside of a
/// FEM box (every edge concave) leave each contact with the kinetic energy they brought. The prisms meet on
/// the bisectors of the faces, so the contact forces are the gradient of one potential (the module doc of
/// `fem_surface`), and the symplectic step conserves a modified energy that equals the kinetic energy
/// wherever the force is zero: what is left is round-off (measured 2e-11 and 8e-11); asserted to 1e-6.
/// Prisms extruded along the normals, which overlap inside a convex edge (both count the block's corner)
/// and leave a gap inside a concave one, sent the stones off the block's edges with 1.7–43× their energy.
#[test]
fn bounces_off_edges_and_corners_keep_the_energy() {
    let h = 0.06;
    let (nodes, tris) = cube_surface(h, false);
    let outside = bounce_energy(&nodes, &tris, 24, 1, |r| {
        // Aim at a random point of a random edge of the block, from 50 mm out, along a direction near the
        // edge's outward diagonal, at 2 m/s.
        let axis = r.random_range(0..3);
        let mut target = Vector3::from_fn(|_, _| if r.random::<bool>() { h } else { -h });
        target[axis] = r.random_range(-h..h);
        let mut out = target.normalize();
        out[axis] = 0.0;
        let dir =
            (out.normalize() + Vector3::from_fn(|_, _| r.random_range(-0.3..0.3))).normalize();
        (target + 0.05 * dir, -2.0 * dir)
    });
    let (nodes, tris) = cube_surface(0.07, true);
    let inside = bounce_energy(&nodes, &tris, 12, 5, |r| {
        let dir = Vector3::from_fn(|_, _| r.random_range(-1.0..1.0)).normalize();
        (Vector3::zeros(), 2.0 * dir)
    });
    for (what, e) in [("outside the block", outside), ("inside the box", inside)] {
        let worst = e.iter().fold(0.0f64, |m, x| m.max((x - 1.0).abs()));
        println!(
            "{what}: worst |E_after/E_before - 1| = {worst:.2e} over {} shots",
            e.len()
        );
        assert!(worst < 1e-6, "{what}: energy ratios {e:?}");
    }
}
