//! `SleepConfig::free_spin`: a grain whose centre is at rest but which spins
//! without a torque falls asleep; one that rolls, or whose spin slips at a
//! contact, does not.

use glam::DVec3;
use saltation_dem::{
    DemError, Gravity, LinearSpringDashpot, Particles, SimBox, SimConfig, Simulation, SleepConfig,
    Status,
};

const R: f64 = 1e-4;

/// One grain resting on the floor (settled first), then given `v` and `w`.
fn grain_on_floor(free_spin: Option<f64>, v: DVec3, w: DVec3) -> (Simulation, Gravity) {
    let mut p = Particles::new();
    p.push(DVec3::new(1e-3, R, 1e-3), R, 2650.0).unwrap();
    let b = SimBox::new(2e-3, 2e-3, 2e-3).unwrap();
    let law = LinearSpringDashpot::new(500.0, 0.5, 0.5).unwrap();
    let config = SimConfig {
        dt: Some(1e-6),
        sleep: Some(SleepConfig {
            free_spin,
            ..SleepConfig::default()
        }),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(p, b, law, config).unwrap();
    let mut g = Gravity::new(DVec3::new(0.0, -9.81, 0.0));
    // settle on the floor (no sleeping yet: the grain is given motion below)
    for _ in 0..500 {
        sim.step(&mut [&mut g]);
    }
    let pm = sim.particles_mut();
    pm.status_mut()[0] = Status::Awake;
    pm.velocity_mut()[0] = v;
    pm.angular_velocity_mut()[0] = w;
    (sim, g)
}

fn run(sim: &mut Simulation, g: &mut Gravity, steps: usize) {
    for _ in 0..steps {
        sim.step(&mut [&mut *g]);
    }
}

#[test]
fn a_grain_spinning_about_its_floor_normal_stays_awake_unless_free_spin_is_on() {
    // ω r = 1e-3 m/s about the vertical: no slip at the floor contact, no torque.
    let w = DVec3::new(0.0, 1e-3 / R, 0.0);
    let (mut off, mut g) = grain_on_floor(None, DVec3::ZERO, w);
    run(&mut off, &mut g, 3000);
    assert!(off.particles().status()[0].is_awake());
    let spin = off.particles().angular_velocity()[0].y;
    assert!(
        (spin - w.y).abs() < 1e-9 * w.y,
        "the undamped spin is kept: {spin}"
    );

    let (mut on, mut g) = grain_on_floor(Some(1.0), DVec3::ZERO, w);
    run(&mut on, &mut g, 3000);
    assert_eq!(on.particles().status()[0], Status::Asleep);
    assert_eq!(on.particles().angular_velocity()[0], DVec3::ZERO);
}

#[test]
fn a_grain_rolling_on_the_floor_is_not_put_to_sleep_by_free_spin() {
    // rolling without slip at 1e-3 m/s: centre speed above the sleep speed
    let v = DVec3::new(1e-3, 0.0, 0.0);
    let w = DVec3::new(0.0, 0.0, -1e-3 / R);
    let (mut sim, mut g) = grain_on_floor(Some(100.0), v, w);
    run(&mut sim, &mut g, 3000);
    assert!(sim.particles().status()[0].is_awake());
    assert!(sim.particles().velocity()[0].x > 5e-4);
}

#[test]
fn a_spin_that_slips_at_the_floor_keeps_the_grain_awake_at_one_metre_per_second_squared() {
    // spin about a horizontal axis with the centre at rest: the floor contact
    // slips, friction brakes the spin with |T| r / I ≈ μ g / 0.4 ≈ 12 m/s²
    let w = DVec3::new(0.0, 0.0, 1e-1 / R);
    let (mut sim, mut g) = grain_on_floor(Some(1.0), DVec3::ZERO, w);
    run(&mut sim, &mut g, 1500);
    assert!(sim.particles().status()[0].is_awake());
    assert!(
        sim.particles().velocity()[0].length() > 1e-4,
        "it starts to roll"
    );
}

#[test]
fn free_spin_is_kept_by_a_checkpoint_and_checked() {
    let (sim, _) = grain_on_floor(Some(2.5), DVec3::ZERO, DVec3::ZERO);
    let mut bytes = Vec::new();
    sim.save_checkpoint(&mut bytes).unwrap();
    let law = LinearSpringDashpot::new(500.0, 0.5, 0.5).unwrap();
    let back = Simulation::load_checkpoint(&bytes[..], law).unwrap();
    assert_eq!(back.sleep_config().unwrap().free_spin, Some(2.5));

    let mut p = Particles::new();
    p.push(DVec3::new(1e-3, R, 1e-3), R, 2650.0).unwrap();
    let config = SimConfig {
        sleep: Some(SleepConfig {
            free_spin: Some(f64::NAN),
            ..SleepConfig::default()
        }),
        ..SimConfig::default()
    };
    let err = Simulation::new(p, SimBox::new(2e-3, 2e-3, 2e-3).unwrap(), law, config).unwrap_err();
    assert!(matches!(err, DemError::InvalidParameter { .. }), "{err:?}");
}
