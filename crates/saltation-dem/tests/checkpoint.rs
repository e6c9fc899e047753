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

/// The scene after `steps` steps under `g`, and its checkpoint.
fn stepped_and_saved(steps: usize, g: &mut Gravity) -> (Simulation, Vec<u8>) {
    let mut a = scene();
    for _ in 0..steps {
        a.step(&mut [g]);
    }
    let mut buf = Vec::new();
    a.save_checkpoint(&mut buf).unwrap();
    (a, buf)
}

#[test]
fn restart_from_checkpoint_continues_bit_identically() {
    let mut g = Gravity::earth();
    let (mut a, buf) = stepped_and_saved(300, &mut g);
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
    let (mut a, buf) = stepped_and_saved(300, &mut g);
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

/// Regression: restoring a bed settled with kn = 500 N/m and dt = 1e-6 s into
/// a run with twice the stiffness and a smaller step (the N8 test) was refused,
/// because the saved step was checked against the stiffer law.
#[test]
fn restart_from_checkpoint_checks_the_run_time_step_against_the_run_law() {
    let mut g = Gravity::earth();
    let (a, buf) = stepped_and_saved(100, &mut g);
    let stiff = LinearSpringDashpot::new(4000.0, 0.9, 0.5).unwrap();
    // The saved step is too large for the stiffer law...
    assert!(matches!(
        Simulation::load_checkpoint(buf.as_slice(), stiff),
        Err(DemError::TimeStepTooLarge { .. })
    ));
    // ...but a restart with the run's own step is fine and keeps the state.
    let config = SimConfig {
        dt: Some(a.dt() / 3.0),
        sleep: a.sleep_config().copied(),
        ..SimConfig::default()
    };
    let b =
        Simulation::restart_from_checkpoint(buf.as_slice(), stiff, *a.sim_box(), config).unwrap();
    assert_eq!((b.time(), b.step_count()), (0.0, 0));
    let n = a.particles().len();
    assert_eq!(bits(&a)[..15 * n], bits(&b)[..15 * n]);
    assert_eq!(a.contact_histories(), b.contact_histories());
}
