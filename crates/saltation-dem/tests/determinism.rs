//! Bit-identical trajectories for 1, 2 and 16 rayon threads.

use glam::DVec3;
use saltation_dem::{Gravity, LinearSpringDashpot, SimBox, SimConfig, Simulation};

mod common;
use common::{D, Lattice, loose_sleep};

/// A dense, agitated, frictional, polydisperse packing falling onto the bottom wall.
pub fn agitated_scene(sleep: bool) -> Simulation {
    let p = Lattice {
        seed: 42,
        cells: [16, 24, 8],
        pitch: DVec3::new(1.0, 0.97, 1.0),
        offset: DVec3::new(0.5, 0.55, 0.5),
        scale: 1.0,
        radius: 0.85..1.0,
        speed: 0.2,
        spin: 0.0,
    }
    .particles();
    let b = SimBox::new(16.0 * D, 60.0 * D, 8.0 * D).unwrap();
    let law = LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap();
    let config = SimConfig {
        // Loose thresholds so that grains fall asleep and are woken during the short run.
        sleep: sleep.then(|| loose_sleep(0.1)),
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
