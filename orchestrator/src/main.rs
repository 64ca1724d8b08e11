//! `orchestrator`: launches a coupled DEM–FEM run from a scenario file and drives it in lockstep.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use protocol::{Role, RunId};

use orchestrator::exit::{Exit, RunError};
use orchestrator::scenario::Scenario;
use orchestrator::{launch, resume, session, signals};

#[derive(Parser)]
#[command(
    version,
    about = "Runs coupled DEM–FEM simulations described by a scenario file"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario.
    Run {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Run folder (default: runs/<scenario name>-<run id>). Must not exist or be empty.
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        how: How,
    },
    /// Continue an interrupted or failed run from its latest checkpoint, in the same run folder.
    Resume {
        /// The run folder of the earlier run.
        run_dir: PathBuf,
        #[command(flatten)]
        how: How,
    },
    /// Validate a scenario: the orchestrator's part, then each participant's (`--check`).
    Check {
        /// The scenario file (TOML).
        scenario: PathBuf,
    },
}

/// How to run, for `run` and `resume` alike.
#[derive(clap::Args)]
struct How {
    /// Run id used in shared-memory names (default: generated, unique on this machine).
    #[arg(long)]
    run_id: Option<String>,
    /// No progress bar; only warnings and errors on the terminal.
    #[arg(long, short)]
    quiet: bool,
    /// Wall time between coupled checkpoints (s), instead of the scenario's
    /// `simulation.checkpoint_period` (default 300); 0 turns them off.
    #[arg(long, value_name = "SECONDS", value_parser = period)]
    checkpoint_period: Option<std::time::Duration>,
}

fn period(s: &str) -> Result<std::time::Duration, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("'{s}' is not a number of seconds"))?;
    std::time::Duration::try_from_secs_f64(v)
        .map_err(|_| format!("'{s}' is not a non-negative number of seconds"))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.command {
        Cmd::Run { scenario, out, how } => run(&scenario, out, how),
        Cmd::Resume { run_dir, how } => resume_run(&run_dir, how),
        Cmd::Check { scenario } => check(&scenario),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{}", e.message);
            eprintln!("error: {}", e.message);
            ExitCode::from(e.exit as u8)
        }
    }
}

fn load(path: &Path) -> Result<Scenario, RunError> {
    Scenario::load(path).map_err(|e| RunError::new(Exit::BadScenario, e.to_string()))
}

fn run(path: &Path, out: Option<PathBuf>, how: How) -> Result<(), RunError> {
    let sc = load(path)?;
    let run_id = new_run_id(how.run_id.clone())?;
    let out = out.unwrap_or_else(|| {
        let stem = sc
            .path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        PathBuf::from("runs").join(format!("{stem}-{run_id}"))
    });
    if out.exists()
        && std::fs::read_dir(&out)
            .map(|mut d| d.next().is_some())
            .unwrap_or(true)
    {
        return Err(RunError::new(
            Exit::Internal,
            format!(
                "run folder {} exists and is not empty; choose another --out",
                out.display()
            ),
        ));
    }
    execute(&sc, out, run_id, &how, None)
}

fn resume_run(run_dir: &Path, how: How) -> Result<(), RunError> {
    let bad = |m: String| RunError::new(Exit::BadScenario, m);
    let scenario = resume::scenario_of(run_dir).map_err(bad)?;
    let from = resume::latest(run_dir).map_err(bad)?;
    let sc = load(&scenario)?;
    execute(
        &sc,
        run_dir.to_path_buf(),
        new_run_id(how.run_id.clone())?,
        &how,
        Some(from),
    )
}

fn new_run_id(given: Option<String>) -> Result<RunId, RunError> {
    match given {
        Some(r) => RunId::new(&r).map_err(|e| RunError::new(Exit::Internal, e.to_string())),
        None => Ok(RunId::generate()),
    }
}

