//! Bed files (CSV of diameters and positions) and bed preparation.

use std::io::{BufRead, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec3;

use crate::DemError;

/// A packing read from (or written to) a bed CSV file.
///
/// Format: `#` comment lines (the header may state the box as
/// `x in [0, LX)` and `z in [0, LZ)`), then a `diameter,x,y,z` header line,
/// then one sphere per line in SI units.
///
/// ```
/// use saltation_dem::BedFile;
/// let text = "# Box: x in [0, 0.01) periodic, z in [0, 0.002) periodic\ndiameter,x,y,z\n0.0002,0.001,0.0001,0.001\n";
/// let bed = BedFile::read(text.as_bytes())?;
/// assert_eq!(bed.diameters.len(), 1);
/// assert_eq!(bed.lx, Some(0.01));
/// # Ok::<(), saltation_dem::DemError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BedFile {
    /// Sphere diameters (m).
    pub diameters: Vec<f64>,
    /// Centre positions (m).
    pub positions: Vec<DVec3>,
    /// Periodic x length from the header, if stated.
    pub lx: Option<f64>,
    /// Periodic z length from the header, if stated.
    pub lz: Option<f64>,
    /// The comment lines (without the leading `#`).
    pub comments: Vec<String>,
}

fn box_side(comments: &str, axis: char) -> Option<f64> {
    let key = format!("{axis} in [0,");
    let start = comments.find(&key)? + key.len();
    let rest = &comments[start..];
    let end = rest.find(')')?;
    rest[..end].trim().parse().ok()
}

impl BedFile {
    /// Reads a bed CSV.
    pub fn read(reader: impl std::io::Read) -> Result<Self, DemError> {
        let mut bed = BedFile::default();
        let mut header_seen = false;
        for (ln, line) in std::io::BufReader::new(reader).lines().enumerate() {
            let line = line?;
            let t = line.trim();
            if t.is_empty() {
                continue;
            }
            if let Some(c) = t.strip_prefix('#') {
                bed.comments.push(c.trim().to_string());
                continue;
            }
            if !header_seen {
                if t.replace(' ', "") != "diameter,x,y,z" {
                    return Err(DemError::BadFormat(format!(
                        "line {}: expected header `diameter,x,y,z`",
                        ln + 1
                    )));
                }
                header_seen = true;
                continue;
            }
            let mut v = [0.0f64; 4];
            let mut k = 0;
            for field in t.split(',') {
                if k == 4 {
                    return Err(DemError::BadFormat(format!(
                        "line {}: more than 4 fields",
                        ln + 1
                    )));
                }
                v[k] = field.trim().parse().map_err(|_| {
                    DemError::BadFormat(format!("line {}: bad number `{field}`", ln + 1))
                })?;
                k += 1;
            }
            if k != 4 || !v.iter().all(|x| x.is_finite()) || v[0] <= 0.0 {
                return Err(DemError::BadFormat(format!(
                    "line {}: need 4 finite fields, diameter > 0",
                    ln + 1
                )));
            }
            bed.diameters.push(v[0]);
            bed.positions.push(DVec3::new(v[1], v[2], v[3]));
        }
        if !header_seen {
            return Err(DemError::BadFormat(
                "missing header `diameter,x,y,z`".into(),
            ));
        }
        let all = bed.comments.join(" ");
        bed.lx = box_side(&all, 'x');
        bed.lz = box_side(&all, 'z');
        Ok(bed)
    }

    /// Reads a bed CSV file.
    pub fn read_path(path: impl AsRef<Path>) -> Result<Self, DemError> {
        Self::read(std::fs::File::open(path)?)
    }

    /// Writes the bed as CSV (comments first, then the header and one sphere per line).
    pub fn write(&self, mut w: impl Write) -> Result<(), DemError> {
        for c in &self.comments {
            writeln!(w, "# {c}")?;
        }
        writeln!(w, "diameter,x,y,z")?;
        for (d, p) in self.diameters.iter().zip(&self.positions) {
            writeln!(w, "{d:e},{:e},{:e},{:e}", p.x, p.y, p.z)?;
        }
        Ok(())
    }
}

/// Parameters of a pour-and-settle bed preparation (saltation_physics.md §8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedSpec {
    /// Periodic streamwise length (m).
    pub lx: f64,
    /// Periodic spanwise length (m).
    pub lz: f64,
    /// Bed thickness in grain layers (number of grains = layers · lx · lz · 0.6 / mean grain volume).
    pub layers: f64,
    /// Mean diameter D (m).
    pub mean_diameter: f64,
    /// Relative standard deviation of the Gaussian diameters (truncated at ±3σ).
    pub sigma: f64,
    /// Grain density (kg/m³).
    pub density: f64,
    /// Gravitational acceleration (m/s²).
    pub gravity: f64,
    /// Seed of the diameters and the lattice jitter.
    pub seed: u64,
    /// Extra global viscous damping (1/s) during the settling, switched off for the last `undamped_time`.
    pub damping: f64,
    /// Undamped physical time at the end (s).
    pub undamped_time: f64,
    /// Give up after this much physical time (s).
    pub max_time: f64,
}

