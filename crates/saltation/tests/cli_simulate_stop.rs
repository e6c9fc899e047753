//! `saltation simulate` stopped by a signal while it prepares its bed,
//! through the binary (regression: the flag the Ctrl-C/SIGTERM handler set
//! was read only by the stepping loop, so a run kept preparing its bed,
//! ≈ 1–2 min, until `kill -9`).

#![cfg(unix)]

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Waits up to `limit` for `path` to exist.
fn wait_for(path: &Path, limit: Duration) -> bool {
    let t = Instant::now();
    while t.elapsed() < limit {
        if path.exists() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

#[test]
fn sigterm_during_bed_preparation_ends_the_run_at_once_with_code_130_and_keeps_the_metadata() {
    let root = std::env::temp_dir().join(format!("saltation-stop-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let (out, cache) = (root.join("out"), root.join("beds"));
    // The paper scene with an empty bed cache: preparing its bed takes
    // ≈ 1–2 min, far longer than this test waits for the signal's effect.
    let mut child = Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args([
            "simulate",
            "--duration",
            "0.001",
            "--seed",
            "5",
            "--no-progress",
        ])
        .arg("--out")
        .arg(&out)
        .arg("--bed-cache")
        .arg(&cache)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn saltation");
    // The metadata is written after the handler is installed and before
    // the bed is prepared.
    assert!(
        wait_for(&out.join("metadata.json"), Duration::from_secs(60)),
        "no metadata.json"
    );
    let sent = Instant::now();
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(kill.success());
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for saltation") {
            break s;
        }
        if sent.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("still running 30 s after SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let output = child.wait_with_output().expect("collect output");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(status.code(), Some(130), "stderr: {stderr}");
    assert!(stderr.contains("interrupted"), "stderr: {stderr}");
    assert!(output.stdout.is_empty(), "no result printed");
    assert!(out.join("metadata.json").exists(), "the metadata stays");
    // No bed file, finished or partial, was left in the cache.
    let cached = std::fs::read_dir(&cache).map_or(0, |d| d.count());
    assert_eq!(cached, 0, "nothing cached");
    let _ = std::fs::remove_dir_all(&root);
}
