//! The orchestrator of coupled DEM–FEM runs as a library: scenario loading, launching, the lockstep
//! driver, the run folder and its derived outputs. The `orchestrator` binary is a thin command line
//! over it; the library also serves the fuzz targets (`fuzz/`) and tests.
//!
//! One run ([`session::run`]): the run folder ([`run_folder`]), the participants' start
//! ([`launch`]), the protocol's phases around the steps ([`handshake`]), the time step
//! ([`timestep`]), the steps of both schemes with their status checks ([`stepping`]), the monitor
//! series ([`monitors`]), coupled checkpoints ([`checkpoints`]; resuming: [`resume`]), and the
//! reports derived when it is over ([`reports`]: cycles, plots, summary).

mod checkpoints;
mod diagnosis;
pub mod exit;
mod handshake;
pub mod launch;
pub mod monitors;
pub mod reports;
pub mod resume;
mod run_folder;
pub mod scenario;
pub mod session;
pub mod signals;
mod stepping;
mod timestep;
pub mod transport;
