//! Per-grain Verlet allowances: grains far from everything may move more than
//! half the skin before the pair list is rebuilt. The trajectories are the
//! same, bit for bit, as with rebuilds at half the skin, with far fewer
//! rebuilds while grains fly.

use glam::DVec3;
use saltation_dem::{Gravity, LinearSpringDashpot, Particles, SimBox, SimConfig, Simulation};

mod common;
use common::{D, loose_sleep};

const RHO: f64 = 2650.0;

fn law() -> LinearSpringDashpot {
    LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap()
}

/// Every bit a continued run depends on that does not depend on when the
/// pair list was built: positions, velocities, spins, forces, torques, time,
/// step count, and the tangential histories of the pairs that have one (the
/// others are +0 whether or not the pair is in the list).
fn bits(sim: &Simulation) -> Vec<u64> {
    let p = sim.particles();
    let mut b: Vec<u64> = p
        .position()
        .iter()
        .chain(p.velocity())
        .chain(p.angular_velocity())
        .chain(p.force())
        .chain(p.torque())
        .flat_map(|v| v.to_array())
        .map(f64::to_bits)
        .chain([sim.time().to_bits(), sim.step_count()])
        .collect();
    for (pair, h) in sim.pairs().iter().zip(sim.contact_histories()) {
        let hb = h.to_array().map(f64::to_bits);
        if hb != [0; 3] {
            b.extend([u64::from(pair[0]), u64::from(pair[1])]);
            b.extend(hb);
        }
    }
    b
}

/// A fixed layer on the floor, a loose layer in its hollows, and `fliers`
/// grains high above, shot down at the bed at 2–4 m/s.
fn bed_with_fliers(sleep: bool, fliers: &[(DVec3, DVec3)]) -> Simulation {
    let mut p = Particles::new();
    for iy in 0..2 {
        for iz in 0..8 {
            for ix in 0..8 {
                let (o, y) = if iy == 0 {
                    (0.5, 0.5 * D)
                } else {
                    (1.0, 1.2 * D)
                };
                // Slightly uneven radii so that the loose layer shifts and settles.
                let r = 0.5 * D * (0.97 + 0.004 * ((ix * 3 + iz * 5 + iy) % 7) as f64);
                p.push(
                    DVec3::new((ix as f64 + o) * D, y, (iz as f64 + o) * D),
                    r,
                    RHO,
                )
                .unwrap();
            }
        }
    }
    for &(x, v) in fliers {
        let i = p.push(x, 0.5 * D, RHO).unwrap();
        p.velocity_mut()[i] = v;
    }
    let b = SimBox::new(8.0 * D, 60.0 * D, 8.0 * D).unwrap();
    let config = SimConfig {
        dt: Some(1e-6),
        sleep: sleep.then(|| loose_sleep(0.05)),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(p, b, law(), config).unwrap();
    sim.fix_below(0.6 * D);
    sim
}

/// Runs `a` (allowance on) and `b` (off) side by side, comparing every
/// `every` steps; returns the lowest centre height grain `k` reached.
fn run_pair(a: &mut Simulation, b: &mut Simulation, steps: usize, every: usize, k: usize) -> f64 {
    let mut g = Gravity::earth();
    b.set_verlet_allowance(false);
    let mut lowest = f64::INFINITY;
    for s in 1..=steps {
        a.step(&mut [&mut g]);
        b.step(&mut [&mut g]);
        lowest = lowest.min(a.particles().position()[k].y);
        if s % every == 0 {
            assert_eq!(bits(a), bits(b), "allowance on vs off at step {s}");
        }
    }
    assert_eq!(bits(a), bits(b));
    lowest
}

#[test]
fn fliers_landing_on_a_bed_keep_the_bits_with_far_fewer_rebuilds() {
    let fliers = [
        (
            DVec3::new(2.0 * D, 18.0 * D, 3.0 * D),
            DVec3::new(2.5, -2.0, 0.7),
        ),
        (
            DVec3::new(6.0 * D, 24.0 * D, 5.0 * D),
            DVec3::new(-1.0, -3.5, 1.5),
        ),
    ];
    for sleep in [true, false] {
        let (mut a, mut b) = (
            bed_with_fliers(sleep, &fliers),
            bed_with_fliers(sleep, &fliers),
        );
        let k = a.particles().len() - 1;
        let v0 = a.particles().velocity()[k];
        let lowest = run_pair(&mut a, &mut b, 6_000, 250, k);
        // Both fliers came down onto the loose layer (tops at ≈ 1.7 D) and were deflected.
        assert!(lowest < 2.5 * D, "flier stayed up at {} D", lowest / D);
        assert!(lowest > 1.0 * D, "flier tunnelled to {} D", lowest / D);
        let v1 = a.particles().velocity()[k];
        assert!(v1.y > v0.y, "no rebound: {v0:?} -> {v1:?}");
        let (on, off) = (a.rebuild_count(), b.rebuild_count());
        assert!(
            3 * on < off,
            "sleep {sleep}: {on} rebuilds with the allowance, {off} without"
        );
    }
}

#[test]
fn grain_at_10_m_per_s_from_far_above_contacts_and_rebounds_with_the_same_bits() {
    let shot = [(
        DVec3::new(4.0 * D, 40.0 * D, 4.0 * D),
        DVec3::new(0.0, -10.0, 0.0),
    )];
    let (mut a, mut b) = (bed_with_fliers(true, &shot), bed_with_fliers(true, &shot));
    let k = a.particles().len() - 1;
    let lowest = run_pair(&mut a, &mut b, 4_500, 100, k);
    // It reached the loose layer (tops at ≈ 1.7 D) without passing the fixed one (1 D).
    assert!(lowest < 2.0 * D, "never came down: {} D", lowest / D);
    assert!(lowest > D, "tunnelled to {} D", lowest / D);
    assert!(
        a.particles().velocity()[k].y > 2.0,
        "no rebound: {:?}",
        a.particles().velocity()[k]
    );
    assert!(3 * a.rebuild_count() < b.rebuild_count());
}

/// Two grains alone in a big box, flying at each other at 3 m/s each.
fn two_grains() -> Simulation {
    let mut p = Particles::new();
    let i = p
        .push(DVec3::new(10.0 * D, 25.0 * D, 20.0 * D), 0.5 * D, RHO)
        .unwrap();
    p.velocity_mut()[i] = DVec3::new(3.0, 0.0, 0.01);
    let j = p
        .push(DVec3::new(32.0 * D, 25.1 * D, 20.0 * D), 0.55 * D, RHO)
        .unwrap();
    p.velocity_mut()[j] = DVec3::new(-3.0, 0.0, -0.01);
    let b = SimBox::new(40.0 * D, 50.0 * D, 40.0 * D).unwrap();
    let config = SimConfig {
        dt: Some(1e-6),
        ..SimConfig::default()
    };
    Simulation::new(p, b, law(), config).unwrap()
}

#[test]
fn two_isolated_grains_flying_at_each_other_collide_with_the_same_bits() {
    let (mut a, mut b) = (two_grains(), two_grains());
    b.set_verlet_allowance(false);
    for s in 1..=1_500 {
        a.step(&mut []);
        b.step(&mut []);
        if s % 50 == 0 {
            assert_eq!(bits(&a), bits(&b), "step {s}");
        }
    }
    assert_collided(&a, &b);
}

#[test]
fn two_grains_in_the_fused_one_thread_loop_collide_with_the_same_bits() {
    // One thread, everyone awake, gravity only: `run` fuses the kick and the drift.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        let (mut a, mut b) = (two_grains(), two_grains());
        b.set_verlet_allowance(false);
        let mut g = Gravity::earth();
        for s in 1..=30 {
            a.run(50, &mut [&mut g]);
            b.run(50, &mut [&mut g]);
            assert_eq!(bits(&a), bits(&b), "after {} steps", 50 * s);
        }
        assert_collided(&a, &b);
    });
}

