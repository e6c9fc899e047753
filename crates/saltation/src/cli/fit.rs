//! `saltation fit` (scaffolding: the issue that owns this subcommand replaces this file).

use std::io::Write;

use super::CliError;

/// Arguments of `saltation fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {}

/// Runs `saltation fit`.
pub fn run(_args: &FitArgs, _out: &mut dyn Write) -> Result<(), CliError> {
    Err(CliError::Input(
        "`saltation fit` has not landed yet in this build".to_owned(),
    ))
}
