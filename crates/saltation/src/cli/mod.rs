//! The `saltation` command line: one binary, four subcommands.
//!
//! Each subcommand lives in its own module with a `clap::Args` struct and a
//! `run` function that writes its report to the given writer, so that the
//! subcommands can be tested without spawning a process.
//!
//! ```
//! use clap::Parser;
//! use saltation::cli::Cli;
//!
//! let cli = Cli::try_parse_from(["saltation", "--help"]);
//! assert!(cli.is_err()); // clap reports --help as an "error" that prints help
//! ```

use std::io::Write;

use clap::{Parser, Subcommand};

pub mod bursts;
pub mod checkpoint;
pub mod fit;
pub mod simulate;

/// Aeolian saltation near the threshold of motion: simulate the paper's
/// scene, detect bursts in any time series, fit power laws to any sample.
#[derive(Debug, Parser)]
#[command(name = "saltation", version, about)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands of `saltation`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the paper's scene (Carneiro, Rasmussen & Herrmann 2015).
    Simulate(simulate::SimulateArgs),
    /// Fit a power law to a sample (Clauset, Shalizi & Newman 2009).
    Fit(fit::FitArgs),
    /// Detect bursts in a time series (or several records, pooled) and report sizes and waiting times.
    Bursts(bursts::BurstsArgs),
    /// Show what a run's checkpoint holds and whether this build continues it bit for bit.
    Checkpoint(checkpoint::CheckpointArgs),
}

impl Cli {
    /// Runs the chosen subcommand, writing its report to `out`.
    pub fn run(&self, out: &mut dyn Write) -> Result<(), CliError> {
        match &self.command {
            Command::Simulate(args) => simulate::run(args, out),
            Command::Fit(args) => fit::run(args, out),
            Command::Bursts(args) => bursts::run(args, out),
            Command::Checkpoint(args) => checkpoint::run(args, out),
        }
    }
}

/// Why a subcommand failed. The binary prints it and exits non-zero.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Reading or writing a file (or stdin/stdout) failed.
    #[error("{path}: {source}")]
    Io {
        /// The file, `-` for stdin or stdout.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The input or the flags are invalid; the message says what and where.
    #[error("{0}")]
    Input(String),
    /// A library of the workspace rejected the request.
    #[error(transparent)]
    Library(#[from] Box<dyn std::error::Error + Send + Sync>),
    /// Ctrl-C or SIGTERM stopped the command before it had a result to
    /// write (a run stopped while its bed was prepared); what was written
    /// before stays.
    #[error("{0}")]
    Interrupted(String),
}

impl CliError {
    /// The process exit code for this error: 2 for bad input, 130 (the
    /// shell's code for SIGINT) when interrupted, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Interrupted(_) => 130,
            CliError::Io { .. } | CliError::Library(_) => 1,
        }
    }
}
