//! The orchestrator of coupled DEM–FEM runs as a library: scenario loading, launching, the lockstep
//! driver, the run folder and its derived outputs. The `orchestrator` binary is a thin command line
//! over it; the library also serves the fuzz targets (`fuzz/`) and tests.

pub mod cycles;
pub mod exit;
pub mod launch;
pub mod lockstep;
pub mod plots;
pub mod resume;
pub mod scenario;
pub mod signals;
