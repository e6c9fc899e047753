//! The error sleeping causes: one grain impacting a settled bed, with sleeping off and on.
//!
//! ```text
//! cargo run --release -p saltation-dem --example sleep_error
//! ```
//! Paper contact parameters (kn = 500 N/m, e = 0.9, μ = 0.5, dt = 1e-6 s), a bed of
//! 6 layers in 16 D × 8 D prepared by `prepare_bed`, settled further, then two copies
//! (same checkpoint): sleeping off, and sleeping on (run until the bed is asleep).
//! A grain hits at 2 m/s, 15° from the horizontal. Printed: the impactor's rebound
//! velocity, the number of bed grains moved by more than 0.1 D and 0.5 D ("ejecta"),
//! and the position differences between the runs after 20 ms, next to the chaotic
//! baseline of a run without sleeping whose impact speed differs by 1e-9.
#![allow(clippy::print_stdout, reason = "an example program reports on stdout")]

use glam::DVec3;
use saltation_dem::{
    BedSpec, Gravity, LinearSpringDashpot, SimConfig, Simulation, SleepConfig, ViscousDamping,
    prepare_bed,
};

const D: f64 = 2e-4;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let law = LinearSpringDashpot::new(500.0, 0.9, 0.5)?;
    let mut spec = BedSpec::paper(16.0 * D, 8.0 * D, 21);
    spec.layers = 6.0;
    spec.damping = 100.0;
    spec.undamped_time = 0.02;
    let config = SimConfig {
        dt: Some(1e-6),
        ..SimConfig::default()
    };
    let bed = prepare_bed(&spec, law, config)?;
    let mut sim = bed.simulation;
    let mut g = Gravity::earth();
    let mut damp = ViscousDamping::new(2_000.0)?;
    for _ in 0..20_000 {
        sim.step(&mut [&mut g, &mut damp]);
    }
    let mut ckpt = Vec::new();
    sim.save_checkpoint(&mut ckpt)?;
    let n_bed = sim.particles().len();
    let top = sim
        .particles()
        .position()
        .iter()
        .map(|x| x.y)
        .fold(0.0, f64::max);

    let mut results = Vec::new();
    // Third run: sleeping off, impact speed changed by 1e-9 (the chaotic baseline).
    for (sleep, dv) in [(false, 0.0), (true, 0.0), (false, 1e-9)] {
        let mut s = Simulation::load_checkpoint(ckpt.as_slice(), law)?;
        if sleep {
            s.set_sleep(Some(SleepConfig::default()));
            for _ in 0..3_000 {
                s.step(&mut [&mut g]);
            }
        } else {
            for _ in 0..3_000 {
                s.step(&mut [&mut g]);
            }
        }
        let asleep_before = n_bed - s.awake().len();
        let x0: Vec<DVec3> = s.particles().position().to_vec();
        let angle = 15f64.to_radians();
        let k = s.add_particle(
            DVec3::new(2.0 * D, top + 2.0 * D, 4.0 * D),
            DVec3::new(2.0 * angle.cos(), -2.0 * angle.sin(), 0.0) * (1.0 + dv),
            0.5 * D,
            2650.0,
        )?;
        let t0 = std::time::Instant::now();
        let mut awake_sum = 0usize;
        for _ in 0..20_000 {
            s.step(&mut [&mut g]);
            awake_sum += s.awake().len();
        }
        let wall = t0.elapsed().as_secs_f64();
        let b = *s.sim_box();
        let disp: Vec<f64> = (0..n_bed)
            .map(|i| {
                b.minimum_image(s.particles().position()[i] - x0[i])
                    .length()
            })
            .collect();
        let moved01 = disp.iter().filter(|d| **d > 0.1 * D).count();
        let moved05 = disp.iter().filter(|d| **d > 0.5 * D).count();
        println!(
            "sleep {sleep}, impact speed perturbation {dv:e}: asleep before impact {asleep_before}/{n_bed}, mean awake during impact {:.0}, impactor v = {:?} m/s, y = {:.2} D, bed grains moved > 0.1 D: {moved01}, > 0.5 D: {moved05}, wall {wall:.2} s",
            awake_sum as f64 / 20_000.0,
            s.particles().velocity()[k],
            s.particles().position()[k].y / D
        );
        results.push((
            s.particles().position().to_vec(),
            s.particles().velocity()[k],
            wall,
            disp,
        ));
    }
    let bx = *sim.sim_box();
    let compare = |label: &str,
                   a: &(Vec<DVec3>, DVec3, f64, Vec<f64>),
                   b: &(Vec<DVec3>, DVec3, f64, Vec<f64>)| {
        let diff: Vec<f64> = (0..n_bed)
            .map(|i| bx.minimum_image(a.0[i] - b.0[i]).length())
            .collect();
        let rms = (diff.iter().map(|d| d * d).sum::<f64>() / n_bed as f64).sqrt();
        let max = diff.iter().copied().fold(0.0, f64::max);
        println!(
            "{label} after 20 ms: bed grain positions rms {:.3e} D, max {:.3e} D; impactor |Δv| {:.3e} m/s (|v| {:.3} m/s); wall-time ratio {:.2}",
            rms / D,
            max / D,
            (a.1 - b.1).length(),
            a.1.length(),
            a.2 / b.2
        );
    };
    compare("sleep on vs off", &results[0], &results[1]);
    compare(
        "chaotic baseline (off vs off, impact speed x (1 + 1e-9))",
        &results[0],
        &results[2],
    );
    Ok(())
}
