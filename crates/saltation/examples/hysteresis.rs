//! Hysteresis of the onset of saltation: θ/θc ramps down from `--high` to
//! `--low` and back up, once without and once with grain feeding, and the
//! flux and airborne count are printed per θ/θc bin of each leg.
//!
//! ```text
//! cargo run --release --example hysteresis
//! cargo run --release --example hysteresis -- --leg 10 --high 1.3 --low 0.6 --feed 0.005
//! ```

use std::io::Write;
use std::path::PathBuf;

use clap::Parser;
use rayon::prelude::*;
use saltation::bed::settled_bed;
use saltation::{RunOptions, SceneConfig, Schedule, run_scene};

#[derive(Debug, Parser)]
#[command(about = "Ramp θ/θc down and up, with and without feeding")]
struct Args {
    /// Highest θ/θc.
    #[arg(long, default_value_t = 1.5)]
    high: f64,
    /// Lowest θ/θc.
    #[arg(long, default_value_t = 0.7)]
    low: f64,
    /// Seconds spent holding `high` before the ramp, and per ramp leg (the
    /// default is a demonstration of minutes; the tunnel ramps took minutes of
    /// physical time, see docs/performance.md for the cost).
    #[arg(long, default_value_t = 0.1)]
    leg: f64,
    /// Feed rate (kg m⁻¹ s⁻¹) of the fed run.
    #[arg(long, default_value_t = 0.002)]
    feed: f64,
    /// ⟨ε⟩ (kg m⁻¹ s⁻³).
    #[arg(long, default_value_t = 0.02)]
    dissipation: f64,
    /// Number of θ/θc bins per leg in the report.
    #[arg(long, default_value_t = 5)]
    bins: usize,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Folder of cached settled beds.
    #[arg(long)]
    bed_cache: Option<PathBuf>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = Args::parse();
    let mut scene = SceneConfig::paper();
    scene.dissipation = a.dissipation;
    // hold high, ramp down, ramp up
    scene.shields_ratio = Schedule::constant(a.high)
        .ramp(a.leg, 2.0 * a.leg, a.low)?
        .ramp(2.0 * a.leg, 3.0 * a.leg, a.high)?;
    let cache = a
        .bed_cache
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("saltation-beds"));
    settled_bed(&scene, a.seed, &cache)?;
    let runs: Vec<_> = [0.0, a.feed]
        .par_iter()
        .map(|&feed| {
            let mut s = scene.clone();
            s.feed_rate = Schedule::constant(feed);
            let mut o = RunOptions::new(3.0 * a.leg);
            o.seed = a.seed;
            o.bed_cache = Some(cache.clone());
            (feed, run_scene(&s, &o))
        })
        .collect();
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "θ/θc: hold {} for {} s, ramp to {} and back ({} s per leg), ⟨ε⟩ = {}",
        a.high, a.leg, a.low, a.leg, a.dissipation
    )?;
    for (feed, res) in runs {
        let rep = match res {
            Ok(r) => r,
            Err(e) => {
                writeln!(out, "feed {feed}: failed: {e}")?;
                continue;
            }
        };
        writeln!(out, "\nfeed = {feed} kg m⁻¹ s⁻¹")?;
        writeln!(
            out,
            "{:>6} {:>7} {:>12} {:>9}",
            "leg", "θ/θc", "q kg/(m s)", "airborne"
        )?;
        let s = &rep.series;
        for (leg, t0, t1) in [
            ("down", a.leg, 2.0 * a.leg),
            ("up", 2.0 * a.leg, 3.0 * a.leg),
        ] {
            for b in 0..a.bins {
                let lo = t0 + (t1 - t0) * b as f64 / a.bins as f64;
                let hi = t0 + (t1 - t0) * (b + 1) as f64 / a.bins as f64;
                let idx: Vec<usize> = (0..s.time.len())
                    .filter(|&i| s.time[i] >= lo && s.time[i] < hi)
                    .collect();
                if idx.is_empty() {
                    continue;
                }
                let n = idx.len() as f64;
                let q = idx.iter().map(|&i| s.flux[i]).sum::<f64>() / n;
                let air = idx.iter().map(|&i| s.airborne[i] as f64).sum::<f64>() / n;
                let r = idx.iter().map(|&i| s.shields_ratio[i]).sum::<f64>() / n;
                writeln!(out, "{leg:>6} {r:>7.3} {q:>12.3e} {air:>9.2}")?;
            }
        }
    }
    Ok(())
}
