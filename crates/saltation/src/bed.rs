//! The settled bed (saltation_physics.md §8): the DEM crate's pour-and-settle
//! of polydisperse grains under gravity with contacts and no wind, cached on
//! disk per scene and seed so that a sweep reuses one packing and varies only
//! the tracer streams.
//!
//! A prepared bed keeps the engine's whole state at the end of settling (the
//! DEM checkpoint: residual velocities and spins, the pair list with its
//! tangential springs, the wall springs, the sleeping counters), and so does
//! the cache: a run from a cached bed is bit for bit the run from the bed
//! prepared in memory, and both continue the settling with the springs it
//! left loaded (not from zero tangential springs).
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
    BedSpec, DemError, LinearSpringDashpot, PreparedBed, SimBox, SimConfig, SleepConfig, Status,
    prepare_bed as dem_prepare_bed,
};

use crate::scene::SceneConfig;

/// A packing: centres, radii and (optionally) the engine statuses at the end
/// of settling (asleep grains start asleep), and (optionally) the engine's
/// whole state.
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
    /// The DEM checkpoint at the end of settling (`saltation_dem`'s format:
    /// velocities, spins, the pair list with the tangential springs, the wall
    /// springs, the sleeping counters). When present, a
    /// [`Simulation`](crate::Simulation) continues from it exactly — its
    /// clock set to 0 and its box height to the scene's — and `position`,
    /// `radius` and `status` are copies of its particles, for reading; when
    /// absent the run starts from the positions at rest with no springs.
    pub state: Option<Vec<u8>>,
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
    /// The bed's engine state does not fit the scene (another footprint,
    /// skin or grain count) or is not a checkpoint this build reads.
    #[error("bed state: {0}")]
    State(String),
}

/// Settles the scene's bed with the DEM crate's pour-and-settle
/// ([`saltation_dem::prepare_bed`], saltation_physics.md §8): the scene's
/// grains (mean diameter, σ_D, density, layers, footprint) and contacts,
/// gravity, no wind; damped at `bed_damping`, then undamped for the last
/// 0.1 s; done when the fastest grain is slower than 1e-4 m/s and the kinetic
/// energy below 1e-3 N m g D (an error after `bed_max_time`).
pub fn prepare_bed(scene: &SceneConfig, seed: u64) -> Result<Bed, BedError> {
    let prepared = prepare_engine(scene, seed)?;
    let p = prepared.simulation.particles();
    let mut state = Vec::new();
    prepared.simulation.save_checkpoint(&mut state)?;
    Ok(Bed {
        position: p.position().to_vec(),
        radius: p.radius().to_vec(),
        status: Some(p.status().to_vec()),
        settled: true,
        settling_time: prepared.settle_time,
        state: Some(state),
    })
}

/// The DEM crate's prepared bed behind [`prepare_bed`] (the settled engine
/// itself, with its packing fraction and residual speeds), e.g. to continue
/// the settling in memory.
pub fn prepare_engine(
    scene: &SceneConfig,
    seed: u64,
) -> Result<PreparedBed<LinearSpringDashpot>, BedError> {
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
    Ok(prepared)
}

/// The engine a run of `scene` starts from, restored from a bed's `state`
/// (a saltation-dem checkpoint of `grains` grains) with the run's `law` and
/// `config`: the clock is reset to t = 0 (step 0); the time step, box height,
/// broad phase, skin and sleeping thresholds become the run's (a different
/// skin rebuilds the pair list at the first step, carrying the tangential
/// springs over); the footprint must be the run's. Everything else —
/// velocities, spins, statuses, tangential and wall springs, sleeping
/// counters (when the thresholds are the same) — continues bit for bit.
pub fn restore_engine(
    scene: &SceneConfig,
    state: &[u8],
    grains: usize,
    law: LinearSpringDashpot,
    config: SimConfig,
) -> Result<saltation_dem::Simulation<LinearSpringDashpot>, BedError> {
    let bad = |m: String| BedError::State(m);
    let mut dem = saltation_dem::Simulation::load_checkpoint(state, law)?;
    if dem.particles().len() != grains {
        return Err(bad(format!(
            "the state holds {} grains, the bed {grains}",
            dem.particles().len()
        )));
    }
    let [lx, ly, lz] = scene.box_size();
    dem.restart(SimBox::new(lx, ly, lz)?, config)
        .map_err(|e| bad(format!("the bed does not fit the scene: {e}")))?;
    Ok(dem)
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
        // 3: the engine state (contact histories) is cached, not only positions
        "format": 3,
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
        "bed-{:016x}-seed{seed}.bed",
        fnv1a(&cache_key(scene, seed))
    ))
}