impl BedSpec {
    /// The paper's bed: D = 200 µm, σ_D = 0.15 D, ρ = 2650 kg/m³, 12 layers in the given footprint.
    pub fn paper(lx: f64, lz: f64, seed: u64) -> Self {
        Self {
            lx,
            lz,
            layers: 12.0,
            mean_diameter: 2e-4,
            sigma: 0.15,
            density: 2650.0,
            gravity: 9.81,
            seed,
            damping: 200.0,
            undamped_time: 0.1,
            max_time: 2.0,
        }
    }
}

/// Result of [`prepare_bed`].
#[derive(Debug)]
pub struct PreparedBed<L: crate::ContactLaw> {
    /// The settled simulation (positions, contacts and histories at rest).
    pub simulation: crate::Simulation<L>,
    /// Bulk packing fraction (grains with centres between 2 D above the floor and 2 D below the surface;
    /// for a bed too thin for that window, under about 4 D, the mean from the floor to the top grain).
    pub packing_fraction: f64,
    /// Bed height: total grain volume / (packing fraction · footprint) (m).
    pub height: f64,
    /// Largest grain speed at the end (m/s).
    pub max_speed: f64,
    /// Kinetic energy at the end over `N m g D` of the mean grain.
    pub kinetic_energy_ratio: f64,
    /// Physical time simulated (s).
    pub settle_time: f64,
}

