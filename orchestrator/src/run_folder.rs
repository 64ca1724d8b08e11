//! The run folder before the participants start: `logs/`, `dem/` and `fem/`; for a new run the
//! copy of the scenario (`scenario.toml`) and the record of where it came from (`run.toml`, read
//! by `orchestrator resume`); and the run id (`run-id`), written again by every resumed run.

use std::path::Path;

use protocol::RunId;

use crate::exit::{Exit, RunError};
use crate::resume;
use crate::scenario::Scenario;

/// Prepares the run folder `out`; `resuming` leaves the scenario copy and record of the first run.
pub(crate) fn prepare(
    sc: &Scenario,
    out: &Path,
    run_id: &RunId,
    resuming: bool,
) -> Result<(), RunError> {
    let io = |what: &str, e: std::io::Error| RunError::new(Exit::Internal, format!("{what}: {e}"));
    for d in ["logs", "dem", "fem"] {
        std::fs::create_dir_all(out.join(d))
            .map_err(|e| io(&format!("cannot create {}", out.join(d).display()), e))?;
    }
    if !resuming {
        std::fs::write(out.join("scenario.toml"), &sc.text)
            .map_err(|e| io("cannot copy the scenario", e))?;
        let record = toml::to_string(&resume::RunRecord {
            scenario: sc.path.clone(),
        })
        .map_err(|e| RunError::new(Exit::Internal, e.to_string()))?;
        std::fs::write(out.join("run.toml"), record).map_err(|e| io("cannot write run.toml", e))?;
    }
    std::fs::write(out.join("run-id"), run_id.as_str())
        .map_err(|e| io("cannot write run-id", e))?;
    Ok(())
}
