//! `saltation simulate` (scaffolding: the issue that owns this subcommand replaces this file).

use std::io::Write;

use super::CliError;

/// Arguments of `saltation simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {}

/// Runs `saltation simulate`.
pub fn run(_args: &SimulateArgs, _out: &mut dyn Write) -> Result<(), CliError> {
    Err(CliError::Input(
        "`saltation simulate` has not landed yet in this build".to_owned(),
    ))
}
