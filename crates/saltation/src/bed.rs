//! The settled bed (saltation_physics.md §8): the DEM crate's pour-and-settle
//! of polydisperse grains under gravity with contacts and no wind, cached on
//! disk per scene and seed so that a sweep reuses one packing and varies only
//! the tracer streams.
//!
//! ```no_run
//! use saltation::bed::settled_bed;
//! use saltation::SceneConfig;
//!
//! let scene = SceneConfig::paper();
//! let cache = std::env::temp_dir().join("saltation-beds");
//! let (bed, from_cache) = settled_bed(&scene, 1, &cache).unwrap();
//! println!("{} grains, from cache: {from_cache}", bed.radius.len());
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::DVec3;
use saltation_dem::{
    BedSpec, DemError, LinearSpringDashpot, SimConfig, SleepConfig, Status,
    prepare_bed as dem_prepare_bed,
};

use crate::scene::SceneConfig;

/// A packing: centres, radii and (optionally) the engine statuses at the end
/// of settling (asleep grains start asleep).
#[derive(Debug, Clone, PartialEq)]
pub struct Bed {
    /// Centres (m).
    pub position: Vec<DVec3>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Statuses at the end of settling.
    pub status: Option<Vec<Status>>,
    /// Whether the settling criterion was met (beds prepared here always
    /// meet it: preparation fails otherwise; kept for beds read from files).
    pub settled: bool,
    /// Simulated settling time (s).
    pub settling_time: f64,
}

/// Why the bed could not be prepared or loaded.
#[derive(Debug, thiserror::Error)]
pub enum BedError {
    /// The DEM engine rejected the setup.
    #[error("bed preparation: {0}")]
    Dem(#[from] DemError),
    /// The cache file could not be read or written.
    #[error("bed cache {path}: {message}")]
    Cache {
        /// The cache file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The scene leaves no room for the bed.
    #[error("bed preparation: {0}")]
    Geometry(String),
}

/// Settles the scene's bed with the DEM crate's pour-and-settle
/// ([`saltation_dem::prepare_bed`], saltation_physics.md §8): the scene's
/// grains (mean diameter, σ_D, density, layers, footprint) and contacts,
/// gravity, no wind; damped at `bed_damping`, then undamped for the last
/// 0.1 s; done when the fastest grain is slower than 1e-4 m/s and the kinetic
/// energy below 1e-3 N m g D (an error after `bed_max_time`).
pub fn prepare_bed(scene: &SceneConfig, seed: u64) -> Result<Bed, BedError> {
    let [lx, ly, lz] = scene.box_size();
    let mut spec = BedSpec::paper(lx, lz, seed);
    spec.layers = scene.bed_layers;
    spec.mean_diameter = scene.diameter;
    spec.sigma = scene.diameter_sigma;
    spec.density = scene.grain_density;
    spec.gravity = scene.gravity;
    spec.damping = scene.bed_damping;
    spec.max_time = scene.bed_max_time;
    let law = LinearSpringDashpot::new(scene.stiffness, scene.restitution, scene.friction)?
        .with_tangential_stiffness(scene.stiffness_ratio * scene.stiffness)?;
    let config = SimConfig {
        dt: Some(scene.dt),
        // The DEM's default thresholds, whatever the scene's: a sweep over the
        // sleeping thresholds shares one packing (they are not in the cache key).
        sleep: scene.sleep.then(SleepConfig::default),
        ..SimConfig::default()
    };
    let prepared = dem_prepare_bed(&spec, law, config)?;
    let p = prepared.simulation.particles();
    let top = p
        .position()
        .iter()
        .zip(p.radius())
        .map(|(x, r)| x.y + r)
        .fold(0.0, f64::max);
    if top >= 0.8 * ly {
        return Err(BedError::Geometry(format!(
            "the settled bed reaches {top} m, too close to the box top {ly} m"
        )));
    }
    Ok(Bed {
        position: p.position().to_vec(),
        radius: p.radius().to_vec(),
        status: Some(p.status().to_vec()),
        settled: true,
        settling_time: prepared.settle_time,
    })
}

/// The parameters a packing depends on, as a stable text key.
fn cache_key(scene: &SceneConfig, seed: u64) -> String {
    let key = serde_json::json!({
        "box_d": scene.box_d,
        "bed_layers": scene.bed_layers,
        "bed_damping": scene.bed_damping,
        "bed_max_time": scene.bed_max_time,
        "diameter": scene.diameter,
        "diameter_sigma": scene.diameter_sigma,
        "grain_density": scene.grain_density,
        "stiffness": scene.stiffness,
        "stiffness_ratio": scene.stiffness_ratio,
        "restitution": scene.restitution,
        "friction": scene.friction,
        "dt": scene.dt,
        "gravity": scene.gravity,
        "sleep": scene.sleep,
        "seed": seed,
        "format": 2,
    });
    key.to_string()
}

fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The cache file of a scene's bed for `seed`.
pub fn cache_path(scene: &SceneConfig, seed: u64, cache_dir: &Path) -> PathBuf {
    cache_dir.join(format!(
        "bed-{:016x}-seed{seed}.csv",
        fnv1a(&cache_key(scene, seed))
    ))
}

/// Writes a bed as CSV (`diameter,x,y,z,status`, SI) with the key as a
/// comment line.
pub fn save_bed(bed: &Bed, key: &str, path: &Path) -> Result<(), BedError> {
    let err = |e: std::io::Error| BedError::Cache {
        path: path.to_owned(),
        message: e.to_string(),
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(err)?;
    }
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp).map_err(err)?);
        writeln!(w, "# saltation settled bed; key {key}").map_err(err)?;
        writeln!(w, "# settled {} after {} s", bed.settled, bed.settling_time).map_err(err)?;
        writeln!(w, "diameter,x,y,z,status").map_err(err)?;
        for (i, (p, r)) in bed.position.iter().zip(&bed.radius).enumerate() {
            let s = bed.status.as_ref().map_or(0, |s| s[i] as u8);
            writeln!(w, "{},{},{},{},{}", 2.0 * r, p.x, p.y, p.z, s).map_err(err)?;
        }
        w.flush().map_err(err)?;
    }
    std::fs::rename(&tmp, path).map_err(err)
}

