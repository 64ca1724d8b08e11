//! Random stone pairs: never NaN or a panic; A∩B and B∩A agree (volume, centroid, opposite normal); the volume
//! agrees with an independent Monte Carlo estimate.

mod common;
use common::*;
use dem::ballast::generator::random_stone;
use dem::contact::geometry::{Placed, Scratch, poly_poly};
use nalgebra::{Matrix3, Vector3};
use rand::Rng;

fn inside(p: &Placed, x: &Vector3<f64>) -> bool {
    let l = p.rot.transpose() * (x - p.pos);
    p.shape
        .normals
        .iter()
        .zip(&p.shape.offsets)
        .all(|(n, d)| n.dot(&l) <= *d)
}

/// 2000 random pairs at random relative placements (from deep inclusion to separation). Swapping A and B
/// changes the whole clipping path, so agreement to round-off (1e-9 relative in V and centroid, 1e-6 in the
/// normal, whose eigen-problem conditioning amplifies round-off) is a strong consistency check.
#[test]
fn random_pairs_are_consistent() {
    let mut r = rng(21);
    let mut s = Scratch::default();
    let mut hits = 0;
    for _ in 0..2000 {
        let (ea, fa, sb) = (
            r.random_range(0.5..1.0),
            r.random_range(0.5..1.0),
            r.random_range(0.01..0.06),
        );
        let (a, _) = random_stone(&mut r, 0.04, ea, fa).unwrap();
        let (b, _) = random_stone(&mut r, sb, 0.7, 0.65).unwrap();
        let ra: Matrix3<f64> = mat(&random_rotation(&mut r));
        let rb: Matrix3<f64> = mat(&random_rotation(&mut r));
        let dir = dem::ballast::generator::unit_vector(&mut r);
        let dist = r.random_range(0.0..1.1) * (a.radius + b.radius);
        let pa = Placed {
            shape: &a,
            pos: Vector3::new(0.5, -0.2, 1.0),
            rot: ra,
        };
        let pb = Placed {
            shape: &b,
            pos: pa.pos + dir * dist,
            rot: rb,
        };
        let g = poly_poly(&pa, &pb, &mut s);
        let h = poly_poly(&pb, &pa, &mut s);
        match (g, h) {
            (Some(g), Some(h)) => {
                hits += 1;
                let vmin = a.volume.min(b.volume);
                assert!(g.volume.is_finite() && g.volume > 0.0 && g.volume <= vmin * (1.0 + 1e-9));
                assert!(
                    (g.volume - h.volume).abs() <= 1e-9 * vmin,
                    "V {} vs {}",
                    g.volume,
                    h.volume
                );
                assert!((g.centroid - h.centroid).norm() <= 1e-9 * a.radius);
                assert!(
                    (g.normal + h.normal).norm() < 1e-6,
                    "{:?} vs {:?}",
                    g.normal,
                    h.normal
                );
                assert!(inside(&pa, &g.centroid) || g.volume < 1e-12 * vmin);
            }
            (None, None) => {}
            // Contacts below round-off in volume may be seen from one side only.
            (Some(x), None) | (None, Some(x)) => assert!(
                x.volume < 1e-12 * a.volume.min(b.volume),
                "one-sided V = {}",
                x.volume
            ),
        }
    }
    assert!(hits > 750, "only {hits} overlapping pairs");
}

/// Monte Carlo volume of A∩B with 200 000 uniform points in A's bounding box: the relative standard error is
/// √((1−p)/(pN)) for a hit fraction p; we require agreement within 4 standard errors.
#[test]
fn volume_matches_monte_carlo() {
    let mut r = rng(5);
    let mut s = Scratch::default();
    let mut checked = 0;
    while checked < 4 {
        let (a, _) = random_stone(&mut r, 0.04, 0.7, 0.65).unwrap();
        let (b, _) = random_stone(&mut r, 0.04, 0.7, 0.65).unwrap();
        let pa = Placed {
            shape: &a,
            pos: Vector3::zeros(),
            rot: mat(&random_rotation(&mut r)),
        };
        let dir = dem::ballast::generator::unit_vector(&mut r);
        let pb = Placed {
            shape: &b,
            pos: dir * 0.5 * (a.radius + b.radius),
            rot: mat(&random_rotation(&mut r)),
        };
        let Some(g) = poly_poly(&pa, &pb, &mut s) else {
            continue;
        };
        let h = a.radius;
        let n = 200_000;
        let mut hit = 0usize;
        for _ in 0..n {
            let x = Vector3::new(
                r.random_range(-h..h),
                r.random_range(-h..h),
                r.random_range(-h..h),
            );
            if inside(&pa, &x) && inside(&pb, &x) {
                hit += 1;
            }
        }
        let vbox = 8.0 * h * h * h;
        let p = hit as f64 / n as f64;
        if p < 0.002 {
            continue;
        }
        let v_mc = p * vbox;
        let se = ((1.0 - p) / (p * n as f64)).sqrt();
        assert!(
            (g.volume - v_mc).abs() < 4.0 * se * v_mc,
            "V = {:e}, MC {:e} ± {:.2}%",
            g.volume,
            v_mc,
            100.0 * se
        );
        checked += 1;
    }
}

/// Fuzzing found two elongated, nearly flat hulls (up to 80 : 1) whose faces have nearly collinear
/// corners: round-off classified a face's corners in and out alternately, and the cut polygon
/// overran its buffer (a panic). The input is kept in `fuzz/seeds/contact/`; it must now give a
/// finite contact (or none).
#[test]
fn elongated_hulls_found_by_fuzzing_do_not_panic() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fuzz/seeds/contact/regression-elongated-hulls.json"
    );
    let text = std::fs::read(path).unwrap();
    let input: dem::single_contact::ContactIn = serde_json::from_slice(&text).unwrap();
    let out = dem::single_contact::evaluate(&input).unwrap();
    assert!(out.volume.is_finite() && out.volume >= 0.0, "{out:?}");
    assert!(
        out.centroid
            .iter()
            .chain(&out.normal)
            .chain(&out.normal_force)
            .chain(&out.shear_force)
            .all(|x| x.is_finite()),
        "{out:?}"
    );
}
