//! Hard-case stability suite (issue 9): every case ends in a bounded, finite,
//! documented outcome or a typed error.
//!
//! The cases that a crate already covers in its own tests are not repeated
//! here; `docs/validation.md` (`## Stability suite`) lists where each hard
//! case of the issue is tested and what it asserts. This file holds the DEM
//! cases beyond those of `crates/saltation-dem/tests/hard_cases.rs` (a crowd
//! of deep overlaps, more than two coincident centres, a 10 m/s impact on a
//! wall and into a mobile bed, a packed bed at the stability limit, a bed at
//! rest for 10⁶ steps with sleeping) and the coupled-simulator cases
//! (θ/θc = 0 and 100, ⟨ε⟩ = 0, bad and huge through the facade).

use glam::DVec3;
use saltation::dem::{
    Gravity, LinearSpringDashpot, MIN_STEPS_PER_CONTACT, Particles, SimBox, SimConfig, Simulation,
    SleepConfig, Status,
};

const RHO: f64 = 2650.0;
const D: f64 = 2e-4;
const R: f64 = 0.5 * D;
const G: f64 = 9.81;

/// The paper's contacts (decisions.md D5).
fn paper_law() -> LinearSpringDashpot {
    LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap()
}

fn config(dt: Option<f64>, sleep: Option<SleepConfig>) -> SimConfig {
    SimConfig {
        dt,
        sleep,
        ..SimConfig::default()
    }
}

fn mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R * R * R
}

/// Kinetic (translational + rotational) energy.
fn kinetic(p: &Particles) -> f64 {
    p.kinetic_energy()
}

/// Potential energy in gravity (reference y = 0).
fn potential(p: &Particles) -> f64 {
    p.position()
        .iter()
        .zip(p.mass())
        .map(|(x, m)| m * G * x.y)
        .sum()
}

fn all_finite(p: &Particles) -> bool {
    p.position().iter().all(|x| x.is_finite())
        && p.velocity().iter().all(|v| v.is_finite())
        && p.angular_velocity().iter().all(|w| w.is_finite())
        && p.force().iter().all(|f| f.is_finite())
}

/// Largest pair or wall overlap at the current positions.
fn max_overlap(sim: &Simulation) -> f64 {
    let p = sim.particles();
    let b = sim.sim_box();
    let mut o: f64 = 0.0;
    for [i, j] in sim.pairs() {
        let (i, j) = (*i as usize, *j as usize);
        let d = b.minimum_image(p.position()[i] - p.position()[j]).length();
        o = o.max(p.radius()[i] + p.radius()[j] - d);
    }
    for (x, r) in p.position().iter().zip(p.radius()) {
        o = o.max(r - x.y);
        if b.top_wall() {
            o = o.max(x.y + r - b.ly());
        }
    }
    o
}

/// An `n × n` periodic bed of three layers of touching spheres of radius R on
/// the bottom wall: a square layer, a layer in its hollows, and a layer in the
/// hollows of that one (body-centred stacking, every grain of the upper layers
/// rests on four). Returns the positions and the box.
fn lattice_bed(n: usize, height: f64, top_wall: bool) -> (Vec<DVec3>, SimBox) {
    let a = 2.0 * R;
    let dy = R * std::f64::consts::SQRT_2;
    let mut x = Vec::new();
    for layer in 0..3 {
        let off = if layer % 2 == 1 { R } else { 0.0 };
        let y = R + layer as f64 * dy;
        for i in 0..n {
            for k in 0..n {
                x.push(DVec3::new(
                    (i as f64 + 0.5) * a + off,
                    y,
                    (k as f64 + 0.5) * a + off,
                ));
            }
        }
    }
    let l = n as f64 * a;
    (
        x,
        SimBox::new(l, height, l).unwrap().with_top_wall(top_wall),
    )
}

fn bed_sim(n: usize, height: f64, top_wall: bool, cfg: SimConfig) -> Simulation {
    let (x, b) = lattice_bed(n, height, top_wall);
    let p = Particles::from_spheres(&x, &vec![R; x.len()], RHO).unwrap();
    Simulation::new(p, b, paper_law(), cfg).unwrap()
}

// ---------------------------------------------------------------------------
// Deep overlaps
// ---------------------------------------------------------------------------

