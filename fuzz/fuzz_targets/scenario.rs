//! Fuzzes the scenario readers with arbitrary text: the orchestrator's (`[simulation]`, `[[plot]]`,
//! `[cycles]`, commands), the FEM's `[fem]` table and the DEM's `[dem]` table. Any input must give
//! a scenario or an error naming what is wrong, never a panic, hang or abort.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = std::path::Path::new("fuzz.toml");
    let _ = orchestrator::scenario::Scenario::parse(path, text.to_string());
    if let Ok(file) = fem::Scenario::parse(text)
        && let Some(cfg) = &file.fem
    {
        // Validation of the values that need no mesh.
        let _ = cfg.material.validate("fem.material");
        for (k, l) in cfg.surface_loads.iter().enumerate() {
            let _ = l.function.validate(&format!("fem.surface_loads[{k}].function"));
        }
    }
    if let Ok(file) = toml::from_str::<dem::config::ScenarioFile>(text)
        && let Some(d) = &file.dem
        && let Some(dep) = &d.deposition
    {
        let _ = dep.validate();
    }
});
