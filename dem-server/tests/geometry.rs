//! Contact geometry against the closed-form overlaps of cubes (polyhedral-contact.md §6), also under random
//! rigid motions of the pair.
//!
//! Tolerances: clipping is exact in exact arithmetic, so errors are round-off. Coordinates are O(a) and the
//! overlap has size d ≥ a/100, so relative volume errors are O(100·ε·a/d) ≲ 1e-11; we allow 1e-10. Centroids and
//! normals carry O(ε·a/d) round-off too: 1e-10 (absolute, in units of a and for unit vectors).

mod common;
use common::*;
use dem::contact::geometry::{Placed, Scratch, poly_poly};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

struct Case {
    rot_a: Matrix3<f64>,
    pos_a: Vector3<f64>,
    rot_b: Matrix3<f64>,
    pos_b: Vector3<f64>,
    volume: f64,
    centroid: Vector3<f64>,
    normal: Vector3<f64>,
}

fn check(case: &Case, a: f64, label: &str) {
    let c = cube(a);
    let mut s = Scratch::default();
    let mut r = rng(7);
    for trial in 0..25 {
        // trial 0: as built; then random rigid motions of the whole pair.
        let (q, t) = if trial == 0 {
            (UnitQuaternion::identity(), Vector3::zeros())
        } else {
            (
                random_rotation(&mut r),
                Vector3::new(0.3, -1.7, 2.2) * trial as f64,
            )
        };
        let m = mat(&q);
        let pa = Placed {
            shape: &c,
            pos: m * case.pos_a + t,
            rot: m * case.rot_a,
        };
        let pb = Placed {
            shape: &c,
            pos: m * case.pos_b + t,
            rot: m * case.rot_b,
        };
        let g = poly_poly(&pa, &pb, &mut s).unwrap_or_else(|| panic!("{label}: no contact"));
        let rel = (g.volume - case.volume).abs() / case.volume;
        assert!(
            rel < 1e-10,
            "{label} trial {trial}: V = {} vs {} (rel {rel:e})",
            g.volume,
            case.volume
        );
        let dc = (g.centroid - (m * case.centroid + t)).norm() / a;
        assert!(
            dc < 1e-10,
            "{label} trial {trial}: centroid off by {dc:e}·a"
        );
        let dn = (g.normal - m * case.normal).norm();
        assert!(
            dn < 1e-10,
            "{label} trial {trial}: normal {:?} vs {:?}",
            g.normal,
            m * case.normal
        );
        // Swapping A and B flips the normal and keeps V and c.
        let h = poly_poly(&pb, &pa, &mut s).unwrap();
        assert!(
            (h.volume - g.volume).abs() < 1e-10 * case.volume,
            "{label}: V not symmetric"
        );
        assert!(
            (h.normal + g.normal).norm() < 1e-10,
            "{label}: normal not antisymmetric"
        );
    }
}

/// Aligned cubes with flush side faces (shared coplanar faces): V = a²d, centroid mid-slab, exact face normal.
#[test]
fn face_face_overlap() {
    let (a, d) = (0.1, 0.004);
    let case = Case {
        rot_a: Matrix3::identity(),
        pos_a: Vector3::zeros(),
        rot_b: Matrix3::identity(),
        pos_b: Vector3::new(0.0, 0.0, a - d),
        volume: a * a * d,
        centroid: Vector3::new(0.0, 0.0, 0.5 * a - 0.5 * d),
        normal: Vector3::z(),
    };
    check(&case, a, "face-face");
}

/// Aligned cubes flush on the x sides only and offset by 0.3a in y: still a shared-coplanar configuration, so
/// the normal must be the exact face normal (YADE tilts it by rounding-dependent face labels); V = a·0.7a·d.
#[test]
fn partially_flush_face_face_overlap() {
    let (a, d) = (0.1, 0.004);
    let case = Case {
        rot_a: Matrix3::identity(),
        pos_a: Vector3::zeros(),
        rot_b: Matrix3::identity(),
        pos_b: Vector3::new(0.0, 0.3 * a, a - d),
        volume: a * 0.7 * a * d,
        centroid: Vector3::new(0.0, 0.15 * a, 0.5 * a - 0.5 * d),
        normal: Vector3::z(),
    };
    check(&case, a, "partially flush face-face");
}

/// A corner of B (body diagonal vertical) pushed d into A's top face: V = (√3/2)d³, centroid d/4 below the face
/// under the corner, normal = the face normal.
#[test]
fn vertex_face_overlap() {
    let (a, d) = (0.1, 0.01);
    // Rotation taking the body diagonal (1,1,1)/√3 to −z: then the corner (−h,−h,−h)... use the corner (h,h,h)
    // mapped to the bottom.
    let diag = Vector3::new(1.0, 1.0, 1.0).normalize();
    let q = UnitQuaternion::rotation_between(&diag, &-Vector3::z()).unwrap();
    let half_diag = 0.5 * a * 3f64.sqrt();
    let case = Case {
        rot_a: Matrix3::identity(),
        pos_a: Vector3::zeros(),
        rot_b: mat(&q),
        pos_b: Vector3::new(0.01, -0.005, 0.5 * a - d + half_diag),
        volume: 0.5 * 3f64.sqrt() * d * d * d,
        centroid: Vector3::new(0.01, -0.005, 0.5 * a - 0.25 * d),
        normal: Vector3::z(),
    };
    check(&case, a, "vertex-face");
}