#[test]
fn a_crowd_of_deeply_overlapping_grains_in_a_closed_box_relaxes_without_creating_energy() {
    // 64 grains dropped on a 4 × 4 × 4 lattice of spacing 0.5 D (overlaps of half
    // a diameter with every neighbour) in a closed box with gravity.
    let mut x = Vec::new();
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..4 {
                x.push(DVec3::new(
                    4.0 * D + 0.5 * D * i as f64,
                    4.0 * D + 0.5 * D * j as f64,
                    4.0 * D + 0.5 * D * k as f64,
                ));
            }
        }
    }
    let p = Particles::from_spheres(&x, &vec![R; x.len()], RHO).unwrap();
    let b = SimBox::new(10.0 * D, 10.0 * D, 10.0 * D)
        .unwrap()
        .with_top_wall(true);
    let mut sim = Simulation::new(p, b, paper_law(), config(None, None)).unwrap();
    let mut g = Gravity::earth();
    sim.prime(&mut [&mut g]);
    let e0 = sim.elastic_energy() + potential(sim.particles());
    let mut e_max: f64 = 0.0;
    for step in 0..20_000 {
        sim.step(&mut [&mut g]);
        if step % 100 == 0 {
            let p = sim.particles();
            assert!(all_finite(p));
            let e = kinetic(p) + potential(p) + sim.elastic_energy();
            e_max = e_max.max(e);
        }
    }
    let p = sim.particles();
    // Total mechanical energy never exceeds the initial (velocity-Verlet error < 2 %).
    assert!(e_max <= 1.02 * e0, "energy grew: {e_max} > {e0}");
    // Everything stays in the closed box.
    assert!(
        p.position()
            .iter()
            .all(|x| x.y > 0.0 && x.y < 10.0 * D && x.x >= 0.0 && x.x < 10.0 * D)
    );
    // And the crowd has spread: no overlap left deeper than 0.1 D.
    assert!(max_overlap(&sim) < 0.1 * D, "overlap {}", max_overlap(&sim));
}

// ---------------------------------------------------------------------------
// Coincident centres
// ---------------------------------------------------------------------------

#[test]
fn three_coincident_centres_separate_along_the_vertical_without_nan() {
    // Two coincident grains: crates/saltation-dem/tests/hard_cases.rs.
    for n in [3usize, 4] {
        let c = DVec3::new(10.0 * D, 20.0 * D, 10.0 * D);
        let p = Particles::from_spheres(&vec![c; n], &vec![R; n], RHO).unwrap();
        let b = SimBox::new(20.0 * D, 40.0 * D, 20.0 * D).unwrap();
        let mut sim = Simulation::new(p, b, paper_law(), config(None, None)).unwrap();
        sim.prime(&mut []);
        let e0 = sim.elastic_energy();
        assert!(e0.is_finite() && e0 > 0.0);
        for _ in 0..3000 {
            sim.step(&mut []);
            assert!(all_finite(sim.particles()), "{n} coincident grains: NaN");
        }
        let p = sim.particles();
        // The documented normal of a zero-distance pair is +y for the lower index:
        // the grains separate along y only; x and z are untouched.
        for x in p.position() {
            assert!((x.x - c.x).abs() < 1e-15 && (x.z - c.z).abs() < 1e-15);
        }
        let mut ys: Vec<f64> = p.position().iter().map(|x| x.y).collect();
        ys.sort_by(f64::total_cmp);
        for w in ys.windows(2) {
            assert!(w[1] - w[0] > D * 0.999, "{n} grains: y = {ys:?}");
        }
        assert!(kinetic(p) <= e0, "{n} grains: energy created");
    }
}

// ---------------------------------------------------------------------------
// A 10 m/s impact
// ---------------------------------------------------------------------------

#[test]
fn ten_metre_per_second_wall_impact_has_the_analytic_overlap_and_rebound() {
    let v = 10.0;
    let mut p = Particles::new();
    p.push(DVec3::new(5.0 * D, R + 1e-7, 5.0 * D), R, RHO)
        .unwrap();
    p.velocity_mut()[0] = DVec3::new(0.0, -v, 0.0);
    let b = SimBox::new(10.0 * D, 1.0, 10.0 * D).unwrap();
    let mut sim = Simulation::new(p, b, paper_law(), config(None, None)).unwrap();
    let m = mass();
    let mut o_max: f64 = 0.0;
    for _ in 0..200 {
        sim.step(&mut []);
        o_max = o_max.max(max_overlap(&sim));
    }
    let bound = v * (m / 500.0).sqrt(); // all kinetic energy in the spring
    // The dashpot takes some: 0.8 × bound < max overlap ≤ bound (≈ 0.47 R).
    assert!(
        o_max <= bound && o_max > 0.8 * bound,
        "overlap {o_max}, bound {bound}"
    );
    assert!(o_max < R);
    let vy = sim.particles().velocity()[0].y;
    // tc/dt = 20 (the default): rebound within 2 % of e v.
    assert!((vy / (0.9 * v) - 1.0).abs() < 0.02, "rebound {vy}");
}