fn assert_collided(a: &Simulation, b: &Simulation) {
    // They met (about 21 D apart at 6 m/s: ≈ 700 steps) and bounced back.
    let v = a.particles().velocity();
    assert!(v[0].x < -1.0 && v[1].x > 1.0, "no collision: {v:?}");
    assert!(
        3 * a.rebuild_count() < b.rebuild_count(),
        "{} vs {} rebuilds",
        a.rebuild_count(),
        b.rebuild_count()
    );
}

#[test]
fn restart_mid_flight_continues_bit_identically_with_the_same_rebuilds() {
    let fliers = [(
        DVec3::new(2.0 * D, 20.0 * D, 3.0 * D),
        DVec3::new(3.0, -3.0, 0.5),
    )];
    let mut g = Gravity::earth();
    let mut a = bed_with_fliers(true, &fliers);
    for _ in 0..1_000 {
        a.step(&mut [&mut g]);
    }
    let mut buf = Vec::new();
    a.save_checkpoint(&mut buf).unwrap();
    let mut b = Simulation::load_checkpoint(buf.as_slice(), law()).unwrap();
    let before = a.rebuild_count();
    for _ in 0..4_000 {
        a.step(&mut [&mut g]);
        b.step(&mut [&mut g]);
    }
    assert!(a.rebuild_count() > before, "no rebuild after the restart");
    assert_eq!(a.rebuild_count(), b.rebuild_count());
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.contact_histories(), b.contact_histories());
}

#[test]
fn fliers_over_a_bed_give_the_same_bits_and_rebuilds_on_1_and_2_threads() {
    let fliers = [
        (
            DVec3::new(2.0 * D, 14.0 * D, 3.0 * D),
            DVec3::new(2.5, -2.5, 0.7),
        ),
        (
            DVec3::new(6.0 * D, 20.0 * D, 5.0 * D),
            DVec3::new(-1.0, -3.5, 1.5),
        ),
    ];
    let run = |threads: usize, sleep: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = bed_with_fliers(sleep, &fliers);
            let mut g = Gravity::earth();
            sim.run(3_000, &mut [&mut g]);
            (bits(&sim), sim.rebuild_count())
        })
    };
    for sleep in [false, true] {
        let (one, two) = (run(1, sleep), run(2, sleep));
        assert_eq!(one.0, two.0, "sleep {sleep}");
        assert_eq!(one.1, two.1, "sleep {sleep}");
    }
}
