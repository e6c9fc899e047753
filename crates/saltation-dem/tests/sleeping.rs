//! The sleeping bookkeeping: the incrementally kept awake list, and the
//! targeted wake check of forcings that list the sleepers they touched.

use glam::DVec3;
use saltation_dem::{
    Forcing, ForcingContext, Gravity, LinearSpringDashpot, ParticleView, SimBox, SimConfig,
    Simulation, Status,
};

mod common;
use common::{D, Lattice, loose_sleep};

/// A small agitated packing with loose sleeping thresholds, so that grains
/// fall asleep and wake many times in a short run.
fn scene() -> Simulation {
    let p = Lattice {
        seed: 7,
        cells: [10, 10, 6],
        pitch: DVec3::new(1.0, 0.97, 1.0),
        offset: DVec3::new(0.5, 0.55, 0.5),
        scale: 1.0,
        radius: 0.85..1.0,
        speed: 0.05,
        spin: 0.0,
    }
    .particles();
    let b = SimBox::new(10.0 * D, 40.0 * D, 6.0 * D).unwrap();
    let law = LinearSpringDashpot::new(500.0, 0.5, 0.5).unwrap();
    let config = SimConfig {
        sleep: Some(loose_sleep(0.05)),
        ..SimConfig::default()
    };
    Simulation::new(p, b, law, config).unwrap()
}

/// Every 37 steps an upward push above the wake threshold on a few grains
/// (asleep or not) and a push below it on a few others; lists the non-awake
/// grains it wrote to when `list` is set.
struct Kicker {
    list: bool,
    touched: Vec<u32>,
}

impl Forcing for Kicker {
    fn apply(&mut self, ctx: &ForcingContext<'_>, p: &ParticleView<'_>, force: &mut [DVec3]) {
        self.touched.clear();
        if !ctx.step.is_multiple_of(37) {
            return;
        }
        let n = p.position.len() as u64;
        for k in 0..6u64 {
            let i = ((ctx.step * 7 + k * 101) % n) as usize;
            // k even: 3 g upwards (wakes a sleeper); k odd: 0.01 g (does not).
            let a = if k % 2 == 0 { 3.0 * 9.81 } else { 0.0981 };
            force[i] += DVec3::new(0.0, a * p.mass[i], 0.0);
            if !p.status[i].is_awake() {
                self.touched.push(i as u32);
            }
        }
    }

    fn non_awake_touched(&self) -> Option<&[u32]> {
        self.list.then_some(&self.touched[..])
    }
}

fn run(list: bool) -> (Vec<u64>, usize, usize) {
    let mut sim = scene();
    let mut g = Gravity::earth();
    let mut kick = Kicker {
        list,
        touched: Vec::new(),
    };
    let (mut max_asleep, mut switches) = (0, 0);
    let mut before: Vec<Status> = sim.particles().status().to_vec();
    for _ in 0..1500 {
        sim.step(&mut [&mut g, &mut kick]);
        let expected: Vec<u32> = sim
            .particles()
            .status()
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_awake())
            .map(|(i, _)| i as u32)
            .collect();
        assert_eq!(sim.awake(), &expected[..], "awake list out of date");
        let st = sim.particles().status();
        switches += st.iter().zip(&before).filter(|(a, b)| a != b).count();
        before.copy_from_slice(st);
        max_asleep = max_asleep.max(st.len() - expected.len());
        // No force is left on a grain that is not awake.
        for (f, s) in sim.particles().force().iter().zip(st) {
            if !s.is_awake() {
                assert_eq!(*f, DVec3::ZERO);
            }
        }
    }
    let p = sim.particles();
    let bits = p
        .position()
        .iter()
        .chain(p.velocity())
        .chain(p.angular_velocity())
        .flat_map(|v| v.to_array())
        .map(f64::to_bits)
        .collect();
    (bits, max_asleep, switches)
}

#[test]
fn the_awake_list_kept_incrementally_matches_the_statuses_at_every_step() {
    let (_, max_asleep, switches) = run(false);
    assert!(
        max_asleep > 100,
        "too few asleep ({max_asleep}) to test anything"
    );
    assert!(switches > 100, "too few status switches ({switches})");
}

