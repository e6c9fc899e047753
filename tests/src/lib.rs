//! Shared helpers for the cross-crate integration and validation tests of the
//! saltation workspace. The tests themselves are the `[[test]]` targets of
//! this package (`tests/*.rs`).

use std::path::PathBuf;

use saltation::SceneConfig;

/// The folder where the tests cache their settled beds (under `target/`, so
/// a second test run reuses them).
pub fn bed_cache() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../target/saltation-test-beds"
    ))
}

/// A tiny scene for fast tests: the paper's physics in a 10 × 60 × 5 D box
/// with 3 bed layers (about 160 grains).
pub fn tiny_scene() -> SceneConfig {
    let mut s = SceneConfig::small(10.0, 5.0, 3.0);
    s.box_d[1] = 60.0;
    s.camera_window_d = [2.0, 60.0];
    s
}

/// A fresh, empty output folder under `target/` for one test.
pub fn out_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../target/saltation-test-out"
    ))
    .join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}
