//! `vpg`: the command-line tool. Each command group lives in `cmd/<group>.rs`; this file
//! only parses the command line, dispatches, and turns errors into the contract's exit codes
//! (0 success, 1 the job ran but failed, 2 bad usage or bad input).

mod cli;
mod cmd;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "vpg",
    version,
    about = "Virtual proving ground and real-time HIL shaker-rig controller",
    long_about = "vpg generates and checks road surfaces, builds reduced modal vehicle models, \
                  runs them in a fixed-step 1 kHz real-time core driving (virtual) rig actuators \
                  over CAN, and turns the logged modal coordinates into stress and fatigue damage."
)]
struct Cli {
    #[command(flatten)]
    global: cli::GlobalArgs,
    #[command(subcommand)]
    command: Command,
}

// One variant per command group; the group's module owns its arguments and its work.
#[derive(Subcommand)]
enum Command {
    /// The main job end to end on embedded defaults: roads, the default car, rig runs over
    /// the loopback bus, LCA stress and damage, and an HTML report.
    Demo(cmd::demo::DemoArgs),
    /// Tire model study (seed section 5.2): point, ring and flex tires on one road.
    #[command(subcommand)]
    Tires(cmd::tires::TiresCommand),
    /// The rig controller: run a model on a road at 1 kHz against the rig's actuators.
    #[command(subcommand)]
    Rig(cmd::rig::RigCommand),
    /// Read run logs: summary and export.
    #[command(subcommand)]
    Log(cmd::log::LogCommand),
    /// Modal vehicle models: build one from a vehicle config, inspect a model file, reduce
    /// your own FE matrices (Craig-Bampton), and the BiW modal study.
    #[command(subcommand)]
    Model(cmd::model::ModelCommand),
    /// Fatigue of plain signals: rainflow counting and Palmgren-Miner damage.
    #[command(subcommand)]
    Fatigue(cmd::fatigue::FatigueCommand),
    /// Road surfaces: generate, ISO 8608 PSD check, 4-poster drive files.
    #[command(subcommand)]
    Road(cmd::road::RoadCommand),
    /// Stress and fatigue damage of a flexible component from a run log.
    Stress(cmd::stress::StressArgs),
    /// Durability campaigns: a schedule of events × speeds × tires × variants as jobs, run
    /// here (-j N), on Slurm or Kubernetes, resumed, and summed into a damage report.
    #[command(subcommand)]
    Campaign(cmd::campaign::CampaignCommand),
}

/// Every command of the tree accepts negative numbers as values (`--speed-kmh -50` is a
/// value the command then judges, not an unknown flag `-5`).
fn allow_negative_numbers(cmd: clap::Command) -> clap::Command {
    let names: Vec<String> = cmd
        .get_subcommands()
        .map(|c| c.get_name().to_string())
        .collect();
    names
        .iter()
        .fold(cmd.allow_negative_numbers(true), |cmd, n| {
            cmd.mut_subcommand(n, allow_negative_numbers)
        })
}

fn main() {
    let parsed = allow_negative_numbers(Cli::command())
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m));
    let cli = match parsed {
        Ok(c) => c,
        Err(e) => {
            // Help and version print and exit 0. A usage error exits 2; under `--json` it is
            // also the one JSON object on stdout, as every other error.
            let json = std::env::args_os().any(|a| a == "--json");
            if json && e.use_stderr() {
                let _ = e.print();
                let text = e.to_string();
                let first = text.lines().next().unwrap_or("usage error");
                cli::print_json_error(first.trim_start_matches("error: "), 2);
                std::process::exit(2);
            }
            e.exit();
        }
    };
    let g = cli.global;
    let result: Result<(), cli::CliError> = match cli.command {
        Command::Demo(a) => cmd::demo::run(a, &g),
        Command::Tires(c) => cmd::tires::run(c, &g),
        Command::Rig(c) => cmd::rig::run(c, &g),
        Command::Log(c) => cmd::log::run(c, &g),
        Command::Model(c) => cmd::model::run(c, &g),
        Command::Fatigue(c) => cmd::fatigue::run(c, &g),
        Command::Road(c) => cmd::road::run(c, &g),
        Command::Stress(a) => cmd::stress::run(a, &g),
        Command::Campaign(c) => cmd::campaign::run(c, &g),
    };
    std::process::exit(cli::finish(result, &g));
}
