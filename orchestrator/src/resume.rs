//! Coupled checkpoints on the orchestrator's side: the metadata file of each checkpoint
//! (`checkpoints/step-N/run.toml`), the run folder's record of its scenario (`run.toml`), and
//! finding the latest checkpoint to resume from.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Format version of the orchestrator's checkpoint metadata; an incompatible one is refused.
pub const CHECKPOINT_FORMAT_VERSION: u32 = 1;

/// `checkpoints/step-N/run.toml`: where the run stood when the checkpoint was taken.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointMeta {
    pub format: String,
    pub version: u32,
    /// Completed steps (the resumed run starts with step `step`).
    pub step: u64,
    /// Simulated time after those steps (s).
    pub time: f64,
    /// The run's time step, the coupling window (s); a resumed run keeps it.
    pub dt: f64,
    /// "serial" or "parallel".
    pub scheme: String,
    /// Sub-steps of the DEM and the FEM per window (1 without sub-cycling, and in checkpoints
    /// written before sub-cycling existed); a resumed run keeps them.
    #[serde(default = "one")]
    pub dem_substeps: u32,
    #[serde(default = "one")]
    pub fem_substeps: u32,
}

fn one() -> u32 {
    1
}

/// `run.toml` at the top of a run folder.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRecord {
    /// Absolute path of the scenario file the run was started from (its relative paths, e.g.
    /// meshes and stone files, are relative to it).
    pub scenario: PathBuf,
}

/// Where a resumed run starts.
#[derive(Debug, Clone)]
pub struct Resume {
    pub step: u64,
    pub time: f64,
    pub dt: f64,
    /// Sub-steps per window, by [`protocol::Role::index`].
    pub substeps: [u32; 2],
    /// The checkpoint folder the participants restore from.
    pub dir: PathBuf,
}

pub fn scheme_name(s: protocol::Scheme) -> &'static str {
    match s {
        protocol::Scheme::Serial => "serial",
        protocol::Scheme::Parallel => "parallel",
    }
}

/// Writes the checkpoint's metadata into its (still partial) folder.
pub fn write_meta(dir: &Path, meta: &CheckpointMeta) -> Result<(), String> {
    let text = toml::to_string(meta).map_err(|e| e.to_string())?;
    cosim_io::write_atomic(&dir.join("run.toml"), text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", dir.join("run.toml").display()))
}

/// The latest complete checkpoint of a run folder.
pub fn latest(run_dir: &Path) -> Result<Resume, String> {
    let ck = run_dir.join("checkpoints");
    let entries =
        std::fs::read_dir(&ck).map_err(|e| format!("{}: no checkpoints ({e})", ck.display()))?;
    let mut best: Option<(u64, PathBuf)> = None;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        // Partial checkpoints (".step-N.partial") never get this name.
        if let Some(n) = name
            .strip_prefix("step-")
            .and_then(|n| n.parse::<u64>().ok())
            && best.as_ref().is_none_or(|(b, _)| n > *b)
        {
            best = Some((n, e.path()));
        }
    }
    let (n, dir) =
        best.ok_or_else(|| format!("{}: no complete checkpoint (step-N folder)", ck.display()))?;
    let path = dir.join("run.toml");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let meta: CheckpointMeta =
        toml::from_str(&text).map_err(|e| format!("{}: {}", path.display(), e.message()))?;
    if meta.format != "cosim-checkpoint" || meta.version != CHECKPOINT_FORMAT_VERSION {
        return Err(format!(
            "{}: checkpoint format '{}' version {}, this orchestrator reads 'cosim-checkpoint' version {CHECKPOINT_FORMAT_VERSION}",
            path.display(),
            meta.format,
            meta.version
        ));
    }
    if meta.step != n
        || meta.dt.is_nan()
        || meta.dt <= 0.0
        || meta.dem_substeps == 0
        || meta.fem_substeps == 0
    {
        return Err(format!(
            "{}: inconsistent checkpoint metadata (step {}, dt {}, sub-steps {} and {})",
            path.display(),
            meta.step,
            meta.dt,
            meta.dem_substeps,
            meta.fem_substeps
        ));
    }
    Ok(Resume {
        step: meta.step,
        time: meta.time,
        dt: meta.dt,
        substeps: [meta.dem_substeps, meta.fem_substeps],
        dir,
    })
}

/// Reads the run record and checks that the scenario file is unchanged since the run started.
pub fn scenario_of(run_dir: &Path) -> Result<PathBuf, String> {
    let path = run_dir.join("run.toml");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let rec: RunRecord =
        toml::from_str(&text).map_err(|e| format!("{}: {}", path.display(), e.message()))?;
    let copy = std::fs::read(run_dir.join("scenario.toml"))
        .map_err(|e| format!("{}: {e}", run_dir.join("scenario.toml").display()))?;
    let now = std::fs::read(&rec.scenario).map_err(|e| {
        format!(
            "the run's scenario {} cannot be read: {e}",
            rec.scenario.display()
        )
    })?;
    if now != copy {
        return Err(format!(
            "{} changed since the run started (compare with {}); a resumed run would not continue the same simulation",
            rec.scenario.display(),
            run_dir.join("scenario.toml").display()
        ));
    }
    Ok(rec.scenario)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latest_complete_checkpoint_is_found_and_versions_are_checked() {
        let d = tempfile::tempdir().unwrap();
        let ck = d.path().join("checkpoints");
        for (name, step) in [("step-5", 5), ("step-10", 10), (".step-15.partial", 15)] {
            std::fs::create_dir_all(ck.join(name)).unwrap();
            let meta = CheckpointMeta {
                format: "cosim-checkpoint".into(),
                version: CHECKPOINT_FORMAT_VERSION,
                step,
                time: step as f64 * 1e-3,
                dt: 1e-3,
                scheme: "serial".into(),
                dem_substeps: 1,
                fem_substeps: 4,
            };
            write_meta(&ck.join(name), &meta).unwrap();
        }
        let r = latest(d.path()).unwrap();
        assert_eq!(
            (r.step, r.dir.file_name().unwrap().to_str().unwrap()),
            (10, "step-10")
        );
        assert_eq!(r.substeps, [1, 4]);
        let old = "format = \"cosim-checkpoint\"\nversion = 99\nstep = 10\ntime = 0.01\ndt = 0.001\nscheme = \"serial\"\n";
        std::fs::write(ck.join("step-10").join("run.toml"), old).unwrap();
        let e = latest(d.path()).unwrap_err();
        assert!(
            e.contains("version 99") && e.contains("reads 'cosim-checkpoint' version 1"),
            "{e}"
        );
    }
}
