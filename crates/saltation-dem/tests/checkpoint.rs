//! Checkpoint round trip: a restarted run continues bit-identically; bad files are typed errors.

use glam::DVec3;
use saltation_dem::{DemError, Gravity, LinearSpringDashpot, SimBox, SimConfig, Simulation};

mod common;
use common::{D, Lattice, loose_sleep, state_bits as bits};

fn law() -> LinearSpringDashpot {
    LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap()
}

fn scene() -> Simulation {
    let p = Lattice {
        seed: 7,
        cells: [7, 10, 7],
        pitch: DVec3::ONE,
        offset: DVec3::splat(0.6),
        scale: 1.1,
        radius: 0.8..1.0,
        speed: 0.3,
        spin: 0.0,
    }
    .particles();
    let b = SimBox::new(8.0 * D, 40.0 * D, 8.0 * D)
        .unwrap()
        .with_top_wall(true);
    let config = SimConfig {
        sleep: Some(loose_sleep(0.05)),
        ..SimConfig::default()
    };
    Simulation::new(p, b, law(), config).unwrap()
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

#[test]
fn restart_resets_the_clock_and_a_thicker_skin_changes_no_particle_bit() {
    let mut g = Gravity::earth();
    let mut a = scene();
    for _ in 0..300 {
        a.step(&mut [&mut g]);
    }
    let mut buf = Vec::new();
    a.save_checkpoint(&mut buf).unwrap();
    let mut b = Simulation::load_checkpoint(buf.as_slice(), law()).unwrap();
    let config = SimConfig {
        dt: Some(a.dt()),
        skin: Some(3.0 * a.skin()),
        sleep: a.sleep_config().copied(),
        ..SimConfig::default()
    };
    b.restart(*a.sim_box(), config).unwrap();
    assert_eq!((b.time(), b.step_count()), (0.0, 0));
    assert_eq!(b.skin().to_bits(), (3.0 * a.skin()).to_bits());
    let n = a.particles().len();
    let particle_bits = |s: &Simulation| bits(s)[..15 * n].to_vec();
    for _ in 0..500 {
        a.step(&mut [&mut g]);
        b.step(&mut [&mut g]);
    }
    assert!(a.rebuild_count() > 1, "the runs should cross rebuilds");
    // The thicker skin holds more pairs, none of them touching: same forces.
    assert!(b.pairs().len() > a.pairs().len());
    assert_eq!(particle_bits(&a), particle_bits(&b));
    assert_eq!(b.step_count(), 500);
}

#[test]
fn a_refused_restart_is_a_typed_error_and_changes_nothing() {
    let mut sim = scene();
    for _ in 0..50 {
        sim.step(&mut []);
    }
    let before = bits(&sim);
    let wider = SimBox::new(9.0 * D, 40.0 * D, 8.0 * D).unwrap();
    let err = sim.restart(wider, SimConfig::default()).unwrap_err();
    assert!(matches!(err, DemError::FootprintChanged { .. }), "{err}");
    let coarse = SimConfig {
        dt: Some(1e-3),
        ..SimConfig::default()
    };
    let err = sim.restart(*sim.sim_box(), coarse).unwrap_err();
    assert!(matches!(err, DemError::TimeStepTooLarge { .. }), "{err}");
    assert_eq!(bits(&sim), before);
}
