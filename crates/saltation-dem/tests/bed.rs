//! N5 (settled packing fraction), bed-file round trip, and what a sleeping
//! bed holds when it is woken.

use glam::DVec3;
use saltation_dem::{
    BedFile, BedSpec, Gravity, LinearSpringDashpot, SimConfig, SleepConfig, Status, draw_diameters,
    prepare_bed,
};

const D: f64 = 2e-4;

#[test]
fn diameters_are_seeded_truncated_gaussian() {
    let a = draw_diameters(20_000, D, 0.15, 5).unwrap();
    assert_eq!(a, draw_diameters(20_000, D, 0.15, 5).unwrap());
    assert!(
        a.iter()
            .all(|d| (0.55 * D - 1e-18..=1.45 * D + 1e-18).contains(d))
    );
    let mean = a.iter().sum::<f64>() / a.len() as f64;
    let sd = (a.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
    assert!((mean / D - 1.0).abs() < 0.005, "mean {mean}");
    // A ±3σ truncation reduces the standard deviation by 1.4 %.
    assert!((sd / (0.15 * D) - 0.986).abs() < 0.02, "sd {sd}");
    assert!(draw_diameters(10, D, 0.5, 1).is_err());
}

#[test]
#[ignore = "pour and settle, about a minute in release"]
fn n5_settled_bed_has_packing_fraction_between_058_and_064() {
    let mut spec = BedSpec::paper(8.0 * D, 8.0 * D, 11);
    spec.damping = 100.0;
    spec.undamped_time = 0.02;
    let law = LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap();
    let config = SimConfig {
        dt: Some(1e-6),
        ..SimConfig::default()
    };
    let bed = prepare_bed(&spec, law, config).unwrap();
    eprintln!(
        "N5: phi {:.4}, height {:.2} D, max speed {:e} m/s, KE ratio {:e}, settle time {:.3} s, {} grains",
        bed.packing_fraction,
        bed.height / D,
        bed.max_speed,
        bed.kinetic_energy_ratio,
        bed.settle_time,
        bed.simulation.particles().len()
    );
    assert!(
        (0.58..=0.64).contains(&bed.packing_fraction),
        "phi = {}",
        bed.packing_fraction
    );
    assert!(bed.max_speed < 1e-4);
    assert!(
        (bed.height / D - 12.0).abs() < 1.5,
        "height {} D",
        bed.height / D
    );
}

/// A 4 × 4 D bed of `layers` layers (seed `seed`), quickly damped, and the
/// paper's contact law.
fn small_bed(seed: u64, layers: f64) -> (BedSpec, LinearSpringDashpot) {
    let mut spec = BedSpec::paper(4.0 * D, 4.0 * D, seed);
    spec.layers = layers;
    spec.damping = 100.0;
    spec.undamped_time = 0.01;
    (spec, LinearSpringDashpot::new(500.0, 0.9, 0.5).unwrap())
}

/// Regression: a bed too thin for the bulk window (under about 4 D)
/// reported a NaN packing fraction.
#[test]
fn thin_bed_reports_a_finite_packing_fraction() {
    let (spec, law) = small_bed(3, 2.0);
    let config = SimConfig {
        dt: Some(1e-6),
        ..SimConfig::default()
    };
    let bed = prepare_bed(&spec, law, config).unwrap();
    assert!(
        bed.packing_fraction.is_finite() && (0.2..0.7).contains(&bed.packing_fraction),
        "phi = {}",
        bed.packing_fraction
    );
    assert!(
        bed.height.is_finite() && bed.height < 4.0 * D,
        "height {}",
        bed.height / D
    );
}

#[test]
fn bed_file_round_trips() {
    let text = "# Box: x in [0, 0.01) periodic, z in [0, 0.002) periodic\ndiameter,x,y,z\n0.0002,0.001,0.0001,0.001\n0.00019,0.003,0.0001,0.001\n";
    let bed = BedFile::read(text.as_bytes()).unwrap();
    let mut out = Vec::new();
    bed.write(&mut out).unwrap();
    assert_eq!(BedFile::read(out.as_slice()).unwrap(), bed);
    assert!(BedFile::read("diameter,x,y,z\n1,2,3\n".as_bytes()).is_err());
    assert!(BedFile::read("x,y\n".as_bytes()).is_err());
    assert!(BedFile::read("diameter,x,y,z\n-1,0,0,0\n".as_bytes()).is_err());
}

/// The residual force a grain falls asleep with (the acceptance is 100 m/s²)
/// is no frozen motion: in a packing of kn = 500 N/m it is a sub-nanometre
/// offset from equilibrium. A bed settled with sleeping on, woken all at once
/// (sleeping off), holds 1–100 m/s² of unbalanced force in most of its
/// grains, yet none of the grains that were asleep moves at the sleep speed
/// in the following 2 ms (docs/performance.md, `## saltation`: why the bed
/// behind an impact stays awake).
#[test]
fn waking_a_sleeping_bed_at_once_releases_no_motion_above_the_sleep_speed() {
    let (spec, law) = small_bed(5, 3.0);
    let sleep = SleepConfig::default();
    let config = SimConfig {
        dt: Some(1e-6),
        sleep: Some(sleep),
        ..SimConfig::default()
    };
    let mut sim = prepare_bed(&spec, law, config).unwrap().simulation;
    let slept: Vec<usize> = (0..sim.particles().len())
        .filter(|&i| sim.particles().status()[i] == Status::Asleep)
        .collect();
    assert!(
        slept.len() * 2 > sim.particles().len(),
        "{} of {} asleep",
        slept.len(),
        sim.particles().len()
    );
    sim.set_sleep(None);
    let mut g = Gravity::new(DVec3::new(0.0, -9.81, 0.0));
    sim.prime(&mut [&mut g]);
    let p = sim.particles();
    let loaded = slept
        .iter()
        .filter(|&&i| p.force()[i].length() > p.mass()[i])
        .count();
    assert!(
        loaded * 2 > slept.len(),
        "only {loaded} of {} sleepers held more than 1 m/s2",
        slept.len()
    );
    let mut fastest = 0.0f64;
    for _ in 0..2000 {
        sim.step(&mut [&mut g]);
        let p = sim.particles();
        for &i in &slept {
            fastest = fastest.max(p.velocity()[i].length());
        }
    }
    eprintln!(
        "{} of {} grains asleep, {loaded} of them above 1 m/s2 when woken; fastest afterwards {fastest:e} m/s",
        slept.len(),
        sim.particles().len()
    );
    assert!(
        fastest < sleep.speed,
        "a woken sleeper reached {fastest:e} m/s"
    );
}