#[test]
fn ten_metre_per_second_impact_into_a_bed_splashes_without_creating_energy() {
    let mut sim = bed_sim(6, 40.0 * D, true, config(None, None));
    let ly = sim.sim_box().ly();
    let n_bed = sim.particles().len();
    // Settle the lattice's contacts under gravity first.
    let mut g = Gravity::earth();
    for _ in 0..2000 {
        sim.step(&mut [&mut g]);
    }
    // The impactor: 10 m/s at 15° below the horizontal, 2 D above the bed.
    let top = sim
        .particles()
        .position()
        .iter()
        .map(|x| x.y)
        .fold(0.0, f64::max);
    let mut x: Vec<DVec3> = sim.particles().position().to_vec();
    x.push(DVec3::new(1.5 * D, top + 2.0 * D, 1.3 * D));
    let mut v: Vec<DVec3> = sim.particles().velocity().to_vec();
    let a = 15f64.to_radians();
    v.push(DVec3::new(10.0 * a.cos(), -10.0 * a.sin(), 0.0));
    let mut p = Particles::from_spheres(&x, &vec![R; x.len()], RHO).unwrap();
    p.velocity_mut().copy_from_slice(&v);
    let b = *sim.sim_box();
    let mut sim = Simulation::new(p, b, paper_law(), config(None, None)).unwrap();
    sim.prime(&mut [&mut g]);
    let e0 = kinetic(sim.particles()) + potential(sim.particles()) + sim.elastic_energy();
    let bound = (2.0 * e0 / 500.0).sqrt();
    let mut o_max: f64 = 0.0;
    let mut e_max: f64 = 0.0;
    for step in 0..10_000 {
        sim.step(&mut [&mut g]);
        o_max = o_max.max(max_overlap(&sim));
        if step % 50 == 0 {
            let p = sim.particles();
            assert!(all_finite(p));
            e_max = e_max.max(kinetic(p) + potential(p) + sim.elastic_energy());
        }
    }
    let p = sim.particles();
    assert!(e_max <= 1.01 * e0, "energy grew: {e_max} > {e0}");
    // No spring can hold more than the total energy: δ ≤ √(2E/kn) (≈ 0.24 D).
    assert!(
        o_max <= bound && o_max < 0.5 * D,
        "overlap {o_max}, bound {bound}"
    );
    assert!(p.position().iter().all(|x| x.y > 0.0 && x.y < ly));
    // The impact moved bed grains (a splash) but did not blow the bed apart.
    let moved = p.velocity()[..n_bed]
        .iter()
        .filter(|v| v.length() > 1e-2)
        .count();
    assert!(moved > 0);
    assert_eq!(p.len(), n_bed + 1);
}

// ---------------------------------------------------------------------------
// dt at the stability limit
// ---------------------------------------------------------------------------

#[test]
fn bed_at_the_stability_limit_stays_bounded_under_gravity() {
    // Multi-contact grains have higher normal-mode frequencies than a pair:
    // this checks that tc/dt = 8 is still stable in a packed bed.
    let law = paper_law();
    let probe = bed_sim(6, 20.0 * D, false, config(None, None));
    let dt = probe.contact_time() / MIN_STEPS_PER_CONTACT;
    let mut sim = bed_sim(6, 20.0 * D, false, config(Some(dt), None));
    assert!((sim.law().kn() - law.kn()).abs() < 1e-12);
    let mut g = Gravity::earth();
    let x0: Vec<DVec3> = sim.particles().position().to_vec();
    for step in 0..20_000 {
        sim.step(&mut [&mut g]);
        if step % 1000 == 0 {
            assert!(all_finite(sim.particles()));
        }
    }
    let p = sim.particles();
    let drift = p
        .position()
        .iter()
        .zip(&x0)
        .map(|(a, b)| sim.sim_box().minimum_image(*a - *b).length())
        .fold(0.0, f64::max);
    assert!(drift < 1e-3 * D, "bed moved by {drift} m");
    assert!(p.max_speed() < 1e-3, "max speed {}", p.max_speed());
}

