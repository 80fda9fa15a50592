//! `vpg`: the command-line tool. Each command group lives in `cmd/<group>.rs`; this file
//! only parses the command line, dispatches, and turns errors into the contract's exit codes
//! (0 success, 1 the job ran but failed, 2 bad usage or bad input).

mod cli;
mod cmd;

use clap::{Parser, Subcommand};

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
    /// Reduced models: Craig-Bampton reduction of your own FE matrices.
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
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // clap prints help/version with exit 0 and usage errors with exit 2.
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
    };
    std::process::exit(cli::finish(result, &g));
}
