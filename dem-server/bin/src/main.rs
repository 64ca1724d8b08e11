//! `dem-server`: the polyhedral DEM as a command-line tool.
//!
//! * `dem-server contact FILE.json` — one contact between two particles, printed as JSON.
//! * `dem-server simulate CONFIG.toml --out DIR [--restart CHECKPOINT]` — a standalone DEM run (deposition,
//!   settling) with VTU/PVD/CSV output, a final stones file and checkpoint.
//! * participant mode (`--run --role dem --config --out`, or `--check`): the adapter in [`participant`].

mod participant;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use dem::config::{DemConfig, RunConfig, read_scenario};
use dem::single_contact::{ContactIn, evaluate};
use dem::standalone::{self, Progress};

#[derive(Parser)]
#[command(
    name = "dem-server",
    version,
    about = "Polyhedral DEM for railway ballast"
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
    /// Participant mode, as the orchestrator starts it (protocol/PROTOCOL.md §1).
    #[command(flatten)]
    participant: protocol::participant::cli::ParticipantArgs,
}

#[derive(Subcommand)]
enum Cmd {
    /// Compute one contact between two particles given in global coordinates and print it as JSON.
    Contact {
        /// Input JSON file.
        file: PathBuf,
    },
    /// Run the DEM alone from the [dem] and [run] tables of a scenario file.
    Simulate {
        /// Scenario file (TOML).
        config: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Resume from a checkpoint written by an earlier run.
        #[arg(long)]
        restart: Option<PathBuf>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| protocol::log_filter("info").into()),
        )
        .with_writer(std::io::stderr)
        // Colours only on a terminal: as a participant, stderr is the run's log file.
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let cli = Cli::parse();
    let r = match cli.cmd {
        None => participant(&cli.participant),
        Some(Cmd::Contact { file }) => contact(&file),
        Some(Cmd::Simulate {
            config,
            out,
            restart,
            quiet,
        }) => simulate(&config, &out, restart.as_deref(), quiet),
    };
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // The library's messages already include their causes; print the context chain without repeats.
            let mut msg = String::new();
            for cause in e.chain() {
                let c = cause.to_string();
                if !msg.contains(&c) {
                    if !msg.is_empty() {
                        msg.push_str(": ");
                    }
                    msg.push_str(&c);
                }
            }
            eprintln!("error: {msg}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn contact(file: &Path) -> Result<()> {
    let text = std::fs::read_to_string(file)
        .with_context(|| format!("{}: cannot read", file.display()))?;
    let input: ContactIn = serde_json::from_str(&text)
        .with_context(|| format!("{}: invalid contact input", file.display()))?;
    let out = evaluate(&input).with_context(|| format!("{}", file.display()))?;
    println!("{}", serde_json::to_string(&out)?);
    Ok(())
}

fn simulate(config: &Path, out: &Path, restart: Option<&Path>, quiet: bool) -> Result<()> {
    let file = read_scenario(config)?;
    let ctx = || format!("{}", config.display());
    let dem_cfg = file
        .dem
        .with_context(|| format!("{}: no [dem] table", ctx()))?;
    let run: RunConfig = file
        .run
        .with_context(|| format!("{}: no [run] table (duration or steps)", ctx()))?;
    cosim_util::threads::worker_pool(dem_cfg.threads, None)
        .map_err(anyhow::Error::msg)?
        .install(|| simulate_on_pool(config, out, restart, quiet, &dem_cfg, &run))
}

/// The standalone run with a progress bar (hidden when `quiet`) and its start and end in the log.
fn simulate_on_pool(
    config: &Path,
    out: &Path,
    restart: Option<&Path>,
    quiet: bool,
    dem_cfg: &DemConfig,
    run: &RunConfig,
) -> Result<()> {
    let mut bar = ProgressBar::hidden();
    let summary = standalone::run(config, dem_cfg, run, out, restart, &mut |p| match p {
        Progress::Started(plan) => {
            tracing::info!(
                stones = plan.stones,
                dt = plan.dt,
                critical = plan.critical_dt,
                steps = plan.steps,
                margin = plan.margin,
                "starting"
            );
            if !quiet {
                bar = ProgressBar::new(plan.steps);
            }
            bar.set_style(
                ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} steps  {per_sec}  ETA {eta}  {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
        }
        Progress::Output(m) => bar.set_message(format!(
            "t={:.4}s KE={:.3e}J contacts={}",
            m.time, m.kinetic_energy, m.n_contacts
        )),
        Progress::Stepped { .. } => bar.inc(1),
        Progress::Finished => bar.finish(),
    })?;
    let (steps, wall, m) = (summary.plan.steps, summary.wall_s, summary.monitors);
    tracing::info!(
        steps,
        wall_s = wall,
        stone_steps_per_s = steps as f64 * summary.plan.stones as f64 / wall,
        kinetic_energy = m.kinetic_energy,
        contacts = m.n_contacts,
        outside = m.outside,
        "done"
    );
    Ok(())
}

/// Participant mode: `--run ID --role dem --config SCENARIO --out DIR`, or `--check`.
fn participant(args: &protocol::participant::cli::ParticipantArgs) -> Result<()> {
    use protocol::participant::cli::Mode;
    if !args.given() {
        bail!(
            "give a subcommand (see --help), or the participant arguments --run/--role/--config/--out"
        );
    }
    match args.mode(protocol::Role::Dem).map_err(anyhow::Error::msg)? {
        Mode::Check { config } => {
            let file = read_scenario(&config)?;
            let cfg = file
                .dem
                .with_context(|| format!("{}: missing [dem] table", config.display()))?;
            let base = config.parent().unwrap_or(Path::new("."));
            let scene = cfg
                .build(base)
                .with_context(|| format!("{}", config.display()))?;
            eprintln!(
                "{}: [dem] ok: {} stones, critical dt {:e} s",
                config.display(),
                scene.bodies.len(),
                scene.critical_dt()
            );
            Ok(())
        }
        Mode::Run {
            run,
            config,
            out,
            transport,
        } => {
            let announce =
                protocol::participant::Announce::new("dem-server", env!("CARGO_PKG_VERSION"));
            // An unreadable file is reported at Setup, through the protocol; here it means defaults.
            let threads = read_scenario(&config)
                .ok()
                .and_then(|f| f.dem)
                .and_then(|d| d.threads);
            let mut solver = participant::DemParticipant::new(&config, &out);
            cosim_util::threads::run_participant(threads, || {
                protocol::participant::driver::run_dem(&run, &transport, &announce, &mut solver)
            })
            .map_err(anyhow::Error::msg)?
            .map_err(|e| anyhow::anyhow!("{e}"))
        }
    }
}