/// Gaussian diameters `N(D, (σ D)²)`, resampled outside `±3σ`, from a seeded PCG stream.
pub fn draw_diameters(n: usize, mean: f64, sigma: f64, seed: u64) -> Result<Vec<f64>, DemError> {
    use rand::SeedableRng;
    use rand_distr::Distribution;
    crate::particles::positive("mean_diameter", mean)?;
    if !(sigma.is_finite() && (0.0..1.0 / 3.0).contains(&sigma)) {
        return Err(DemError::InvalidParameter {
            name: "sigma",
            value: sigma,
            reason: "must lie in [0, 1/3) so that truncated diameters stay positive",
        });
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let normal = rand_distr::Normal::new(0.0, 1.0).map_err(|_| DemError::InvalidParameter {
        name: "sigma",
        value: sigma,
        reason: "normal distribution",
    })?;
    Ok((0..n)
        .map(|_| {
            loop {
                let z: f64 = normal.sample(&mut rng);
                if z.abs() <= 3.0 {
                    break mean * (1.0 + sigma * z);
                }
            }
        })
        .collect())
}

/// Seeded, deterministic pour-and-settle of a polydisperse bed in a periodic box
/// (saltation_physics.md §8): diameters from [`draw_diameters`], grains on a
/// jittered loose lattice from y ≈ D upward, settled under gravity (with extra
/// viscous damping except for the last `undamped_time`) until the largest speed
/// is below 1e-4 m/s and the kinetic energy below 1e-3 N m g D.
///
/// Returns [`DemError::InvalidParameter`] if it has not settled within `max_time`.
/// [`prepare_bed_or_stop`] is the same settling, which a flag set from
/// another thread (a Ctrl-C handler) interrupts.
pub fn prepare_bed<L: crate::ContactLaw>(
    spec: &BedSpec,
    law: L,
    config: crate::SimConfig,
) -> Result<PreparedBed<L>, DemError> {
    prepare_bed_or_stop(spec, law, config, &AtomicBool::new(false))
}

/// [`prepare_bed`], which returns [`DemError::Interrupted`] once `stop` is
/// set (checked before every millisecond of simulated settling, about 5 000
/// steps at the paper's time step). An unset flag gives [`prepare_bed`]'s
/// bed, bit for bit.
///
/// ```
/// use std::sync::atomic::AtomicBool;
/// use saltation_dem::{prepare_bed_or_stop, BedSpec, DemError, LinearSpringDashpot, SimConfig};
///
/// let spec = BedSpec::paper(2e-3, 2e-3, 7);
/// let law = LinearSpringDashpot::new(500.0, 0.9, 0.5)?;
/// let stop = AtomicBool::new(true); // set by a Ctrl-C handler
/// let stopped = prepare_bed_or_stop(&spec, law, SimConfig::default(), &stop);
/// assert!(matches!(stopped, Err(DemError::Interrupted { .. })));
/// # Ok::<(), DemError>(())
/// ```
pub fn prepare_bed_or_stop<L: crate::ContactLaw>(
    spec: &BedSpec,
    law: L,
    config: crate::SimConfig,
    stop: &AtomicBool,
) -> Result<PreparedBed<L>, DemError> {
    use rand::{RngExt, SeedableRng};
    for (name, v) in [
        ("lx", spec.lx),
        ("lz", spec.lz),
        ("layers", spec.layers),
        ("density", spec.density),
        ("gravity", spec.gravity),
        ("max_time", spec.max_time),
    ] {
        crate::particles::positive(name, v)?;
    }
    let d = spec.mean_diameter;
    let v_mean = std::f64::consts::PI / 6.0 * d * d * d * (1.0 + 3.0 * spec.sigma * spec.sigma);
    let n = (spec.layers * spec.lx * spec.lz * d * 0.6 / v_mean).round() as usize;
    let diam = draw_diameters(n.max(1), d, spec.sigma, spec.seed)?;
    let dmax = diam.iter().copied().fold(0.0, f64::max);
    let spacing = 1.05 * dmax;
    let (nx, nz) = (
        (spec.lx / spacing).floor() as usize,
        (spec.lz / spacing).floor() as usize,
    );
    if nx == 0 || nz == 0 {
        return Err(DemError::BoxTooSmall {
            axis: if nx == 0 { "x" } else { "z" },
            length: if nx == 0 { spec.lx } else { spec.lz },
            range: spacing,
        });
    }
    let (sx, sz) = (spec.lx / nx as f64, spec.lz / nz as f64);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(spec.seed ^ 0x9e37_79b9_7f4a_7c15);
    let mut p = crate::Particles::with_capacity(n);
    for (k, dk) in diam.iter().enumerate() {
        let (ix, iz, iy) = (k % nx, (k / nx) % nz, k / (nx * nz));
        let jitter = 0.5 * (spacing - dk);
        let x = glam::DVec3::new(
            (ix as f64 + 0.5) * sx
                + rng
                    .random_range(-jitter..=jitter)
                    .min(0.5 * (sx - dk))
                    .max(-0.5 * (sx - dk)),
            d + iy as f64 * spacing + 0.5 * dmax,
            (iz as f64 + 0.5) * sz
                + rng
                    .random_range(-jitter..=jitter)
                    .min(0.5 * (sz - dk))
                    .max(-0.5 * (sz - dk)),
        );
        p.push(x, 0.5 * dk, spec.density)?;
    }
    let top = p.position().iter().map(|x| x.y).fold(0.0, f64::max);
    let sim_box = crate::SimBox::new(spec.lx, top + 10.0 * d, spec.lz)?;
    let mut sim = crate::Simulation::new(p, sim_box, law, config)?;
    let mut grav = crate::Gravity::new(glam::DVec3::new(0.0, -spec.gravity, 0.0));
    let mut damp = crate::ViscousDamping::new(spec.damping)?;
    let m_mean = spec.density * v_mean;
    let e_scale = n as f64 * m_mean * spec.gravity * d;
    let check_every = ((1e-3 / sim.dt()).ceil() as u64).max(1);
    let mut undamped_since: Option<f64> = None;
    loop {
        if stop.load(Ordering::Relaxed) {
            return Err(DemError::Interrupted { time: sim.time() });
        }
        for _ in 0..check_every {
            if undamped_since.is_some() {
                sim.step(&mut [&mut grav]);
            } else {
                sim.step(&mut [&mut grav, &mut damp]);
            }
        }
        let ke = sim.particles().kinetic_energy();
        let vmax = sim.particles().max_speed();
        let quiet = vmax < 1e-4 && ke < 1e-3 * e_scale;
        match undamped_since {
            None if quiet || sim.time() > spec.max_time - spec.undamped_time => {
                undamped_since = Some(sim.time());
            }
            Some(t0) if quiet && sim.time() - t0 >= spec.undamped_time => break,
            _ => {}
        }
        if sim.time() > spec.max_time {
            return Err(DemError::InvalidParameter {
                name: "max_time",
                value: spec.max_time,
                reason: "the bed did not settle within max_time",
            });
        }
    }
    let (phi, height) = packing(&sim, d);
    let max_speed = sim.particles().max_speed();
    let kinetic_energy_ratio = sim.particles().kinetic_energy() / e_scale;
    let settle_time = sim.time();
    Ok(PreparedBed {
        simulation: sim,
        packing_fraction: phi,
        height,
        max_speed,
        kinetic_energy_ratio,
        settle_time,
    })
}

/// Bulk packing fraction and height of a bed resting on the floor.
fn packing<L: crate::ContactLaw>(sim: &crate::Simulation<L>, d: f64) -> (f64, f64) {
    let p = sim.particles();
    let vol = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let total: f64 = p.radius().iter().map(|r| vol(*r)).sum();
    let area = sim.sim_box().footprint();
    let top = p
        .position()
        .iter()
        .zip(p.radius())
        .map(|(x, r)| x.y + r)
        .fold(0.0, f64::max);
    let (lo, hi) = (2.0 * d, top - 2.0 * d);
    if hi <= lo {
        // Too thin for a bulk window (under about 4 D): the mean over the
        // whole bed, floor to top, which the surface roughness biases low.
        return (total / (area * top), top);
    }
    let inside: f64 = p
        .position()
        .iter()
        .zip(p.radius())
        .filter(|(x, _)| x.y >= lo && x.y < hi)
        .map(|(_, r)| vol(*r))
        .sum();
    let phi = inside / (area * (hi - lo));
    (phi, total / (phi * area))
}
