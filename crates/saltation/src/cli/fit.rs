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

/// Power-law fit of a sample as the JSON object `saltation fit --json`
/// prints (temporary stand-in until `saltation fit` lands: always an error).
pub fn fit_json(_sample: &[f64], _discrete: bool) -> Result<serde_json::Value, CliError> {
    Err(CliError::Input(
        "power-law fitting not available in this build".into(),
    ))
}
