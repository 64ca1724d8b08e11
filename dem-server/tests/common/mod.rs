#![allow(dead_code)]
//! Helpers shared by the integration tests.

use dem::geom::Polyhedron;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};

/// The 8 corners of a cube of edge a centred at the origin.
pub fn cube_vertices(a: f64) -> Vec<Vector3<f64>> {
    let h = 0.5 * a;
    (0..8)
        .map(|i| {
            Vector3::new(
                if i & 1 == 0 { -h } else { h },
                if i & 2 == 0 { -h } else { h },
                if i & 4 == 0 { -h } else { h },
            )
        })
        .collect()
}

/// A cube of edge a in its principal frame.
pub fn cube(a: f64) -> Polyhedron {
    Polyhedron::from_vertices(&cube_vertices(a)).unwrap().0
}

/// A random rotation, uniform on SO(3).
pub fn random_rotation(rng: &mut rand_pcg::Pcg64) -> UnitQuaternion<f64> {
    let u: [f64; 3] = [rng.random(), rng.random(), rng.random()];
    let (s1, s2) = ((1.0 - u[0]).sqrt(), u[0].sqrt());
    let t = std::f64::consts::TAU;
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        s2 * (t * u[2]).cos(),
        s1 * (t * u[1]).sin(),
        s1 * (t * u[1]).cos(),
        s2 * (t * u[2]).sin(),
    ))
}

pub fn rng(seed: u64) -> rand_pcg::Pcg64 {
    rand_pcg::Pcg64::seed_from_u64(seed)
}

/// Rotation matrix of a unit quaternion.
pub fn mat(q: &UnitQuaternion<f64>) -> Matrix3<f64> {
    q.to_rotation_matrix().into_inner()
}

/// `count` random hulls (the default [`dem::ballast::random_hull::HullSpec`], drawn from `rng`) on a
/// lattice above an open box of footprint side × side (walls "steel"), ready to drop: ballast kn = 1e10
/// N/m³, ks/kn = 1e-4, friction 0.6 rad, density 2700, Cundall damping 0.3, gravity 9.81 m/s².
pub fn hull_heap(rng: &mut rand_pcg::Pcg64, count: usize, side: f64) -> dem::Scene {
    use dem::ballast::generator::lattice_placements;
    use dem::ballast::random_hull::{HullSpec, random_hulls};
    use dem::contact::Material;
    let stones = random_hulls(rng, &HullSpec::default(), count).unwrap();
    let (lo, hi) = (Vector3::zeros(), Vector3::new(side, side, 1.0));
    let places = lattice_placements(rng, &stones, lo, hi);
    let mats = vec![
        Material::new("ballast", 1e10, 1e-4, 0.6, 2700.0),
        Material::new("steel", 1e11, 1e-5, 0.4, 7800.0),
    ];
    let mut s = dem::Scene::new(mats, Vector3::new(0.0, 0.0, -9.81), 0.3, 0.002).unwrap();
    for w in dem::wall::box_walls(lo, hi, true, 1) {
        s.add_wall(w);
    }
    for (p, pl) in stones.into_iter().zip(places) {
        s.add_body(p, pl, 0);
    }
    s
}