/// Writes a bed to `path` (atomically, through a temporary file): two text
/// lines (the key, the settling outcome), then either `state N` and the N
/// bytes of the engine checkpoint, or — for a bed without state — CSV rows
/// `diameter,x,y,z,status` (SI).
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
        match &bed.state {
            Some(state) => {
                writeln!(w, "state {}", state.len()).map_err(err)?;
                w.write_all(state).map_err(err)?;
            }
            None => {
                writeln!(w, "diameter,x,y,z,status").map_err(err)?;
                for (i, (p, r)) in bed.position.iter().zip(&bed.radius).enumerate() {
                    let s = bed.status.as_ref().map_or(0, |s| s[i] as u8);
                    writeln!(w, "{},{},{},{},{}", 2.0 * r, p.x, p.y, p.z, s).map_err(err)?;
                }
            }
        }
        w.flush().map_err(err)?;
    }
    std::fs::rename(&tmp, path).map_err(err)
}

/// Splits off the first line of `b` (without its newline).
fn split_line(b: &[u8]) -> (&[u8], &[u8]) {
    match b.iter().position(|&c| c == b'\n') {
        Some(i) => (&b[..i], &b[i + 1..]),
        None => (b, &[]),
    }
}

/// Reads a bed written by [`save_bed`]; the key line must match `key`.
pub fn load_bed(key: &str, path: &Path) -> Result<Bed, BedError> {
    let bad = |message: String| BedError::Cache {
        path: path.to_owned(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| bad(e.to_string()))?;
    let (first, rest) = split_line(&bytes);
    let first = String::from_utf8_lossy(first);
    if first.strip_prefix("# saltation settled bed; key ") != Some(key) {
        return Err(bad("key mismatch".to_owned()));
    }
    let (info, rest) = split_line(rest);
    let info = String::from_utf8_lossy(info);
    let settled = info.contains("settled true");
    let settling_time = info
        .rsplit(" after ")
        .next()
        .and_then(|t| t.trim_end_matches(" s").parse().ok())
        .unwrap_or(0.0);
    let (header, body) = split_line(rest);
    if let Some(len) = header.strip_prefix(b"state ") {
        let len: usize = std::str::from_utf8(len)
            .ok()
            .and_then(|l| l.trim().parse().ok())
            .ok_or_else(|| bad("bad state length".to_owned()))?;
        if body.len() != len {
            return Err(bad(format!(
                "state of {} bytes, the header says {len}",
                body.len()
            )));
        }
        // Any valid law reads the particles (the law is not stored).
        let law = LinearSpringDashpot::new(1.0, 0.5, 0.0)?;
        let dem = saltation_dem::Simulation::load_checkpoint(body, law)
            .map_err(|e| bad(e.to_string()))?;
        let p = dem.particles();
        return Ok(Bed {
            position: p.position().to_vec(),
            radius: p.radius().to_vec(),
            status: Some(p.status().to_vec()),
            settled,
            settling_time,
            state: Some(body.to_vec()),
        });
    }
    let text = std::str::from_utf8(body).map_err(|e| bad(e.to_string()))?;
    let mut bed = Bed {
        position: Vec::new(),
        radius: Vec::new(),
        status: Some(Vec::new()),
        settled,
        settling_time,
        state: None,
    };
    for (k, line) in text.lines().enumerate() {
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
            state: None,
        };
        let path = dir.join("b.csv");
        save_bed(&bed, "k1", &path).unwrap();
        let back = load_bed("k1", &path).unwrap();
        assert_eq!(back, bed);
        assert!(load_bed("k2", &path).is_err());
    }
}