/// Reads a bed written by [`save_bed`]; the key line must match `key`.
pub fn load_bed(key: &str, path: &Path) -> Result<Bed, BedError> {
    let bad = |message: String| BedError::Cache {
        path: path.to_owned(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let mut lines = text.lines();
    let first = lines.next().unwrap_or("");
    if first.strip_prefix("# saltation settled bed; key ") != Some(key) {
        return Err(bad("key mismatch".to_owned()));
    }
    let info = lines.next().unwrap_or("");
    let settled = info.contains("settled true");
    let settling_time = info
        .rsplit(" after ")
        .next()
        .and_then(|t| t.trim_end_matches(" s").parse().ok())
        .unwrap_or(0.0);
    let _header = lines.next();
    let mut bed = Bed {
        position: Vec::new(),
        radius: Vec::new(),
        status: Some(Vec::new()),
        settled,
        settling_time,
    };
    for (k, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| -> Result<f64, BedError> {
            f.get(i)
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("line {}: bad field {i}", k + 4)))
        };
        let d = num(0)?;
        bed.radius.push(0.5 * d);
        bed.position.push(DVec3::new(num(1)?, num(2)?, num(3)?));
        let s = match f.get(4).map(|s| s.trim()) {
            Some("1") => Status::Asleep,
            Some("2") => Status::Fixed,
            _ => Status::Awake,
        };
        if let Some(st) = &mut bed.status {
            st.push(s);
        }
    }
    if bed.radius.is_empty() {
        return Err(bad("no grains".to_owned()));
    }
    Ok(bed)
}

/// The settled bed of `scene` for `seed`: loaded from `cache_dir` when a
/// matching file exists, else prepared and saved there. Returns whether it
/// came from the cache.
pub fn settled_bed(
    scene: &SceneConfig,
    seed: u64,
    cache_dir: &Path,
) -> Result<(Bed, bool), BedError> {
    let key = cache_key(scene, seed);
    let path = cache_path(scene, seed, cache_dir);
    if path.exists()
        && let Ok(bed) = load_bed(&key, &path)
    {
        return Ok((bed, true));
    }
    let bed = prepare_bed(scene, seed)?;
    save_bed(&bed, &key, &path)?;
    Ok((bed, false))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bed_cache_round_trips_and_rejects_another_key() {
        let dir = std::env::temp_dir().join(format!("saltation-bed-test-{}", std::process::id()));
        let bed = Bed {
            position: vec![DVec3::new(1e-4, 2e-4, 3e-4), DVec3::new(4e-4, 5e-4, 6e-4)],
            radius: vec![1e-4, 1.1e-4],
            status: Some(vec![Status::Asleep, Status::Awake]),
            settled: true,
            settling_time: 0.25,
        };
        let path = dir.join("b.csv");
        save_bed(&bed, "k1", &path).unwrap();
        let back = load_bed("k1", &path).unwrap();
        assert_eq!(back, bed);
        assert!(load_bed("k2", &path).is_err());
    }
}
