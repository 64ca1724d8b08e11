//! Mass properties against independent formulas: closed forms for the cube and the regular tetrahedron, and
//! parry's own (independently coded) convex-polyhedron mass properties for a random hull. The decomposition is
//! exact, so only round-off remains: relative 1e-12 for the closed forms (a few dozen operations on O(1) values)
//! and 1e-9 against parry (which accumulates in its own order and frame).

mod common;
use common::*;
use dem::geom::Polyhedron;
use nalgebra::Vector3;
use parry3d_f64::shape::Shape;
use rand::Rng;

#[test]
fn cube_mass_properties() {
    let a = 0.1;
    let (p, place) = Polyhedron::from_vertices(
        &cube_vertices(a)
            .iter()
            .map(|v| v + Vector3::new(1.0, 2.0, 3.0))
            .collect::<Vec<_>>(),
    )
    .unwrap();
    assert!((p.volume - a * a * a).abs() < 1e-12 * a * a * a);
    assert!((place.centroid - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-12);
    let i = a.powi(5) / 6.0; // YADE's check: 1.6667e-6 for a = 0.1
    for k in 0..3 {
        assert!(
            (p.inertia[k] - i).abs() < 1e-12 * i,
            "I{k} = {} vs {i}",
            p.inertia[k]
        );
    }
    assert_eq!(
        p.n_faces(),
        6,
        "coplanar hull triangles are merged into squares"
    );
}

#[test]
fn regular_tetrahedron_mass_properties() {
    let s = 0.05; // edge length
    let base = [
        Vector3::new(1.0, 1.0, 1.0),
        Vector3::new(1.0, -1.0, -1.0),
        Vector3::new(-1.0, 1.0, -1.0),
        Vector3::new(-1.0, -1.0, 1.0),
    ];
    let k = s / (2.0 * 2f64.sqrt());
    let v: Vec<_> = base
        .iter()
        .map(|b| b * k + Vector3::new(0.3, 0.0, -0.2))
        .collect();
    let (p, place) = Polyhedron::from_vertices(&v).unwrap();
    let vol = s.powi(3) / (6.0 * 2f64.sqrt());
    assert!((p.volume - vol).abs() < 1e-12 * vol);
    assert!((place.centroid - Vector3::new(0.3, 0.0, -0.2)).norm() < 1e-14);
    // Regular tetrahedron: isotropic inertia V·s²/20 about the centroid.
    let i = vol * s * s / 20.0;
    for k in 0..3 {
        assert!(
            (p.inertia[k] - i).abs() < 1e-12 * i,
            "I{k} = {} vs {i}",
            p.inertia[k]
        );
    }
}

#[test]
fn random_hull_matches_parry() {
    let mut r = rng(42);
    for _ in 0..10 {
        let pts: Vec<Vector3<f64>> = (0..25)
            .map(|_| {
                Vector3::new(
                    r.random_range(-0.03..0.03),
                    r.random_range(-0.02..0.02),
                    r.random_range(-0.01..0.015),
                )
            })
            .collect();
        let (p, place) = Polyhedron::from_vertices(&pts).unwrap();
        let ppts: Vec<_> = pts
            .iter()
            .map(|v| parry3d_f64::math::Point::from(*v))
            .collect();
        let hull = parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&ppts).unwrap();
        let mp = hull.mass_properties(1.0);
        assert!((mp.mass() - p.volume).abs() < 1e-9 * p.volume);
        assert!((mp.local_com.coords - place.centroid).norm() < 1e-9 * p.radius);
        let mut pi: Vec<f64> = mp.principal_inertia().iter().copied().collect();
        pi.sort_by(f64::total_cmp);
        for (k, pk) in pi.iter().enumerate() {
            let pe = p.inertia[k];
            assert!(
                (pk - pe).abs() < 1e-9 * p.inertia[2],
                "I{k}: parry {pk} vs {pe}"
            );
        }
        // Principal frame: the local vertices rotated back reproduce the input hull.
        let back: Vec<_> = p
            .vertices
            .iter()
            .map(|v| place.rotation * v + place.centroid)
            .collect();
        for b in &back {
            assert!(
                pts.iter().any(|q| (q - b).norm() < 1e-12),
                "vertex {b:?} not an input point"
            );
        }
    }
}