/// Crossed edges: A's top edge along x, B's bottom edge along y, pushed together by d: V = 2d³/3, centroid
/// midway between the edges, normal along the push direction.
#[test]
fn edge_edge_overlap() {
    let (a, d) = (0.1, 0.01);
    let qa = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_4);
    let qb = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_4);
    let r = 0.5 * a * 2f64.sqrt(); // centre-to-edge distance
    let case = Case {
        rot_a: mat(&qa),
        pos_a: Vector3::zeros(),
        rot_b: mat(&qb),
        pos_b: Vector3::new(0.0, 0.0, 2.0 * r - d),
        volume: 2.0 * d * d * d / 3.0,
        centroid: Vector3::new(0.0, 0.0, r - 0.5 * d),
        normal: Vector3::z(),
    };
    check(&case, a, "edge-edge");
}

/// Degenerate configurations must give a finite answer or none, never NaN or a panic: touching faces, touching
/// edges, a 1e-9·a overlap, one cube nearly inside another, identical placement.
#[test]
fn degenerate_configurations_are_finite() {
    let a = 0.1;
    let c = cube(a);
    let small = dem::geom::Polyhedron::from_vertices(&cube_vertices(0.5 * a))
        .unwrap()
        .0;
    let mut s = Scratch::default();
    let id = Matrix3::identity();
    let q45 = mat(&UnitQuaternion::from_axis_angle(
        &Vector3::z_axis(),
        std::f64::consts::FRAC_PI_4,
    ));
    let configs: Vec<(Placed, Placed)> = vec![
        (
            Placed {
                shape: &c,
                pos: Vector3::zeros(),
                rot: id,
            },
            Placed {
                shape: &c,
                pos: Vector3::new(0.0, 0.0, a),
                rot: id,
            },
        ),
        (
            Placed {
                shape: &c,
                pos: Vector3::zeros(),
                rot: id,
            },
            Placed {
                shape: &c,
                pos: Vector3::new(a, a, 0.0),
                rot: id,
            },
        ),
        (
            Placed {
                shape: &c,
                pos: Vector3::zeros(),
                rot: id,
            },
            Placed {
                shape: &c,
                pos: Vector3::new(0.0, 0.0, a * (1.0 - 1e-9)),
                rot: id,
            },
        ),
        (
            Placed {
                shape: &c,
                pos: Vector3::zeros(),
                rot: id,
            },
            Placed {
                shape: &small,
                pos: Vector3::new(0.0, 0.0, 1e-12),
                rot: q45,
            },
        ),
        (
            Placed {
                shape: &c,
                pos: Vector3::zeros(),
                rot: id,
            },
            Placed {
                shape: &c,
                pos: Vector3::zeros(),
                rot: id,
            },
        ),
        (
            Placed {
                shape: &c,
                pos: Vector3::zeros(),
                rot: id,
            },
            Placed {
                shape: &c,
                pos: Vector3::new(0.0, 0.0, a - 1e-3),
                rot: q45,
            },
        ),
    ];
    for (k, (pa, pb)) in configs.iter().enumerate() {
        for (x, y) in [(pa, pb), (pb, pa)] {
            if let Some(g) = poly_poly(x, y, &mut s) {
                assert!(
                    g.volume.is_finite() && g.volume > 0.0,
                    "config {k}: V = {}",
                    g.volume
                );
                assert!(
                    g.normal.iter().all(|v| v.is_finite()),
                    "config {k}: normal {:?}",
                    g.normal
                );
                assert!(
                    (g.normal.norm() - 1.0).abs() < 1e-12,
                    "config {k}: normal not unit"
                );
                assert!(g.volume <= x.shape.volume.min(y.shape.volume) * (1.0 + 1e-9));
            }
        }
    }
    // Tiny overlap: V = a²·δ with δ = 1e-9 a is still resolved (snapping tolerance is 1e-12·r).
    let pa = Placed {
        shape: &c,
        pos: Vector3::zeros(),
        rot: id,
    };
    let pb = Placed {
        shape: &c,
        pos: Vector3::new(0.0, 0.0, a * (1.0 - 1e-9)),
        rot: id,
    };
    let g = poly_poly(&pa, &pb, &mut s).expect("tiny overlap found");
    let v = a * a * a * 1e-9;
    // Error: round-off of coordinates O(ε·a) against a depth 1e-9·a gives relative O(1e-7).
    assert!(
        (g.volume - v).abs() < 1e-6 * v,
        "tiny overlap V = {} vs {v}",
        g.volume
    );
    assert!((g.normal - Vector3::z()).norm() < 1e-12);
    // Small cube entirely inside the big one: V = its own volume.
    let pb = Placed {
        shape: &small,
        pos: Vector3::new(0.0, 0.0, 1e-12),
        rot: q45,
    };
    let g = poly_poly(&pa, &pb, &mut s).expect("inclusion found");
    assert!((g.volume - small.volume).abs() < 1e-12 * small.volume);
}
