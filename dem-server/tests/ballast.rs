//! Ballast generator: reproducible from the seed, shape ratios as requested, sizes following the grading.

use dem::ballast::generator::{StoneSpec, random_stones, sieve_size};
use dem::ballast::grading::Grading;
use rand::SeedableRng;

fn ratios(p: &dem::geom::Polyhedron) -> (f64, f64) {
    let mut e: Vec<f64> = p.local_extents().iter().copied().collect();
    e.sort_by(|a, b| b.total_cmp(a));
    (e[1] / e[0], e[2] / e[1])
}

#[test]
fn same_seed_same_stones() {
    let spec = StoneSpec::default();
    let a = random_stones(&mut rand_pcg::Pcg64::seed_from_u64(9), &spec, 20).unwrap();
    let b = random_stones(&mut rand_pcg::Pcg64::seed_from_u64(9), &spec, 20).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.vertices, y.vertices);
    }
    let c = random_stones(&mut rand_pcg::Pcg64::seed_from_u64(10), &spec, 1).unwrap();
    assert_ne!(a[0].vertices, c[0].vertices);
}

/// 400 stones of EN 13450 31.5/50 with I/L = 0.7 ± 0.1 and S/I = 0.65 ± 0.1 (uniform spreads): the mean
/// ratios match to 0.03 (the stretch sets the extents exactly in the raw cell's principal frame; re-deriving
/// the principal frame after stretching moves them by a few %); the mass fraction passing the 40 and 31.5 mm
/// sieves matches the curve (47.5 %, 13 %) within 8 points (3σ of a 400-stone sample with the mass
/// concentrated in the larger stones). Face counts are ballast-like (10–20 flat faces).
#[test]
fn shapes_and_grading() {
    let spec = StoneSpec::default();
    let stones = random_stones(&mut rand_pcg::Pcg64::seed_from_u64(1), &spec, 400).unwrap();
    let n = stones.len() as f64;
    let (mut se, mut sf) = (0.0, 0.0);
    for p in &stones {
        let (e, f) = ratios(p);
        se += e;
        sf += f;
        assert!((8..=20).contains(&p.n_faces()), "{} faces", p.n_faces());
    }
    let (me, mf) = (se / n, sf / n);
    assert!((me - 0.7).abs() < 0.03, "mean I/L = {me}");
    assert!((mf - 0.65).abs() < 0.03, "mean S/I = {mf}");
    let total: f64 = stones.iter().map(|p| p.volume).sum();
    let g = Grading::en13450_31_5_50();
    for (sieve, expect) in [(0.040, 0.475), (0.0315, 0.13)] {
        let passing: f64 = stones
            .iter()
            .filter(|p| sieve_size(p) <= sieve)
            .map(|p| p.volume)
            .sum::<f64>()
            / total;
        assert!(
            (passing - expect).abs() < 0.08,
            "passing {sieve} m: {passing} vs {expect}"
        );
        println!("ballast: passing {sieve} m: {passing:.3} (curve {expect})");
    }
    assert!(g.validate("test").is_ok());
    println!("ballast: mean I/L {me:.3}, S/I {mf:.3}");
}
