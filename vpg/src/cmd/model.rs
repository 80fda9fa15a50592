//! `vpg model`: building and inspecting reduced models. Each subcommand lives in its own
//! module (`model_reduce`, ...); this file only holds the group.

use clap::Subcommand;

use crate::cli::{CliError, GlobalArgs};

#[derive(Subcommand)]
pub enum ModelCommand {
    /// Craig-Bampton reduction of your own K and M (Matrix Market or Nastran OP4), then
    /// orthogonalization.
    Reduce(super::model_reduce::ReduceArgs),
}

pub fn run(cmd: ModelCommand, g: &GlobalArgs) -> Result<(), CliError> {
    match cmd {
        ModelCommand::Reduce(a) => super::model_reduce::run(a, g),
    }
}
