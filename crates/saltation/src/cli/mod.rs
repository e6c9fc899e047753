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

/// The column of a table that holds the values (`--column` of `saltation
/// bursts` and `saltation fit`): a number counted from 1, or a name of the
/// table's header line.
///
/// ```
/// use saltation::cli::Column;
///
/// assert_eq!("2".parse::<Column>(), Ok(Column::Index(1)));
/// assert_eq!("crossings".parse::<Column>(), Ok(Column::Name("crossings".into())));
/// assert!("0".parse::<Column>().is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Column {
    /// The column at this position counted from 0 (`--column 2` is `Index(1)`).
    Index(usize),
    /// The column whose field in the header line is this name.
    Name(String),
}

impl std::str::FromStr for Column {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        match s.parse::<usize>() {
            Ok(0) => Err("columns are counted from 1".to_owned()),
            Ok(n) => Ok(Self::Index(n - 1)),
            Err(_) if s.is_empty() => {
                Err("give a column number (from 1) or a header name".to_owned())
            }
            Err(_) => Ok(Self::Name(s.to_owned())),
        }
    }
}

impl Column {
    /// The position (from 0) of this column in a table whose first line has
    /// the fields `header`; a name not among them is an error that lists
    /// them.
    pub(crate) fn position(&self, header: &[&str]) -> Result<usize, String> {
        match self {
            Self::Index(i) => Ok(*i),
            Self::Name(name) => header
                .iter()
                .position(|h| h.trim_matches('"') == name)
                .ok_or_else(|| {
                    format!(
                        "no column named {name:?} in the first line ({})",
                        header.join(", ")
                    )
                }),
        }
    }
}

/// The fields of a line of a table: split at commas if it has any, else at
/// semicolons, else at white space.
pub(crate) fn fields(line: &str) -> Vec<&str> {
    if line.contains(',') {
        line.split(',').map(str::trim).collect()
    } else if line.contains(';') {
        line.split(';').map(str::trim).collect()
    } else {
        line.split_whitespace().collect()
    }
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
