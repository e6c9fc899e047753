//! Shared helpers for the cross-crate integration and validation tests of the
//! saltation workspace. The tests themselves are the `[[test]]` targets of
//! this package (`tests/*.rs`).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};

use saltation::SceneConfig;
use saltation::bed::{cache_path, settled_bed};

/// The folder where the tests cache their settled beds (under `target/`, so
/// a second test run reuses them).
pub fn bed_cache() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../target/saltation-test-beds"
    ))
}

/// Makes sure `scene`'s bed for `seed` is in [`bed_cache`], preparing it at
/// most once per process: tests running at the same time that need the same
/// bed wait for the first one's preparation (a paper-box bed costs about
/// 50 s of CPU: settling and conditioning) instead of preparing it twice, and
/// then load it from the cache. Beds of other seeds or scenes are prepared
/// concurrently. Returns the preparation's error as text.
pub fn ensure_cached_bed(scene: &SceneConfig, seed: u64) -> Result<(), String> {
    type Once = Arc<OnceLock<Result<(), String>>>;
    static BEDS: Mutex<BTreeMap<PathBuf, Once>> = Mutex::new(BTreeMap::new());
    let cache = bed_cache();
    let path = cache_path(scene, seed, &cache).map_err(|e| e.to_string())?;
    let once = BEDS
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
        .entry(path)
        .or_default()
        .clone();
    once.get_or_init(|| {
        settled_bed(scene, seed, &cache)
            .map(|_| ())
            .map_err(|e| e.to_string())
    })
    .clone()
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
