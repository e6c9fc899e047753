//! Bit-identical trajectories for 1, 2 and 16 rayon threads.

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_dem::{
    Gravity, LinearSpringDashpot, Particles, SimBox, SimConfig, Simulation, SleepConfig,
};

const D: f64 = 2e-4;

/// A dense, agitated, frictional, polydisperse packing falling onto the bottom wall.
pub fn agitated_scene(sleep: bool) -> Simulation {
    let mut rng = Pcg64::seed_from_u64(42);
    let b = SimBox::new(16.0 * D, 60.0 * D, 8.0 * D).unwrap();
    let mut p = Particles::new();
    for iy in 0..24 {
        for iz in 0..8 {
            for ix in 0..16 {
                let x = DVec3::new(ix as f64 + 0.5, iy as f64 * 0.97 + 0.55, iz as f64 + 0.5) * D;
                let i = p
                    .push(x, 0.5 * D * rng.random_range(0.85..1.0), 2650.0)
                    .unwrap();
                p.velocity_mut()[i] = DVec3::new(
                    rng.random_range(-0.2..0.2),
                    rng.random_range(-0.2..0.2),
                    rng.random_range(-0.2..0.2),
                );
            }
        }
    }
    let law = LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap();
    let config = SimConfig {
        sleep: sleep.then(|| SleepConfig {
            // Loose thresholds so that grains fall asleep and are woken during the short run.
            speed: 0.1,
            acceleration: 50.0,
            steps: 20,
            ..SleepConfig::default()
        }),
        ..SimConfig::default()
    };
    Simulation::new(p, b, law, config).unwrap()
}

fn run(threads: usize, sleep: bool) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = agitated_scene(sleep);
        let mut g = Gravity::earth();
        let mut max_asleep = 0;
        for _ in 0..600 {
            sim.step(&mut [&mut g]);
            let n = sim.particles().len() - sim.awake().len();
            max_asleep = max_asleep.max(n);
        }
        if sleep {
            assert!(
                max_asleep > 0,
                "nobody fell asleep: the sleeping paths were not exercised"
            );
        }
        eprintln!("threads {threads}: at most {max_asleep} asleep");
        let p = sim.particles();
        assert!(
            sim.pairs().len() > 2000,
            "scene too small to exercise the parallel paths"
        );
        p.position()
            .iter()
            .chain(p.velocity())
            .chain(p.angular_velocity())
            .flat_map(|v| v.to_array())
            .chain(sim.contact_histories().iter().flat_map(|v| v.to_array()))
            .map(f64::to_bits)
            .collect()
    })
}

#[test]
fn trajectories_are_bit_identical_for_1_2_and_16_threads() {
    let one = run(1, false);
    assert_eq!(one, run(2, false), "1 vs 2 threads");
    assert_eq!(one, run(16, false), "1 vs 16 threads");
}

#[test]
fn trajectories_with_sleeping_are_bit_identical_for_1_2_and_16_threads() {
    let one = run(1, true);
    assert_eq!(one, run(2, true), "1 vs 2 threads");
    assert_eq!(one, run(16, true), "1 vs 16 threads");
}