// ---------------------------------------------------------------------------
// A bed at rest for 10⁶ steps
// ---------------------------------------------------------------------------

/// Runs the lattice bed for `steps` steps under gravity; returns (largest
/// displacement, largest speed, number asleep at the end).
fn bed_at_rest(steps: u64, sleep: Option<SleepConfig>) -> (f64, f64, usize) {
    let mut sim = bed_sim(4, 20.0 * D, false, config(Some(1e-6), sleep));
    let mut g = Gravity::earth();
    let x0: Vec<DVec3> = sim.particles().position().to_vec();
    let mut v_max: f64 = 0.0;
    for step in 0..steps {
        sim.step(&mut [&mut g]);
        if step % 10_000 == 0 {
            assert!(all_finite(sim.particles()), "non-finite at step {step}");
            v_max = v_max.max(sim.particles().max_speed());
        }
    }
    let p = sim.particles();
    assert!(all_finite(p));
    assert_eq!(sim.step_count(), steps);
    let drift = p
        .position()
        .iter()
        .zip(&x0)
        .map(|(a, b)| sim.sim_box().minimum_image(*a - *b).length())
        .fold(0.0, f64::max);
    let asleep = p.status().iter().filter(|s| **s == Status::Asleep).count();
    (drift, v_max.max(p.max_speed()), asleep)
}

#[test]
fn bed_at_rest_for_a_million_steps_with_sleeping_stays_put_and_falls_asleep() {
    let (drift, v_max, asleep) = bed_at_rest(1_000_000, Some(SleepConfig::default()));
    // Only the settling of the lattice's contacts (mg/kn ≈ 2e-10 m per layer).
    assert!(drift < 1e-4 * D, "drift {drift}");
    assert!(v_max < 1e-4, "max speed {v_max}");
    assert_eq!(asleep, 48, "every grain should be asleep");
}

// ---------------------------------------------------------------------------
// The coupled simulator at θ/θc = 0 and 100, ⟨ε⟩ = 0 and huge
// ---------------------------------------------------------------------------

mod coupled {
    use super::*;
    use saltation::bed::Bed;
    use saltation::{SceneConfig, Schedule, SimError, Simulation as Salt};

    /// A 6 × 150 × 6 D scene over the three-layer lattice bed.
    fn scene(shields_ratio: f64, dissipation: f64) -> (SceneConfig, Bed) {
        let mut s = SceneConfig::small(6.0, 6.0, 3.0);
        s.shields_ratio = Schedule::constant(shields_ratio);
        s.dissipation = dissipation;
        let (mut x, _) = lattice_bed(6, s.box_size()[1], false);
        // A sparse fourth layer (a quarter of the hollows): grains that stand
        // above h0 and feel the wind, as on a rough bed.
        let y4 = R + 3.0 * R * std::f64::consts::SQRT_2;
        for i in (0..6).step_by(2) {
            for k in (0..6).step_by(2) {
                x.push(DVec3::new(
                    (i as f64 + 0.5) * D + R,
                    y4,
                    (k as f64 + 0.5) * D + R,
                ));
            }
        }
        let bed = Bed {
            radius: vec![R; x.len()],
            position: x,
            status: None,
            settled: true,
            settling_time: 0.0,
            state: None,
        };
        (s, bed)
    }

    fn bed_top(sim: &Salt) -> f64 {
        sim.dem()
            .particles()
            .position()
            .iter()
            .map(|x| x.y)
            .fold(0.0, f64::max)
    }

