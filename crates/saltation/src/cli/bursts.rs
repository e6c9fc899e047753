//! `saltation bursts` (scaffolding: the issue that owns this subcommand replaces this file).

use std::io::Write;

use super::CliError;

/// Arguments of `saltation bursts`.
#[derive(Debug, clap::Args)]
pub struct BurstsArgs {}

/// Runs `saltation bursts`.
pub fn run(_args: &BurstsArgs, _out: &mut dyn Write) -> Result<(), CliError> {
    Err(CliError::Input(
        "`saltation bursts` has not landed yet in this build".to_owned(),
    ))
}
