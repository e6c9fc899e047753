//! Rolling resistance (Ai et al. 2011, type C): analytic deceleration of a
//! sphere rolling on a plane, rest without oscillation, checkpoint round trip
//! with rolling springs, bit-identity across thread counts, no effect when off.

use glam::DVec3;
use saltation_dem::{
    ContactLaw, Gravity, LinearSpringDashpot, Particles, RollingResistance, SimBox, SimConfig,
    Simulation,
};

mod common;
use common::{D, Lattice, state_bits as bits};

const G: f64 = 9.81;
const MU_R: f64 = 0.1;

fn law() -> LinearSpringDashpot {
    LinearSpringDashpot::new(1e4, 0.9, 0.5).unwrap()
}

fn rolling() -> RollingResistance {
    RollingResistance::new(law().kt(), MU_R, 0.3).unwrap()
}

/// One sphere resting on the bottom wall (static overlap), rolling along +x at `v0`.
fn rolling_sphere(v0: f64) -> Simulation {
    let r = 0.5 * D;
    let mut p = Particles::new();
    p.push(DVec3::new(5.0 * D, r, 5.0 * D), r, 2650.0).unwrap();
    let m = p.mass()[0];
    p.position_mut()[0].y = r - m * G / law().kn();
    p.velocity_mut()[0] = DVec3::new(v0, 0.0, 0.0);
    p.angular_velocity_mut()[0] = DVec3::new(0.0, 0.0, -v0 / r);
    let tc = law().contact_time(m, r, 1.0);
    let config = SimConfig {
        dt: Some(tc / 50.0),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(
        p,
        SimBox::new(10.0 * D, 10.0 * D, 10.0 * D).unwrap(),
        law(),
        config,
    )
    .unwrap();
    sim.set_rolling_resistance(Some(rolling()));
    sim
}

#[test]
fn rolling_sphere_decelerates_at_five_sevenths_mu_r_g() {
    let v0 = 0.01;
    let mut sim = rolling_sphere(v0);
    let mut g = Gravity::new(DVec3::new(0.0, -G, 0.0));
    let dt = sim.dt();
    let expected = 5.0 / 7.0 * MU_R * G;
    // v(t) at 2 ms and at 10 ms (it stops after v0 / a ≈ 14 ms).
    let (t1, t2) = (2e-3, 10e-3);
    let mut v1 = None;
    while sim.time() < t2 {
        sim.step(&mut [&mut g]);
        if v1.is_none() && sim.time() >= t1 {
            v1 = Some((sim.time(), sim.particles().velocity()[0].x));
        }
        // It rolls: the contact point does not slide.
        let p = sim.particles();
        let slip = p.velocity()[0].x + p.angular_velocity()[0].z * p.radius()[0];
        assert!(slip.abs() < 1e-3 * v0, "slip {slip}");
    }
    let (ta, va) = v1.unwrap();
    let (tb, vb) = (sim.time(), sim.particles().velocity()[0].x);
    let decel = (va - vb) / (tb - ta);
    eprintln!("deceleration {decel} m/s², (5/7) μr g = {expected} m/s²");
    assert!(
        (decel / expected - 1.0).abs() < 0.01,
        "deceleration {decel} m/s², (5/7) μr g = {expected}"
    );
    assert!(vb > 0.0 && dt > 0.0);
}

#[test]
fn rolling_sphere_comes_to_rest_without_oscillation() {
    let v0 = 0.01;
    let mut sim = rolling_sphere(v0);
    let mut g = Gravity::new(DVec3::new(0.0, -G, 0.0));
    let stop = v0 / (5.0 / 7.0 * MU_R * G);
    while sim.time() < stop + 5e-3 {
        sim.step(&mut [&mut g]);
    }
    // A constant-torque (type A) model would flip the spin every step, with
    // |ω| r ≈ μr r F_n dt r / I ≈ 2e-7 m/s; type C stays still.
    let mut worst: f64 = 0.0;
    for _ in 0..20_000 {
        sim.step(&mut [&mut g]);
        let p = sim.particles();
        worst = worst
            .max(p.velocity()[0].length())
            .max(p.angular_velocity()[0].length() * p.radius()[0]);
    }
    eprintln!("largest speed at rest: {worst} m/s");
    assert!(worst < 1e-9, "residual motion {worst} m/s");
}

/// A small frictional packing falling onto the bottom wall, with rolling resistance.
fn packing() -> Simulation {
    let mut sim = packing_without_rolling();
    sim.set_rolling_resistance(Some(
        RollingResistance::new(sim.law().kt(), 0.1, 0.3).unwrap(),
    ));
    sim
}

fn packing_without_rolling() -> Simulation {
    let p = Lattice {
        seed: 11,
        cells: [12, 16, 8],
        pitch: DVec3::new(1.0, 0.97, 1.0),
        offset: DVec3::new(0.5, 0.55, 0.5),
        scale: 1.0,
        radius: 0.85..1.0,
        speed: 0.2,
        spin: 500.0,
    }
    .particles();
    let b = SimBox::new(12.0 * D, 40.0 * D, 8.0 * D).unwrap();
    let law = LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap();
    Simulation::new(p, b, law, SimConfig::default()).unwrap()
}

#[test]
fn rolling_resistance_is_bit_identical_for_1_2_and_16_threads() {
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut sim = packing();
                let mut g = Gravity::earth();
                for _ in 0..400 {
                    sim.step(&mut [&mut g]);
                }
                assert!(
                    sim.rolling_histories()
                        .iter()
                        .filter(|m| m.length() > 0.0)
                        .count()
                        > 100,
                    "too few loaded rolling springs"
                );
                bits(&sim)
            })
    };
    let one = run(1);
    assert_eq!(one, run(2), "1 vs 2 threads");
    assert_eq!(one, run(16), "1 vs 16 threads");
}

