//! Profiling driver: steps a bed from a stones file in an open box, on the calling thread.
//! `bed_driver FILE SIDE_X SIDE_Y WARM STEPS`: loads FILE (material "ballast", box 0..SIDE m), takes WARM
//! steps to rebuild the shear histories and warm starts, then STEPS more (the part to profile, e.g. under
//! `valgrind --tool=callgrind --toggle-collect=...` or `perf record`), and prints the pair counts.

use dem::contact::Material;
use dem::interaction::Other;
use dem::wall::box_walls;
use nalgebra::Vector3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize| args.get(i).ok_or(format!("argument {i} missing"));
    let (file, sx, sy): (&str, f64, f64) = (arg(1)?, arg(2)?.parse()?, arg(3)?.parse()?);
    let (warm, steps): (usize, usize) = (arg(4)?.parse()?, arg(5)?.parse()?);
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
        for _ in 0..steps {
            s.step(dt);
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
    Ok(())
}