#[test]
fn a_forcing_listing_the_sleepers_it_touched_gives_the_run_of_a_full_wake_scan() {
    let (full, _, _) = run(false);
    let (listed, _, switches) = run(true);
    assert!(switches > 100);
    assert!(full == listed, "trajectories differ");
}

/// The state bits of `sim` after 1500 steps under gravity.
fn bits_after_1500_steps_under_gravity(mut sim: Simulation) -> Vec<u64> {
    let mut g = Gravity::earth();
    for _ in 0..1500 {
        sim.step(&mut [&mut g]);
    }
    common::state_bits(&sim)
}

/// `set_deep_sleep` with the configured sleep speed, or with a height below
/// every grain, leaves a run bit-identical to one without it (the sleeping
/// bookkeeping only picks the threshold per grain).
#[test]
fn deep_sleep_at_the_sleep_speed_or_below_every_grain_changes_no_bit() {
    let run = |deep: Option<(f64, f64)>| {
        let mut sim = scene();
        sim.set_deep_sleep(deep).unwrap();
        bits_after_1500_steps_under_gravity(sim)
    };
    let plain = run(None);
    assert_eq!(run(Some((20.0 * D, 0.05))), plain);
    assert_eq!(run(Some((-1.0, 1.0))), plain);
    // A higher speed there does change the run (the test is not vacuous).
    assert_ne!(run(Some((20.0 * D, 0.5))), plain);
}

/// One step with no forcing: `step`, or with `staged` the staged calls
/// (drift, broad phase, contacts, kick).
fn step_without_forcings(sim: &mut Simulation, staged: bool) {
    if staged {
        sim.drift();
        sim.update_broad_phase();
        sim.compute_contacts();
        sim.kick();
    } else {
        sim.step(&mut []);
    }
}

