use dem::Scene;
use dem::contact::Material;
use dem::wall::box_walls;
use nalgebra::Vector3;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let side: f64 = args[2].parse().unwrap();
    let steps: usize = args[3].parse().unwrap();
    let mats = vec![Material::new("ballast", 1e10, 1e-4, 0.6, 2700.0), Material::new("steel", 1e11, 1e-5, 0.4, 7800.0)];
    let mut s0 = Scene::new(mats, Vector3::new(0.0, 0.0, -9.81), 0.3, 0.002).unwrap();
    for w in box_walls(Vector3::zeros(), Vector3::new(side, side, 1.0), true, 1) { s0.add_wall(w); }
    dem::stones_file::load(&mut s0, std::path::Path::new(&args[1])).unwrap();
    let dt0 = s0.critical_dt();
    if let Ok(id) = std::env::var("TRACK") {
        let id: u32 = id.parse().unwrap();
        let mut s = s0.clone();
        let dt = 8.0 * dt0;
        for k in 0..40 {
            for _ in 0..(0.004 / dt) as usize { s.step(dt); }
            let b = &s.bodies[id as usize];
            let pr: Vec<String> = s.pairs.iter().filter(|p| p.a == id || p.other == dem::interaction::Other::Body(id)).filter_map(|p| p.result.map(|r| format!("{}-{:?} V {:.2e} n {:?} fn {:.3e} fs {:.3e} c-x {:?}", p.a, p.other, r.volume, r.normal.as_slice().iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>(), r.fn_.norm(), r.fs.norm(), (r.centroid - b.pos).as_slice().iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>()))).collect();
            println!("t {:.3}: v {:?} w {:?} z {:.5} {:?}", s.time, b.vel.as_slice().iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>(), b.angvel.as_slice().iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>(), b.pos.z, pr);
            let _ = k;
        }
        return;
    }
    if let Ok(id) = std::env::var("ALONE") {
        let id: usize = id.parse().unwrap();
        let mut s = s0.clone();
        for _ in 0..(0.03 / (8.0 * dt0)) as usize { s.step(8.0 * dt0); }
        let b = s.bodies[id].clone();
        let keep_shape = b.shape;
        s.retain_bodies(|x| x.shape == keep_shape);
        s.time = 0.0;
        println!("alone: {} bodies; speed {:.3e} omega {:.3e} z {:.4}", s.bodies.len(), s.bodies[0].vel.norm(), s.bodies[0].angvel.norm(), s.bodies[0].pos.z);
        for k in 0..30 {
            for _ in 0..(0.01 / dt0) as usize { s.step(dt0); }
            let b = &s.bodies[0];
            let m = s.monitors();
            let pr: Vec<String> = s.pairs.iter().filter_map(|p| p.result.map(|r| format!("{:?} V {:.2e} fn {:.3e} fs {:.3e} c-x {:?}", p.other, r.volume, r.fn_.norm(), r.fs.norm(), (r.centroid - b.pos).as_slice().iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>()))).collect();
            println!("t {:.2}: KE {:.3e} v {:.3e} w {:.3e} z {:.5} {:?}", s.time, m.kinetic_energy, b.vel.norm(), b.angvel.norm(), b.pos.z, pr);
            let _ = k;
        }
        return;
    }
    for f in args[4..].iter().map(|x| x.parse::<f64>().unwrap()) {
        let mut s = s0.clone();
        let dt = dt0 * f;
        let mut kmax: f64 = 0.0;
        let mut vmax: f64 = 0.0;
        let t = (steps as f64 * dt0 / dt).ceil() as usize; // same simulated time
        let mut ke = Vec::new();
        for k in 0..t { s.step(dt); let m = s.monitors(); kmax = kmax.max(m.kinetic_energy); vmax = vmax.max(m.max_speed); if k % (t / 10).max(1) == 0 { ke.push(m.kinetic_energy); } if !m.kinetic_energy.is_finite() || m.max_speed > 100.0 { break; } }
        if std::env::var_os("WATCH").is_some() {
            for k in 0..20 {
                for _ in 0..t / 2 { s.step(dt); }
                let m = s.monitors();
                let fastest = s.bodies.iter().enumerate().max_by(|a, b| a.1.vel.norm().total_cmp(&b.1.vel.norm())).unwrap();
                let nc = s.pairs.iter().filter(|p| p.result.is_some() && (p.a as usize == fastest.0 || p.other == dem::interaction::Other::Body(fastest.0 as u32))).count();
                let w = fastest.1.angvel.norm();
                println!("t {:.3}: KE {:.2e} max speed {:.2e} (stone {} at z {:.3}, {} contacts, omega {:.2e}, mass {:.3e})", s.time, m.kinetic_energy, m.max_speed, fastest.0, fastest.1.pos.z, nc, w, fastest.1.mass);
                let _ = k;
            }
        }
        let m = s.monitors();
        println!("dt = {f} x {dt0:.3e} = {dt:.3e}: {t} steps, KE max {kmax:.3e} end {:.3e} J, max speed seen {vmax:.3e} end {:.3e}; KE samples {:?}", m.kinetic_energy, m.max_speed, ke.iter().map(|x| format!("{x:.1e}")).collect::<Vec<_>>());
    }
}
#[allow(dead_code)]
fn unused() {}
