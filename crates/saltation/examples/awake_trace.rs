//! Traces the cost of a paper-scene run: per interval, the awake grains, the
//! airborne grains and the wall time, so that the cost of transport can be
//! attributed to the stretches where the bed is awake.
//!
//! `cargo run --release -p saltation --example awake_trace -- [--config JSON] [--seed N]
//!  [--duration S] [--dissipation EPS] [--every S]`
//!
//! Prints one line per interval (time, mean awake, max awake, airborne, wall
//! ms) and a JSON summary at the end.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use saltation::bed::settled_bed;
use saltation::{SceneConfig, Simulation};

#[derive(Debug, clap::Parser)]
#[command(about = "Awake grains, airborne grains and wall time per interval of a paper-scene run")]
struct Args {
    /// Seed (bed and tracers).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated seconds.
    #[arg(long, default_value_t = 0.2)]
    duration: f64,
    /// Interval of the printed lines (s).
    #[arg(long, default_value_t = 0.005)]
    every: f64,
    /// JSON object of `SceneConfig` fields patched into the paper scene.
    #[arg(long)]
    config: Option<String>,
    /// ⟨ε⟩ (kg m⁻¹ s⁻³).
    #[arg(long, default_value_t = 0.02)]
    dissipation: f64,
    /// Only the JSON summary.
    #[arg(long)]
    quiet: bool,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Args {
        seed,
        duration,
        every,
        config,
        dissipation,
        quiet,
    } = clap::Parser::parse();
    let mut scene = SceneConfig::paper();
    scene.dissipation = dissipation;
    if let Some(c) = config {
        scene = scene.patched(&c)?;
    }
    let cache = std::env::temp_dir().join("saltation-beds");
    let (bed, _) = settled_bed(&scene, seed, &cache)?;
    let mut sim = Simulation::new(scene.clone(), &bed, seed)?;
    let steps = scene.steps_in(duration);
    let per = scene.steps_in(every);
    let airborne_y = |sim: &Simulation| sim.bed_height() + scene.airborne_height_d * scene.diameter;
    let (mut sum_awake, mut max_awake, mut sum_air, mut n) = (0u64, 0usize, 0usize, 0u64);
    let (mut tot_flux, mut tot_air, mut tot_n) = (0.0, 0usize, 0u64);
    let t_start = Instant::now();
    let mut t0 = Instant::now();
    let mut last_rebuilds = 0;
    for s in 1..=steps {
        sim.step()?;
        let a = sim.awake_count();
        sum_awake += a as u64;
        max_awake = max_awake.max(a);
        n += 1;
        if s % 1000 == 0 {
            let y = airborne_y(&sim);
            let air = sim
                .dem()
                .particles()
                .position()
                .iter()
                .filter(|x| x.y > y)
                .count();
            sum_air += air;
            tot_air += air;
            tot_flux += sim.flux();
            tot_n += 1;
        }
        if s % per == 0 {
            if !quiet {
                // Speeds of the awake grains by decade: <1e-5, 1e-5.., .., >=1e-1 m/s.
                let mut hist = [0usize; 6];
                let pp = sim.dem().particles();
                // Why awake: fast (v), spinning (ω r), loaded (|F|/m), or quiet (counting).
                let mut why = [0usize; 4];
                for i in 0..pp.len() {
                    if !pp.status()[i].is_awake() {
                        continue;
                    }
                    let r = pp.radius()[i];
                    if pp.velocity()[i].length() >= scene.sleep_speed {
                        why[0] += 1;
                    } else if pp.angular_velocity()[i].length() * r >= scene.sleep_speed {
                        why[1] += 1;
                    } else if pp.force()[i].length() >= scene.sleep_acceleration * pp.mass()[i] {
                        why[2] += 1;
                    } else {
                        why[3] += 1;
                    }
                }
                println!("      fast/spin/loaded/quiet: {why:?}");
                for (v, st) in pp.velocity().iter().zip(pp.status()) {
                    if st.is_awake() {
                        let l = v.length().max(1e-300).log10().floor() as i32;
                        hist[(l + 5).clamp(0, 5) as usize] += 1;
                    }
                }
                println!("      speeds <1e-5..>=1e-1: {hist:?}");
                println!(
                    "{:.3} awake_mean {:.0} awake_max {} airborne {:.2} rebuilds {} wall_ms {:.0}",
                    sim.time(),
                    sum_awake as f64 / n as f64,
                    max_awake,
                    sum_air as f64 / (per / 1000).max(1) as f64,
                    sim.dem().rebuild_count() - last_rebuilds,
                    t0.elapsed().as_secs_f64() * 1e3
                );
            }
            t0 = Instant::now();
            last_rebuilds = sim.dem().rebuild_count();
            (sum_awake, max_awake, sum_air, n) = (0, 0, 0, 0);
        }
    }
    println!(
        "{{\"seed\":{seed},\"rebuilds\":{},\"wall_s\":{},\"particle_steps\":{},\"flux_1ms_mean\":{},\"airborne_1ms_mean\":{}}}",
        sim.dem().rebuild_count(),
        t_start.elapsed().as_secs_f64(),
        sim.particle_steps(),
        tot_flux / tot_n as f64,
        tot_air as f64 / tot_n as f64
    );
    Ok(())
}