    #[test]
    fn zero_shields_ratio_leaves_the_bed_at_rest_without_turbulence_and_unentrained_with_it() {
        // No mean wind (the facade clamps u* to the smallest positive f64).
        // Without turbulence the bed stays at rest.
        let (s, bed) = scene(0.0, 0.0);
        let mut sim = Salt::new(s, &bed, 1).unwrap();
        let top0 = bed_top(&sim);
        for _ in 0..20_000 {
            sim.step().unwrap();
        }
        sim.check_finite().unwrap();
        assert!(bed_top(&sim) < top0 + 1e-3 * D);
        assert!(sim.dem().particles().max_speed() < 1e-3);
        // Settling creep only: Q* = q / (ρs √((s−1) g D³)) below 1e-6.
        let q_star = sim.flux() / sim.scene().flux_scale();
        assert!(q_star.abs() < 1e-6, "Q* {q_star}");
        assert!(sim.wind().node_speeds().iter().all(|u| u.is_finite()));

        // With turbulence (⟨ε⟩ = 0.05) the tracer velocities rock the exposed
        // grains, but none is entrained: no grain becomes airborne (centre
        // above h0 + airborne_height_d D) and none outruns the tracers' σu.
        let (s, bed) = scene(0.0, 0.05);
        let sigma_u = s.tracer_sigma();
        let airborne = s.airborne_height_d * D;
        let mut sim = Salt::new(s, &bed, 1).unwrap();
        for _ in 0..20_000 {
            sim.step().unwrap();
        }
        sim.check_finite().unwrap();
        assert!(bed_top(&sim) < sim.bed_height() + airborne);
        assert!(sim.dem().particles().max_speed() < sigma_u);
    }

    #[test]
    fn hundred_times_threshold_runs_finite_with_grains_slower_than_the_top_wind() {
        let (s, bed) = scene(100.0, 0.05);
        let u_star = s.shear_velocity(100.0);
        let ly = s.box_size()[1];
        let mut sim = Salt::new(s, &bed, 1).unwrap();
        let h0 = sim.bed_height();
        // Unladen log law at the top of the box: no grain can outrun it.
        let u_top = u_star / 0.4 * ((ly - h0) / (D / 30.0)).ln();
        let mut lifted = false;
        for step in 0..20_000 {
            match sim.step() {
                Ok(()) => {}
                // A grain may be thrown out through the open top: a typed error.
                Err(SimError::NonFinite { .. }) => break,
                Err(e) => panic!("unexpected error {e}"),
            }
            if step % 500 == 0 {
                sim.check_finite().unwrap();
                let p = sim.dem().particles();
                assert!(p.max_speed() < u_top, "speed {} ≥ {u_top}", p.max_speed());
                lifted |= p.position().iter().any(|x| x.y > h0 + 5.0 * D);
            }
        }
        assert!(lifted, "θ/θc = 100 must entrain grains");
        assert!(sim.flux().is_finite() && sim.flux() > 0.0);
        assert!(
            sim.wind()
                .node_speeds()
                .iter()
                .all(|u| u.is_finite() && *u >= 0.0)
        );
    }

    #[test]
    fn zero_dissipation_switches_turbulence_off_and_is_seed_independent() {
        let run = |seed: u64| {
            let (s, bed) = scene(2.0, 0.0);
            let mut sim = Salt::new(s, &bed, seed).unwrap();
            assert!(sim.tracers().is_none());
            for _ in 0..3000 {
                sim.step().unwrap();
            }
            sim.dem()
                .particles()
                .velocity()
                .iter()
                .flat_map(|v| v.to_array())
                .map(f64::to_bits)
                .collect::<Vec<u64>>()
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn negative_or_non_finite_dissipation_is_a_typed_error() {
        for eps in [-0.01, f64::NAN, f64::INFINITY] {
            let (s, bed) = scene(1.02, eps);
            assert!(
                matches!(Salt::new(s, &bed, 1), Err(SimError::Config(_))),
                "⟨ε⟩ = {eps} accepted"
            );
        }
    }

    #[test]
    fn huge_dissipation_is_a_typed_error_or_runs_finite() {
        // 1e6 kg m⁻¹ s⁻³ (σu ≈ 550 m/s) and 1e300 (beyond f64 for the derived scales).
        for eps in [1e6, 1e300] {
            let (s, bed) = scene(1.02, eps);
            match Salt::new(s, &bed, 1) {
                Ok(mut sim) => {
                    for _ in 0..2000 {
                        match sim.step() {
                            Ok(()) => {}
                            Err(SimError::NonFinite { .. }) => break,
                            Err(e) => panic!("⟨ε⟩ = {eps}: unexpected error {e}"),
                        }
                    }
                    let t = sim.tracers().unwrap();
                    for c in 0..3 {
                        assert!(t.velocity(c).iter().all(|v| v.is_finite()));
                    }
                }
                Err(SimError::Turbulence(_) | SimError::Config(_)) => {}
                Err(e) => panic!("⟨ε⟩ = {eps}: unexpected error {e}"),
            }
        }
    }
}
