//! Scenes and state fingerprints shared by the engine's integration tests.
#![allow(dead_code, reason = "each test binary uses a part of it")]

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_dem::{Particles, Simulation, SleepConfig};

/// Mean grain diameter of the test scenes (m).
pub const D: f64 = 2e-4;

/// A lattice of grains with random radii and random velocities (seeded).
pub struct Lattice {
    /// RNG seed.
    pub seed: u64,
    /// Grains along x, y and z.
    pub cells: [usize; 3],
    /// Lattice pitch per axis, in units of `D * scale`.
    pub pitch: DVec3,
    /// Offset of the first grain, in units of `D * scale`.
    pub offset: DVec3,
    /// Overall scale of the lattice.
    pub scale: f64,
    /// Radii drawn uniformly in this range, times D / 2.
    pub radius: std::ops::Range<f64>,
    /// Velocity components drawn uniformly in ±this (m/s).
    pub speed: f64,
    /// Angular velocity components drawn uniformly in ±this (rad/s); 0: none drawn.
    pub spin: f64,
}

impl Lattice {
    /// The grains, x fastest, then z, then y (the draw order of the tests).
    pub fn particles(&self) -> Particles {
        let mut rng = Pcg64::seed_from_u64(self.seed);
        let mut p = Particles::new();
        let [nx, ny, nz] = self.cells;
        for iy in 0..ny {
            for iz in 0..nz {
                for ix in 0..nx {
                    let cell = DVec3::new(ix as f64, iy as f64, iz as f64);
                    let x = (cell * self.pitch + self.offset) * D * self.scale;
                    let r = 0.5 * D * rng.random_range(self.radius.clone());
                    let i = p.push(x, r, 2650.0).unwrap();
                    let v = self.speed;
                    p.velocity_mut()[i] = DVec3::new(
                        rng.random_range(-v..v),
                        rng.random_range(-v..v),
                        rng.random_range(-v..v),
                    );
                    if self.spin > 0.0 {
                        let w = self.spin;
                        p.angular_velocity_mut()[i] = DVec3::new(
                            rng.random_range(-w..w),
                            rng.random_range(-w..w),
                            rng.random_range(-w..w),
                        );
                    }
                }
            }
        }
        p
    }
}

/// Sleeping thresholds loose enough that grains fall asleep and are woken
/// within a short test run: below `speed` and 50 m/s² for 20 steps.
pub fn loose_sleep(speed: f64) -> SleepConfig {
    SleepConfig {
        speed,
        acceleration: 50.0,
        steps: 20,
        ..SleepConfig::default()
    }
}

/// Every bit of the engine's state that a continued run depends on:
/// positions, velocities, angular velocities, forces, torques, tangential
/// and rolling histories, time and step count.
pub fn state_bits(sim: &Simulation) -> Vec<u64> {
    let p = sim.particles();
    p.position()
        .iter()
        .chain(p.velocity())
        .chain(p.angular_velocity())
        .chain(p.force())
        .chain(p.torque())
        .chain(sim.contact_histories())
        .chain(sim.rolling_histories())
        .flat_map(|v| v.to_array())
        .map(f64::to_bits)
        .chain([sim.time().to_bits(), sim.step_count()])
        .collect()
}
