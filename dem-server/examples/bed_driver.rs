//! Profiling driver: steps a bed from a stones file in an open box, on the calling thread.
//! `bed_driver FILE SIDE_X SIDE_Y WARM STEPS`: loads FILE (material "ballast", box 0..SIDE m), takes WARM
//! steps to rebuild the shear histories and warm starts, then STEPS more (the part to profile, e.g. under
//! `valgrind --tool=callgrind --toggle-collect=...` or `perf record`) in five timed rounds of STEPS / 5
//! (STEPS a multiple of five, at least five), and prints the pair counts, a digest of the positions and the
//! best and mean wall time per step.

use dem::contact::Material;
use dem::interaction::Other;
use dem::wall::box_walls;
use nalgebra::Vector3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize| args.get(i).ok_or(format!("argument {i} missing"));
    let (file, sx, sy): (&str, f64, f64) = (arg(1)?, arg(2)?.parse()?, arg(3)?.parse()?);
    let (warm, steps): (usize, usize) = (arg(4)?.parse()?, arg(5)?.parse()?);
    // Five timed rounds, so that a noisy machine's best round can be told from its mean.
    let rounds = 5;
    if steps < rounds || steps % rounds != 0 {
        return Err(format!("STEPS is {steps}: it must be a positive multiple of {rounds}").into());
    }
    let per_round = steps / rounds;
    let mats = vec![
        Material::new("ballast", 1e10, 1e-4, 0.6, 2700.0),
        Material::new("steel", 1e11, 1e-5, 0.4, 7800.0),
    ];
    let mut s = dem::Scene::new(mats, Vector3::new(0.0, 0.0, -9.81), 0.3, 0.002)?;
    let (lo, hi) = (Vector3::zeros(), Vector3::new(sx, sy, 1.0));
    for w in box_walls(lo, hi, true, 1) {
        s.add_wall(w);
    }
    dem::stones_file::load(&mut s, std::path::Path::new(file))?;
    let dt = s.critical_dt();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(|| {
        for _ in 0..warm {
            s.step(dt);
        }
    });
    // The profiled steps alone, timed (wall time of this thread).
    let mut best = f64::INFINITY;
    let mut total = 0.0;
    pool.install(|| {
        for _ in 0..rounds {
            let t0 = std::time::Instant::now();
            for _ in 0..per_round {
                s.step(dt);
            }
            let per = t0.elapsed().as_secs_f64() / per_round as f64;
            best = best.min(per);
            total += per;
        }
    });
    let stone = |p: &&dem::interaction::Pair| matches!(p.other, Other::Body(_));
    let contacts = s.pairs.iter().filter(|p| p.result.is_some()).count();
    let kept = s.pairs.iter().filter(|p| p.warm.topology.is_some()).count();
    let apart = s
        .pairs
        .iter()
        .filter(stone)
        .filter(|p| p.result.is_none())
        .count();
    // A digest of every stone's position bits: equal digests mean bit-identical trajectories.
    let digest = s
        .bodies
        .iter()
        .flat_map(|b| b.pos.iter())
        .fold(0xcbf29ce484222325u64, |h, x| {
            (h ^ x.to_bits()).wrapping_mul(0x100000001b3)
        });
    println!(
        "{} pairs, {contacts} in contact ({kept} with a kept structure), {apart} stone pairs apart; positions digest {digest:016x}",
        s.pairs.len()
    );
    println!(
        "step: best round {:.1} µs, mean {:.1} µs ({rounds} rounds of {per_round} steps at dt {dt:e} s)",
        best * 1e6,
        total / rounds as f64 * 1e6,
    );
    Ok(())
}