/// Runs (or resumes) in the run folder `out`.
fn execute(
    sc: &Scenario,
    out: PathBuf,
    run_id: RunId,
    how: &How,
    resume: Option<resume::Resume>,
) -> Result<(), RunError> {
    let quiet = how.quiet;
    std::fs::create_dir_all(out.join("logs")).map_err(|e| {
        RunError::new(
            Exit::Internal,
            format!("cannot create {}: {e}", out.display()),
        )
    })?;
    // Participants may change their working folder: give them absolute paths.
    let out = std::fs::canonicalize(&out)
        .map_err(|e| RunError::new(Exit::Internal, format!("{}: {e}", out.display())))?;
    init_logging(
        &out.join("logs").join("orchestrator.log"),
        quiet,
        resume.is_some(),
    )?;
    signals::install();
    match &resume {
        None => {
            tracing::info!(scenario = %sc.path.display(), run = %run_id, out = %out.display(), "starting run")
        }
        Some(r) => {
            tracing::info!(scenario = %sc.path.display(), run = %run_id, out = %out.display(), step = r.step, "resuming run")
        }
    }
    let opts = session::RunOptions {
        out: out.clone(),
        run_id,
        quiet,
        resume,
        checkpoint_period: how.checkpoint_period,
    };
    let summary = session::run(sc, &opts)?;
    println!(
        "finished {} steps of {:e} s ({:e} s simulated) in {:.2} s wall, {:.1} steps/s; outputs in {}",
        summary.steps,
        summary.dt,
        summary.simulated,
        summary.wall.as_secs_f64(),
        summary.steps_per_second,
        out.display()
    );
    for line in &summary.report {
        println!("  {line}");
    }
    Ok(())
}

/// Logs to stderr (level from RUST_LOG, default info; warnings only with --quiet) and, in full,
/// to the run folder's orchestrator.log.
fn init_logging(file: &Path, quiet: bool, append: bool) -> Result<(), RunError> {
    use tracing_subscriber::prelude::*;
    use tracing_subscriber::{EnvFilter, fmt};
    let f = std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .append(append)
        .truncate(!append)
        .open(file)
        .map_err(|e| {
            RunError::new(
                Exit::Internal,
                format!("cannot create {}: {e}", file.display()),
            )
        })?;
    let term = EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        EnvFilter::new(protocol::log_filter(if quiet { "warn" } else { "info" }))
    });
    tracing_subscriber::registry()
        .with(
            fmt::layer()
                .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
                .with_writer(std::io::stderr)
                .with_filter(term),
        )
        .with(
            fmt::layer()
                .with_ansi(false)
                .with_writer(std::sync::Mutex::new(f))
                .with_filter(EnvFilter::new(protocol::log_filter("info"))),
        )
        .init();
    Ok(())
}

/// Validates the orchestrator's part, then runs each participant with `--check`.
fn check(path: &Path) -> Result<(), RunError> {
    let sc = load(path)?;
    let mut failures = Vec::new();
    for role in Role::ALL {
        let cmdline = launch::command_line(role, &sc.commands[role.index()], sc.dir())
            .map_err(|m| RunError::new(Exit::BadScenario, format!("{}: {m}", sc.path.display())))?;
        let out = std::process::Command::new(&cmdline[0])
            .args(&cmdline[1..])
            .arg("--role")
            .arg(role.as_str())
            .arg("--config")
            .arg(&sc.path)
            .arg("--check")
            .stdin(std::process::Stdio::null())
            .output()
            .map_err(|e| {
                RunError::new(
                    Exit::BadScenario,
                    format!("cannot run the {role} participant '{}': {e}", cmdline[0]),
                )
            })?;
        let text = String::from_utf8_lossy(&out.stderr).trim().to_string();
        if out.status.success() {
            println!("{role}: ok");
        } else {
            failures.push(format!("{role}: {text}"));
        }
    }
    if failures.is_empty() {
        println!("{}: ok", sc.path.display());
        Ok(())
    } else {
        Err(RunError::new(Exit::BadScenario, failures.join("\n")))
    }
}
