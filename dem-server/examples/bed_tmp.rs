use dem::Scene;
use dem::contact::Material;
use dem::wall::box_walls;
use nalgebra::Vector3;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let side: f64 = args[2].parse().unwrap();
    let steps: usize = args[3].parse().unwrap();
    let mats = vec![Material::new("ballast", 1e10, 1e-4, 0.6, 2700.0), Material::new("steel", 1e11, 1e-5, 0.4, 7800.0)];
    let mut s = Scene::new(mats, Vector3::new(0.0, 0.0, -9.81), 0.3, 0.002).unwrap();
    for w in box_walls(Vector3::zeros(), Vector3::new(side, side, 1.0), true, 1) { s.add_wall(w); }
    let path = &args[1];
    if path.ends_with(".bin") { s.restore_state(&std::fs::read(path).unwrap()).unwrap(); } else { dem::stones_file::load(&mut s, std::path::Path::new(path)).unwrap(); }
    let dt = s.critical_dt();
    let threads: usize = args.get(4).map_or(1, |t| t.parse().unwrap());
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| { for _ in 0..200 { s.step(dt); } });
    let r0 = s.rebuilds;
    let t = std::time::Instant::now();
    pool.install(|| { for _ in 0..steps { s.step(dt); } });
    let el = t.elapsed();
    let m = s.monitors();
    let walls = s.pairs.iter().filter(|p| matches!(p.other, dem::interaction::Other::Wall(_))).count();
    let wall_c = s.pairs.iter().filter(|p| matches!(p.other, dem::interaction::Other::Wall(_)) && p.result.is_some()).count();
    println!("{:?} per step; pairs {} (walls {walls}, wall contacts {wall_c}), contacts {}, rebuilds {} in {steps} steps", el / steps as u32, s.pairs.len(), m.n_contacts, s.rebuilds - r0);
}