#[test]
fn checkpoint_round_trip_keeps_rolling_springs() {
    let law = LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap();
    let mut g = Gravity::earth();
    let mut a = packing();
    for _ in 0..300 {
        a.step(&mut [&mut g]);
    }
    let mut buf = Vec::new();
    a.save_checkpoint(&mut buf).unwrap();
    let mut b = Simulation::load_checkpoint(buf.as_slice(), law).unwrap();
    assert_eq!(b.rolling_resistance(), a.rolling_resistance());
    assert_eq!(bits(&a), bits(&b));
    let r0 = a.rebuild_count();
    for _ in 0..600 {
        a.step(&mut [&mut g]);
        b.step(&mut [&mut g]);
    }
    assert!(
        a.rebuild_count() > r0,
        "the continuation should cross a pair-list rebuild"
    );
    assert_eq!(bits(&a), bits(&b));
}

#[test]
fn switched_off_rolling_resistance_changes_nothing() {
    // Switched on and off again before the first step, rolling resistance leaves
    // the trajectory of a run that never had it, bit for bit; left on, it changes it.
    let run = |mut sim: Simulation| {
        let mut g = Gravity::earth();
        for _ in 0..600 {
            sim.step(&mut [&mut g]);
        }
        bits(&sim)
    };
    let never = run(packing_without_rolling());
    let mut off = packing();
    off.set_rolling_resistance(None);
    assert!(off.rolling_resistance().is_none());
    assert_eq!(never, run(off));
    assert_ne!(never, run(packing()), "rolling resistance had no effect");
}

#[test]
fn invalid_rolling_parameters_are_typed_errors() {
    assert!(RollingResistance::new(0.0, 0.1, 0.3).is_err());
    assert!(RollingResistance::new(1.0, f64::NAN, 0.3).is_err());
    assert!(RollingResistance::new(1.0, 0.1, -1.0).is_err());
}
