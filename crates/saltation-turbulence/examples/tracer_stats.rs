//! Stationary statistics and speed of a default tracer ensemble (Re_λ = 970,
//! ⟨ε⟩ = 0.05 kg/(m s³) per unit volume, ρ_a = 1.174 kg/m³, ν = 1.5e-5 m²/s).
//!
//! ```text
//! cargo run --release -p saltation-turbulence --example tracer_stats -- --json
//! options: --tracers N (50000)  --steps S (400)  --step-over-tchi X (0.05)
//!          --timing-steps K (200)  --seed SEED (2015)
//! ```
//!
//! The statistics come from S steps of h = X T_χ over N tracers started in the
//! stationary state (every step is sampled; all three components pooled).
//! `tracer_steps_per_s` is measured separately at the DEM step h = 1e-6 s with
//! all rayon threads; `tracer_steps_per_cpu_s` divides by the process CPU time
//! instead (Linux only), which is the per-core figure on a loaded machine.

#![allow(clippy::print_stdout)] // an example reports on stdout

use std::time::Instant;

use saltation_turbulence::stats::Moments;
use saltation_turbulence::{Closure, ModelInputs, PAPER_AIR_DENSITY, TracerBatch};

/// Process CPU time (user + system) in seconds from /proc/self/stat.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    // USER_HZ is 100 on every mainstream Linux configuration.
    Some((utime + stime) / 100.0)
}

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let json = args.iter().any(|a| a == "--json");
    let n: usize = arg(&args, "--tracers", 50_000);
    let steps: usize = arg(&args, "--steps", 400);
    let x: f64 = arg(&args, "--step-over-tchi", 0.05);
    let timing_steps: usize = arg(&args, "--timing-steps", 200);
    let seed: u64 = arg(&args, "--seed", 2015);

    let model = ModelInputs::from_volumetric_dissipation(
        0.05,
        PAPER_AIR_DENSITY,
        1.5e-5,
        Closure::ReLambda(970.0),
    )?
    .build()?;
    let mut batch = TracerBatch::new(model, n, seed);
    let h = x * model.chi_time();
    let su = [0, 1, 2].map(|c| model.component_sigma_u2(c).sqrt());
    let sa = model.acceleration_variance().sqrt();
    let (mut mu, mut ma) = (Moments::default(), Moments::default());
    for _ in 0..steps {
        batch.step(h)?;
        for (c, suc) in su.iter().enumerate() {
            batch.velocity(c).iter().for_each(|u| mu.push(u / suc));
            batch.acceleration(c).iter().for_each(|a| ma.push(a / sa));
        }
    }

    // Speed at the DEM step.
    let mut timing = TracerBatch::new(model, n, seed + 1);
    let cpu0 = cpu_seconds();
    let t0 = Instant::now();
    for _ in 0..timing_steps {
        timing.step(1e-6)?;
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = match (cpu0, cpu_seconds()) {
        (Some(a), Some(b)) if b > a => Some(b - a),
        _ => None,
    };
    let total = (n * timing_steps) as f64;
    let out = serde_json::json!({
        "re_lambda": model.re_lambda(),
        "mean_dissipation_m2_s3": model.mean_dissipation(),
        "tracers": n,
        "steps": steps,
        "step_over_t_chi": x,
        "var_u_ratio": mu.variance(),
        "flatness_u": mu.flatness(),
        "var_a_ratio": ma.variance(),
        "flatness_a": ma.flatness(),
        "flatness_a_predicted": model.acceleration_flatness(),
        "sigma_chi2": model.sigma_chi2(),
        "tracer_steps_per_s": total / wall,
        "tracer_steps_per_cpu_s": cpu.map(|c| total / c),
        "threads": rayon::current_num_threads(),
    });
    if json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}
