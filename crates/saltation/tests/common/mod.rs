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
    let written = child
        .stdin
        .take()
        .expect("piped stdin")
        .write_all(stdin.as_bytes());
    // A command given files may exit before it would read standard input:
    // the write then fails with a broken pipe, which is not the test's
    // business (it made this helper fail now and then).
    if let Err(e) = written {
        assert_eq!(e.kind(), std::io::ErrorKind::BrokenPipe, "write stdin: {e}");
    }
    child.wait_with_output().expect("wait for saltation")
}
