//! The settled bed (saltation_physics.md §8): polydisperse grains dropped
//! from a jittered loose lattice and settled under gravity with contacts and
//! no wind, cached on disk per scene and seed so that a sweep reuses one
//! packing and varies only the tracer streams.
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
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64;
use saltation_dem::{
    DemError, Forcing, ForcingContext, Gravity, LinearSpringDashpot, ParticleView, Particles,
    SimBox, SimConfig, Simulation as Dem, SleepConfig, Status,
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
    /// Whether the settling criterion was met (else the time cap was hit).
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

/// Draws `n` diameters from the scene's truncated Gaussian (redrawn outside
/// ± `diameter_truncation` σ).
pub fn draw_diameters(scene: &SceneConfig, n: usize, rng: &mut Pcg64) -> Vec<f64> {
    let d = scene.diameter;
    let sd = scene.diameter_sigma * d;
    let lim = scene.diameter_truncation * sd;
    match Normal::new(d, sd) {
        Ok(normal) if sd > 0.0 => (0..n)
            .map(|_| {
                loop {
                    let x: f64 = normal.sample(rng);
                    if (x - d).abs() <= lim {
                        break x;
                    }
                }
            })
            .collect(),
        _ => vec![d; n],
    }
}

/// Grains dropped on a jittered loose lattice (spacing = the largest
/// diameter × 1.05) from y ≈ D upward, at rest.
pub fn loose_lattice(scene: &SceneConfig, seed: u64) -> Result<(Vec<DVec3>, Vec<f64>), BedError> {
    let mut rng = Pcg64::seed_from_u64(seed ^ 0xBED0_5EED);
    let n = scene.expected_grain_count().round().max(1.0) as usize;
    let diam = draw_diameters(scene, n, &mut rng);
    let dmax = diam.iter().copied().fold(0.0, f64::max);
    let a = 1.05 * dmax;
    let [lx, ly, lz] = scene.box_size();
    let nx = (lx / a).floor() as usize;
    let nz = (lz / a).floor() as usize;
    if nx == 0 || nz == 0 {
        return Err(BedError::Geometry(format!(
            "the footprint {lx} × {lz} m holds no grain of {dmax} m"
        )));
    }
    let per_layer = nx * nz;
    let layers = n.div_ceil(per_layer);
    let (ax, az) = (lx / nx as f64, lz / nz as f64);
    if (layers as f64 + 1.0) * a > 0.8 * ly {
        return Err(BedError::Geometry(format!(
            "{n} grains need {layers} lattice layers of {a} m, more than the box height {ly} m allows"
        )));
    }
    let jitter = 0.5 * (a.min(ax).min(az) - dmax).max(0.0);
    let mut pos = Vec::with_capacity(n);
    for k in 0..n {
        let layer = k / per_layer;
        let r = k % per_layer;
        let (ix, iz) = (r % nx, r / nx);
        let j = |rng: &mut Pcg64| (rng.random::<f64>() - 0.5) * 2.0 * jitter;
        pos.push(DVec3::new(
            (ix as f64 + 0.5) * ax + j(&mut rng),
            0.5 * a + layer as f64 * a + j(&mut rng).abs(),
            (iz as f64 + 0.5) * az + j(&mut rng),
        ));
    }
    Ok((pos, diam.iter().map(|d| 0.5 * d).collect()))
}

/// Global viscous damping F = −m v / τ used while settling (switched off for
/// the last part of the settling).
struct Damping {
    rate: f64,
}

impl Forcing for Damping {
    fn apply(&mut self, ctx: &ForcingContext<'_>, p: &ParticleView<'_>, force: &mut [DVec3]) {
        for &i in ctx.awake {
            let i = i as usize;
            force[i] -= p.mass[i] * self.rate * p.velocity[i];
        }
    }
}

/// Settles a loose lattice under gravity with the scene's contacts and no
/// wind: damped (τ = 20 ms) until the kinetic energy is below 1e-3 N m g D,
/// then 0.1 s undamped; done when the fastest grain is slower than 1e-4 m/s
/// (sleeping grains count as at rest). Capped at 2 s of simulated time.
pub fn prepare_bed(scene: &SceneConfig, seed: u64) -> Result<Bed, BedError> {
    let (pos, radius) = loose_lattice(scene, seed)?;
    let [lx, ly, lz] = scene.box_size();
    let particles = Particles::from_spheres(&pos, &radius, scene.grain_density)?;
    let n = particles.len() as f64;
    let law = LinearSpringDashpot::new(scene.stiffness, scene.restitution, scene.friction)?
        .with_tangential_stiffness(scene.stiffness_ratio * scene.stiffness)?;
    let config = SimConfig {
        dt: Some(scene.dt),
        sleep: scene.sleep.then(SleepConfig::default),
        ..SimConfig::default()
    };
    let mut dem = Dem::new(particles, SimBox::new(lx, ly, lz)?, law, config)?;
    let mut gravity = Gravity::new(DVec3::new(0.0, -scene.gravity, 0.0));
    let mut damping = Damping { rate: 1.0 / 0.02 };
    let check = scene.steps_in(1e-3);
    let cap = scene.steps_in(2.0);
    let undamped = scene.steps_in(0.1);
    let energy_limit = 1e-3 * n * scene.mean_grain_mass() * scene.gravity * scene.diameter;
    let mut undamped_from: Option<u64> = None;
    let mut settled = false;
    let mut k = 0;
    while k < cap {
        if undamped_from.is_none() {
            dem.step(&mut [&mut gravity, &mut damping]);
        } else {
            dem.step(&mut [&mut gravity]);
        }
        k += 1;
        if !k.is_multiple_of(check) {
            continue;
        }
        let p = dem.particles();
        match undamped_from {
            None => {
                if k > scene.steps_in(0.05) && p.kinetic_energy() < energy_limit {
                    undamped_from = Some(k);
                }
            }
            Some(start) => {
                let vmax = p.velocity().iter().map(|v| v.length()).fold(0.0, f64::max);
                if k - start >= undamped && vmax < 1e-4 {
                    settled = true;
                    break;
                }
            }
        }
    }
    let p = dem.particles();
    Ok(Bed {
        position: p.position().to_vec(),
        radius: p.radius().to_vec(),
        status: Some(p.status().to_vec()),
        settled,
        settling_time: dem.time(),
    })
}

/// The parameters a packing depends on, as a stable text key.
fn cache_key(scene: &SceneConfig, seed: u64) -> String {
    let key = serde_json::json!({
        "box_d": scene.box_d,
        "bed_layers": scene.bed_layers,
        "diameter": scene.diameter,
        "diameter_sigma": scene.diameter_sigma,
        "diameter_truncation": scene.diameter_truncation,
        "grain_density": scene.grain_density,
        "stiffness": scene.stiffness,
        "stiffness_ratio": scene.stiffness_ratio,
        "restitution": scene.restitution,
        "friction": scene.friction,
        "dt": scene.dt,
        "gravity": scene.gravity,
        "sleep": scene.sleep,
        "seed": seed,
        "format": 1,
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
    fn diameters_stay_inside_the_truncation() {
        let s = SceneConfig::paper();
        let mut rng = Pcg64::seed_from_u64(3);
        let d = draw_diameters(&s, 20_000, &mut rng);
        let lim = s.diameter * s.diameter_sigma * s.diameter_truncation;
        assert!(d.iter().all(|x| (x - s.diameter).abs() <= lim));
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        assert!((mean / s.diameter - 1.0).abs() < 0.01);
        let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
        assert!((sd / (s.diameter * s.diameter_sigma) - 1.0).abs() < 0.05);
    }

    #[test]
    fn lattice_has_no_overlaps_and_the_expected_count() {
        let s = SceneConfig::small(12.0, 6.0, 2.0);
        let (p, r) = loose_lattice(&s, 1).unwrap();
        assert_eq!(p.len(), s.expected_grain_count().round() as usize);
        let [lx, _, lz] = s.box_size();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let mut d = p[i] - p[j];
                d.x -= lx * (d.x / lx).round();
                d.z -= lz * (d.z / lz).round();
                assert!(d.length() >= r[i] + r[j], "grains {i} and {j} overlap");
            }
        }
    }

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
