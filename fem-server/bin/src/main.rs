//! `fem-server`: the explicit FEM solver's command line: `solve` (standalone run), `mesh`,
//! `info`, and participant mode (the adapter in [`participant`]).

mod participant;

use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "fem-server",
    version,
    about = "Explicit FEM (linear tetrahedra) for the FEM-DEM co-simulation"
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Participant mode, as the orchestrator starts it (protocol/PROTOCOL.md §1).
    #[command(flatten)]
    participant: protocol::participant::cli::ParticipantArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Run the FEM alone: the scenario's `[fem]` and `[run]` tables.
    Solve {
        /// Scenario TOML file.
        config: PathBuf,
        /// Output folder (VTU/PVD, CSV history, checkpoints).
        #[arg(long)]
        out: PathBuf,
        /// Resume from this checkpoint (written by an earlier `solve` of the same scenario).
        #[arg(long)]
        resume: Option<PathBuf>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Build the model and print mesh size, mass and critical step as JSON.
    Info {
        /// Scenario TOML file.
        config: PathBuf,
    },
    /// Write the mesh of the scenario's `[fem] mesh` (file or generator, without the box `sets`)
    /// as a Gmsh 2.2 ASCII file, e.g. for another FEM participant.
    Mesh {
        /// Scenario TOML file.
        config: PathBuf,
        /// Output `.msh` file.
        #[arg(long)]
        out: PathBuf,
    },
}

fn main() -> std::process::ExitCode {
    match real_main() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // The messages name file, line and key; no backtrace noise for users.
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn real_main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                tracing_subscriber::EnvFilter::new(protocol::log_filter("info"))
            }),
        )
        .with_writer(std::io::stderr)
        // Colours only on a terminal: as a participant, stderr is the run's log file.
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let cli = Cli::parse();
    let Some(command) = cli.command else {
        return participant(&cli.participant);
    };
    match command {
        Command::Solve {
            config,
            out,
            resume,
            quiet,
        } => {
            let scenario = fem::Scenario::load(&config)?;
            let bar = indicatif::ProgressBar::new(0);
            if quiet {
                bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
            }
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} steps  {per_sec}  ETA {eta}",
                )
                .context("progress bar template")?,
            );
            let summary =
                fem::standalone::run(&scenario, &out, resume.as_deref(), &mut |done, total| {
                    bar.set_length(total);
                    bar.set_position(done);
                })
                .with_context(|| format!("solve {}", config.display()))?;
            bar.finish_and_clear();
            println!("{}", serde_json::to_string_pretty(&summary)?);
        }
        Command::Mesh { config, out } => {
            let scenario = fem::Scenario::load(&config)?;
            let mesh = fem::model::source_mesh(scenario.fem()?, &scenario.base_dir)
                .with_context(|| format!("{}", config.display()))?;
            fem::mesh::gmsh::write_msh22(&mesh, &out)?;
        }
        Command::Info { config } => {
            let file = |e| participant::in_file(&config, e);
            let scenario = fem::Scenario::load(&config).map_err(file)?;
            let cfg = scenario.fem().map_err(file)?;
            let model = fem::Model::from_config(cfg, &scenario.base_dir).map_err(file)?;
            let interface = fem::Interface::new(model.mesh(), &cfg.interface).map_err(file)?;
            let info = serde_json::json!({
                "nodes": model.mesh().n_nodes(),
                "tets": model.mesh().n_tets(),
                "volume_m3": model.mesh().volume(),
                "mass_kg": model.total_mass(),
                "interface_nodes": interface.len(),
                "interface_triangles": interface.triangles.len(),
                "critical_dt_s": model.critical_dt(),
                "stability_limit_s": model.stability_limit_raw(),
                "min_height_m": model.min_height(),
                "parts": model.mesh().part_names(),
            });
            println!("{}", serde_json::to_string_pretty(&info)?);
        }
    }
    Ok(())
}

/// Participant mode: `--run ID --role fem --config SCENARIO --out DIR`, or `--check`.
fn participant(args: &protocol::participant::cli::ParticipantArgs) -> anyhow::Result<()> {
    use protocol::participant::cli::Mode;
    if !args.given() {
        anyhow::bail!(
            "give a subcommand (see --help), or the participant arguments --run/--role/--config/--out"
        );
    }
    match args.mode(protocol::Role::Fem).map_err(anyhow::Error::msg)? {
        Mode::Check { config } => {
            let file = |e| participant::in_file(&config, e);
            let scenario = fem::Scenario::load(&config).map_err(file)?;
            let cfg = scenario.fem().map_err(file)?;
            let model = fem::Model::from_config(cfg, &scenario.base_dir).map_err(file)?;
            let interface = fem::Interface::new(model.mesh(), &cfg.interface).map_err(file)?;
            participant::monitors(&cfg.output).map_err(file)?;
            eprintln!(
                "{}: [fem] ok: {} nodes, {} tets, {} interface nodes, critical dt {:e} s",
                config.display(),
                model.mesh().n_nodes(),
                model.mesh().n_tets(),
                interface.len(),
                model.critical_dt()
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
                protocol::participant::Announce::new("fem-server", env!("CARGO_PKG_VERSION"));
            let mut solver = participant::FemParticipant::new(&config, &out);
            cosim_util::threads::run_participant(None, || {
                protocol::participant::driver::run_fem(&run, &transport, &announce, &mut solver)
            })
            .map_err(anyhow::Error::msg)?
            .map_err(|e| anyhow::anyhow!("{e}"))
        }
    }
}