/// Eight free grains, every other one at 5 D and the rest at 25 D, moving
/// at 0.1 m/s, with the loose sleeping rule at `sleep_speed`.
fn free_grains_at_a_tenth_of_a_metre_per_second(sleep_speed: f64) -> Simulation {
    let mut p = saltation_dem::Particles::new();
    for k in 0..8 {
        let y = if k % 2 == 0 { 5.0 } else { 25.0 };
        p.push(
            DVec3::new((1.0 + 2.5 * k as f64) * D, y * D, 3.0 * D),
            D,
            2650.0,
        )
        .unwrap();
    }
    let b = SimBox::new(20.0 * D, 40.0 * D, 6.0 * D).unwrap();
    let law = LinearSpringDashpot::new(500.0, 0.5, 0.5).unwrap();
    let config = SimConfig {
        sleep: Some(loose_sleep(sleep_speed)),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(p, b, law, config).unwrap();
    for v in sim.particles_mut().velocity_mut() {
        *v = DVec3::new(0.1, 0.0, 0.0);
    }
    sim
}

/// Free grains moving at 0.1 m/s, between the sleep speed (0.05 m/s) and a
/// deep sleep speed of 0.2 m/s: those below the deep-sleeping height fall
/// asleep after the quiet steps, the others stay awake, both through `step`
/// (the fused kick) and through the staged calls (`kick`).
#[test]
fn deep_sleep_puts_only_the_grains_below_its_height_to_sleep_at_its_speed() {
    for staged in [false, true] {
        let mut sim = free_grains_at_a_tenth_of_a_metre_per_second(0.05);
        sim.set_deep_sleep(Some((15.0 * D, 0.2))).unwrap();
        assert!(sim.set_deep_sleep(Some((f64::NAN, 0.2))).is_err());
        assert!(sim.set_deep_sleep(Some((15.0 * D, 0.0))).is_err());
        assert_eq!(sim.deep_sleep(), Some((15.0 * D, 0.2)));
        sim.prime(&mut []);
        for _ in 0..100 {
            step_without_forcings(&mut sim, staged);
        }
        let p = sim.particles();
        for i in 0..p.len() {
            let deep = p.position()[i].y < 15.0 * D;
            assert_eq!(
                p.status()[i] == Status::Asleep,
                deep,
                "grain {i} at y = {} D (staged: {staged})",
                p.position()[i].y / D
            );
        }
    }
}

/// `set_deep_sleep_steps`: deep grains quiet for fewer steps than the rule's
/// 20 fall asleep after those, the grains above still need the 20; and
/// setting the rule's own count changes no bit. Free grains at 0.1 m/s
/// below a deep sleep speed of 0.2 m/s, both through `step` and through the
/// staged calls; then the agitated packing for the bits.
#[test]
fn deep_sleep_steps_put_the_deep_grains_to_sleep_sooner_and_leave_the_others() {
    for staged in [false, true] {
        let mut sim = free_grains_at_a_tenth_of_a_metre_per_second(0.2);
        sim.set_deep_sleep(Some((15.0 * D, 0.2))).unwrap();
        assert!(sim.set_deep_sleep_steps(Some(0)).is_err());
        assert_eq!(sim.deep_sleep_steps(), None);
        sim.set_deep_sleep_steps(Some(5)).unwrap();
        sim.prime(&mut []);
        let step = |sim: &mut Simulation| step_without_forcings(sim, staged);
        for _ in 0..10 {
            step(&mut sim);
        }
        let asleep = |sim: &Simulation| {
            let p = sim.particles();
            (0..p.len())
                .map(|i| p.status()[i] == Status::Asleep)
                .collect::<Vec<_>>()
        };
        let deep: Vec<bool> = (0..8).map(|k| k % 2 == 0).collect();
        assert_eq!(asleep(&sim), deep, "after 10 steps (staged: {staged})");
        for _ in 0..20 {
            step(&mut sim);
        }
        assert_eq!(
            asleep(&sim),
            vec![true; 8],
            "after 30 steps (staged: {staged})"
        );
    }
    let run = |steps: Option<u32>| {
        let mut sim = scene();
        sim.set_deep_sleep(Some((20.0 * D, 0.1))).unwrap();
        sim.set_deep_sleep_steps(steps).unwrap();
        bits_after_1500_steps_under_gravity(sim)
    };
    let plain = run(None);
    assert_eq!(run(Some(20)), plain);
    assert_ne!(run(Some(3)), plain);
}

/// The agitated packing of [`scene`] with gravity and the [`Kicker`] (whose
/// pushes above the wake acceleration wake sleepers), run for 1500 steps
/// with the frozen floor at `frozen`; returns the state bits and, per step,
/// checks that no grain asleep below the floor wakes or moves. Returns also
/// the wakes seen above the floor and the most grains asleep below it.
fn frozen_run(frozen: Option<f64>) -> (Vec<u64>, usize, usize) {
    let mut sim = scene();
    sim.set_frozen_below(frozen).unwrap();
    assert_eq!(sim.frozen_below(), frozen);
    let mut g = Gravity::earth();
    let mut kick = Kicker {
        list: true,
        touched: Vec::new(),
    };
    let floor = frozen.unwrap_or(f64::NEG_INFINITY);
    let (mut wakes_above, mut frozen_max) = (0, 0);
    let mut before: Vec<Status> = sim.particles().status().to_vec();
    let mut x_before: Vec<DVec3> = sim.particles().position().to_vec();
    for _ in 0..1500 {
        sim.step(&mut [&mut g, &mut kick]);
        let p = sim.particles();
        let mut frozen_now = 0;
        for i in 0..p.len() {
            let (was, now) = (before[i], p.status()[i]);
            if was == Status::Asleep && x_before[i].y < floor {
                assert_eq!(now, Status::Asleep, "frozen grain {i} woke");
                assert_eq!(p.position()[i], x_before[i], "frozen grain {i} moved");
                frozen_now += 1;
            } else if was == Status::Asleep && now == Status::Awake {
                wakes_above += 1;
            }
        }
        frozen_max = frozen_max.max(frozen_now);
        before.copy_from_slice(p.status());
        x_before.copy_from_slice(p.position());
    }
    (common::state_bits(&sim), wakes_above, frozen_max)
}

/// `set_frozen_below(None)` and a floor below every grain leave the run of
/// the agitated packing bit-identical to one that never set it (the gate
/// compares a height with −∞ while off); a floor inside the packing changes
/// it (the test is not vacuous), and a NaN height is refused.
#[test]
fn frozen_floor_off_or_below_every_grain_changes_no_bit() {
    let plain = {
        let mut sim = scene();
        let mut g = Gravity::earth();
        let mut kick = Kicker {
            list: true,
            touched: Vec::new(),
        };
        for _ in 0..1500 {
            sim.step(&mut [&mut g, &mut kick]);
        }
        common::state_bits(&sim)
    };
    assert_eq!(frozen_run(None).0, plain);
    assert_eq!(frozen_run(Some(-1.0)).0, plain);
    assert_ne!(frozen_run(Some(5.0 * D)).0, plain);
    let mut sim = scene();
    sim.set_frozen_below(Some(3.0 * D)).unwrap();
    assert!(sim.set_frozen_below(Some(f64::NAN)).is_err());
    assert_eq!(
        sim.frozen_below(),
        Some(3.0 * D),
        "a refused height changed it"
    );
}

/// With the floor at 5 D in the agitated packing (kicked above the wake
/// acceleration every 37 steps, grains falling asleep and waking hundreds of
/// times): no grain asleep below the floor wakes or moves, by contacts or by
/// the kicks, while grains above it keep waking.
#[test]
fn a_grain_asleep_below_the_frozen_floor_is_woken_neither_by_contacts_nor_by_forcings() {
    let (_, wakes_above, frozen_max) = frozen_run(Some(5.0 * D));
    assert!(frozen_max > 100, "only {frozen_max} grains frozen at once");
    assert!(wakes_above > 20, "only {wakes_above} wakes above the floor");
}

/// A grain shot at 3 m/s straight down into a layer of grains asleep below
/// the frozen floor does not pass through them: the springs of the fixed
/// floor push it back (its deepest overlap stays a few per cent of D), the
/// floor neither wakes nor moves, and the grain ends above it.
#[test]
fn a_grain_driven_into_the_frozen_floor_is_pushed_back_and_does_not_tunnel() {
    let mut p = saltation_dem::Particles::new();
    for ix in 0..6 {
        for iz in 0..6 {
            p.push(
                DVec3::new((0.5 + ix as f64) * D, 0.5 * D, (0.5 + iz as f64) * D),
                0.5 * D,
                2650.0,
            )
            .unwrap();
        }
    }
    let n_floor = p.len();
    // Above the floor grain at (2.5, 0.5, 2.5) D, slightly off its axis.
    let k = p
        .push(DVec3::new(2.6 * D, 3.0 * D, 2.5 * D), 0.5 * D, 2650.0)
        .unwrap();
    p.velocity_mut()[k] = DVec3::new(0.0, -3.0, 0.0);
    let b = SimBox::new(6.0 * D, 40.0 * D, 6.0 * D).unwrap();
    let law = LinearSpringDashpot::new(500.0, 0.5, 0.5).unwrap();
    let config = SimConfig {
        sleep: Some(saltation_dem::SleepConfig::default()),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(p, b, law, config).unwrap();
    for s in &mut sim.particles_mut().status_mut()[..n_floor] {
        *s = Status::Asleep;
    }
    sim.set_frozen_below(Some(1.0 * D)).unwrap();
    let x0: Vec<DVec3> = sim.particles().position()[..n_floor].to_vec();
    let mut g = Gravity::earth();
    let mut lowest = f64::INFINITY;
    for _ in 0..3000 {
        sim.step(&mut [&mut g]);
        lowest = lowest.min(sim.particles().position()[k].y);
    }
    let p = sim.particles();
    // Centre-to-floor-plane distance at contact is at least ≈ D (a sphere on
    // spheres); overlap of a 3 m/s hit with kn = 500 N/m: ≈ 0.06 D.
    assert!(
        lowest > 0.5 * D + 0.85 * D,
        "lowest centre {} D",
        lowest / D
    );
    assert!(
        p.position()[k].y > 1.3 * D,
        "ended at {} D",
        p.position()[k].y / D
    );
    assert!(p.velocity()[k].y > 0.0 || p.position()[k].y > 2.0 * D);
    assert_eq!(&p.position()[..n_floor], &x0[..], "the floor moved");
    assert!(p.status()[..n_floor].iter().all(|s| *s == Status::Asleep));
}
