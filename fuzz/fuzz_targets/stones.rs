//! Fuzzes the DEM's stones-file reader (JSON vertex lists with poses, FORMATS.md) with arbitrary
//! bytes, then the critical time step of what it read (inertia, face areas and lever arms of
//! each hull): any input must give stones or an error naming the file and the stone, never a
//! panic, hang or abort.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let ballast = dem::contact::material::Material::new("ballast", 1e10, 1e-4, 0.6, 2700.0);
    let Ok(mut scene) =
        dem::scene::Scene::new(vec![ballast], nalgebra::Vector3::zeros(), 0.3, 1e-3)
    else {
        return;
    };
    if dem::stones_file::load_bytes(&mut scene, std::path::Path::new("fuzz.json"), data).is_ok() {
        let _ = scene.critical_dt();
    }
});
