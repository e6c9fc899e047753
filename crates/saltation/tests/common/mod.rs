//! Shared by the CLI integration tests: runs the built `saltation` binary.

use std::io::Write;
use std::process::{Command, Output, Stdio};

/// Runs `saltation <subcommand> <args…>` with `stdin` written to its
/// standard input and returns its exit status, stdout and stderr.
pub fn run_saltation(subcommand: &str, args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_saltation"))
        .arg(subcommand)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn saltation");
    child
        .stdin
        .take()
        .expect("piped stdin")
        .write_all(stdin.as_bytes())
        .expect("write stdin");
    child.wait_with_output().expect("wait for saltation")
}
