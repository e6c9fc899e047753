//! Hard cases: deep overlaps, coincident centres, fast impacts, grains leaving the box,
//! too-large time steps, the stability limit, and a bed at rest.

use glam::DVec3;
use saltation_dem::{
    BedSpec, ContactLaw, DemError, Gravity, LinearSpringDashpot, Particles, SimBox, SimConfig,
    Simulation, Status, ViscousDamping, prepare_bed,
};

const D: f64 = 2e-4;
const RHO: f64 = 2650.0;

fn law() -> LinearSpringDashpot {
    LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap()
}

fn pdt(dt: f64) -> SimConfig {
    SimConfig {
        dt: Some(dt),
        ..SimConfig::default()
    }
}

#[test]
fn deep_initial_overlap_keeps_energy_bounded_and_finite() {
    let mut p = Particles::new();
    p.push(DVec3::new(5.0 * D, 5.0 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap();
    p.push(DVec3::new(5.4 * D, 5.0 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap(); // 60 % overlap
    p.push(DVec3::new(5.0 * D, 0.2 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap(); // deep in the floor
    let b = SimBox::new(10.0 * D, 10.0 * D, 10.0 * D).unwrap();
    let mut sim = Simulation::new(p, b, law(), SimConfig::default()).unwrap();
    sim.prime(&mut []);
    let e0 = sim.elastic_energy();
    assert!(e0 > 0.0);
    for _ in 0..20_000 {
        sim.step(&mut []);
        let e = sim.particles().kinetic_energy() + sim.elastic_energy();
        assert!(
            e.is_finite() && e <= e0 * (1.0 + 1e-3),
            "energy {e} grew beyond the initial {e0}"
        );
        assert!(sim.particles().position().iter().all(|x| x.is_finite()));
    }
    // The overlap was resolved and the grains fly apart.
    let x = sim.particles().position();
    assert!(sim.sim_box().minimum_image(x[0] - x[1]).length() > D);
    assert!(x[2].y > 0.5 * D);
}

#[test]
fn coincident_centres_separate_without_nan() {
    let mut p = Particles::new();
    p.push(DVec3::new(5.0 * D, 5.0 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap();
    p.push(DVec3::new(5.0 * D, 5.0 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap();
    let b = SimBox::new(10.0 * D, 10.0 * D, 10.0 * D)
        .unwrap()
        .with_top_wall(true);
    let mut sim = Simulation::new(p, b, law(), SimConfig::default()).unwrap();
    for _ in 0..5_000 {
        sim.step(&mut []);
    }
    let x = sim.particles().position();
    assert!(
        x.iter()
            .chain(sim.particles().velocity())
            .all(|v| v.is_finite())
    );
    assert!((x[0] - x[1]).length() > D, "still overlapping");
}

#[test]
fn grain_at_10_m_per_s_does_not_tunnel_into_the_bed() {
    // A layer of fixed grains on the floor, one grain falling onto it at 10 m/s.
    let b = SimBox::new(10.0 * D, 50.0 * D, 10.0 * D).unwrap();
    let mut p = Particles::new();
    for ix in 0..10 {
        for iz in 0..10 {
            p.push(
                DVec3::new((ix as f64 + 0.5) * D, 0.5 * D, (iz as f64 + 0.5) * D),
                0.5 * D,
                RHO,
            )
            .unwrap();
        }
    }
    let k = p
        .push(DVec3::new(5.0 * D, 3.0 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap();
    p.velocity_mut()[k] = DVec3::new(0.0, -10.0, 0.0);
    let mut sim = Simulation::new(p, b, law(), pdt(1e-6)).unwrap();
    sim.fix_below(D);
    let mut g = Gravity::earth();
    let mut lowest = f64::INFINITY;
    for _ in 0..2_000 {
        sim.step(&mut [&mut g]);
        lowest = lowest.min(sim.particles().position()[k].y);
    }
    // It lands in a hollow of the layer (resting centre height 1.21 D) with a peak
    // overlap of ≈ 0.17 D at 10 m/s; tunnelling would take it below the layer's top, 1 D.
    assert!(lowest > D, "impactor went down to {} D", lowest / D);
    assert!(
        sim.particles().velocity()[k].y > 5.0,
        "no rebound: {:?}",
        sim.particles().velocity()[k]
    );
    assert!(
        sim.particles().status()[..100]
            .iter()
            .all(|s| *s == Status::Fixed)
    );
}

#[test]
fn grain_leaving_the_box_top_keeps_flying() {
    let b = SimBox::new(10.0 * D, 10.0 * D, 10.0 * D).unwrap();
    let mut p = Particles::new();
    p.push(DVec3::new(5.0 * D, 0.5 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap();
    let k = p
        .push(DVec3::new(5.0 * D, 8.0 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap();
    p.velocity_mut()[k] = DVec3::new(1.0, 5.0, 0.0);
    let mut sim = Simulation::new(p, b, law(), pdt(1e-6)).unwrap();
    for _ in 0..20_000 {
        sim.step(&mut []);
    }
    let x = sim.particles().position()[k];
    assert!((x.y - (8.0 * D + 5.0 * 0.02)).abs() < 1e-9, "y = {}", x.y);
    assert!((0.0..b.lx()).contains(&x.x), "x not wrapped: {}", x.x);
}

#[test]
fn extreme_stiffness_with_too_large_dt_is_a_typed_error() {
    let mut p = Particles::new();
    p.push(DVec3::new(5.0 * D, 5.0 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap();
    let b = SimBox::new(10.0 * D, 10.0 * D, 10.0 * D).unwrap();
    let stiff = LinearSpringDashpot::new(1e9, 0.9, 0.5).unwrap();
    match Simulation::new(p.clone(), b, stiff, pdt(1e-6)) {
        Err(DemError::TimeStepTooLarge { ratio, .. }) => assert!(ratio < 8.0),
        other => panic!("expected TimeStepTooLarge, got {other:?}"),
    }
    assert!(matches!(
        Simulation::new(p.clone(), b, law(), pdt(-1.0)),
        Err(DemError::InvalidParameter { .. })
    ));
    assert!(matches!(
        Simulation::new(p, b, law(), pdt(f64::NAN)),
        Err(DemError::InvalidParameter { .. })
    ));
}

#[test]
fn dt_at_the_stability_limit_is_accepted_and_stays_stable() {
    let mut p = Particles::new();
    p.push(DVec3::new(5.0 * D, 5.0 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap();
    p.push(DVec3::new(6.05 * D, 5.0 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap();
    p.velocity_mut()[0] = DVec3::new(1.0, 0.0, 0.0);
    let b = SimBox::new(20.0 * D, 10.0 * D, 10.0 * D).unwrap();
    let m = p.mass()[0];
    let tc = law().contact_time(0.5 * m, 0.25 * D, 1.0);
    let mut sim = Simulation::new(p.clone(), b, law(), pdt(tc / 8.0)).unwrap();
    assert!(Simulation::new(p, b, law(), pdt(tc / 7.99)).is_err());
    let e0 = sim.particles().kinetic_energy();
    for _ in 0..400 {
        sim.step(&mut []);
    }
    let e1 = sim.particles().kinetic_energy();
    // One collision at e = 0.9 keeps ≈ 0.9² of the relative-motion energy; coarse steps shift it a little.
    assert!(e1 < e0 && e1 > 0.8 * e0, "energy ratio {}", e1 / e0);
}

fn small_settled_bed() -> Simulation {
    let mut spec = BedSpec::paper(6.0 * D, 6.0 * D, 3);
    spec.layers = 4.0;
    spec.damping = 100.0;
    spec.undamped_time = 0.01;
    let mut sim = prepare_bed(&spec, law(), pdt(1e-6)).unwrap().simulation;
    // Bring the residual speeds (< 1e-4 m/s after preparation) down to rest.
    let mut g = Gravity::earth();
    let mut damp = ViscousDamping::new(2_000.0).unwrap();
    for _ in 0..20_000 {
        sim.step(&mut [&mut g, &mut damp]);
    }
    sim
}

fn max_displacement(steps: usize) -> f64 {
    let mut sim = small_settled_bed();
    let x0 = sim.particles().position().to_vec();
    let mut g = Gravity::earth();
    for _ in 0..steps {
        sim.step(&mut [&mut g]);
    }
    let b = *sim.sim_box();
    sim.particles()
        .position()
        .iter()
        .zip(&x0)
        .map(|(a, c)| b.minimum_image(*a - *c).length())
        .fold(0.0, f64::max)
}

#[test]
fn settled_bed_stays_at_rest_for_1e5_steps() {
    let d = max_displacement(100_000);
    eprintln!("bed at rest, 1e5 steps: largest displacement {:e} D", d / D);
    assert!(d < 1e-6 * D, "largest displacement {} D", d / D);
}

#[test]
#[ignore = "1e6 steps, about 30 s in release"]
fn settled_bed_stays_at_rest_for_1e6_steps() {
    let d = max_displacement(1_000_000);
    eprintln!("bed at rest, 1e6 steps: largest displacement {:e} D", d / D);
    assert!(d < 1e-6 * D, "largest displacement {} D", d / D);
}
