//! Checkpoint round trip: a restarted run continues bit-identically; bad files are typed errors.

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_dem::{
    DemError, Gravity, LinearSpringDashpot, Particles, SimBox, SimConfig, Simulation, SleepConfig,
};

const D: f64 = 2e-4;

fn law() -> LinearSpringDashpot {
    LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap()
}

fn scene() -> Simulation {
    let mut rng = Pcg64::seed_from_u64(7);
    let b = SimBox::new(8.0 * D, 40.0 * D, 8.0 * D)
        .unwrap()
        .with_top_wall(true);
    let mut p = Particles::new();
    for iy in 0..10 {
        for iz in 0..7 {
            for ix in 0..7 {
                let x = DVec3::new(ix as f64 + 0.6, iy as f64 + 0.6, iz as f64 + 0.6) * D * 1.1;
                let i = p
                    .push(x, 0.5 * D * rng.random_range(0.8..1.0), 2650.0)
                    .unwrap();
                p.velocity_mut()[i] = DVec3::new(
                    rng.random_range(-0.3..0.3),
                    rng.random_range(-0.3..0.3),
                    rng.random_range(-0.3..0.3),
                );
            }
        }
    }
    let config = SimConfig {
        sleep: Some(SleepConfig {
            speed: 0.05,
            acceleration: 50.0,
            steps: 20,
            ..SleepConfig::default()
        }),
        ..SimConfig::default()
    };
    Simulation::new(p, b, law(), config).unwrap()
}

fn bits(sim: &Simulation) -> Vec<u64> {
    let p = sim.particles();
    p.position()
        .iter()
        .chain(p.velocity())
        .chain(p.angular_velocity())
        .chain(p.force())
        .chain(sim.contact_histories())
        .flat_map(|v| v.to_array())
        .map(f64::to_bits)
        .chain([sim.time().to_bits(), sim.step_count()])
        .collect()
}

#[test]
fn restart_from_checkpoint_continues_bit_identically() {
    let mut g = Gravity::earth();
    let mut a = scene();
    for _ in 0..300 {
        a.step(&mut [&mut g]);
    }
    let mut buf = Vec::new();
    a.save_checkpoint(&mut buf).unwrap();
    let mut b = Simulation::load_checkpoint(buf.as_slice(), law()).unwrap();
    assert_eq!(bits(&a), bits(&b));
    for _ in 0..500 {
        a.step(&mut [&mut g]);
        b.step(&mut [&mut g]);
    }
    assert!(
        a.rebuild_count() > 1,
        "the continuation should cross pair-list rebuilds"
    );
    assert_eq!(bits(&a), bits(&b));
}

#[test]
fn bad_checkpoints_are_typed_errors() {
    let mut sim = scene();
    sim.step(&mut []);
    let mut buf = Vec::new();
    sim.save_checkpoint(&mut buf).unwrap();
    let is_bad = |r: Result<Simulation, DemError>| matches!(r, Err(DemError::BadFormat(_)));
    assert!(is_bad(Simulation::load_checkpoint(
        &buf[..buf.len() / 2],
        law()
    )));
    assert!(is_bad(Simulation::load_checkpoint(
        &b"not a checkpoint at all"[..],
        law()
    )));
    let mut wrong_version = buf.clone();
    wrong_version[8] = 99;
    assert!(is_bad(Simulation::load_checkpoint(
        wrong_version.as_slice(),
        law()
    )));
    let mut wrong_tag = buf.clone();
    wrong_tag[12] = b'X';
    assert!(is_bad(Simulation::load_checkpoint(
        wrong_tag.as_slice(),
        law()
    )));
    assert!(is_bad(Simulation::load_checkpoint(&[][..], law())));
}
