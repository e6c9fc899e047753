//! Saturated flux against θ/θc: runs the scene at each θ/θc, discards the
//! transient and prints the mean flux q and Q* = q / (ρs √((s−1) g D³)).
//!
//! ```text
//! cargo run --release --example flux_vs_shields
//! cargo run --release --example flux_vs_shields -- --ratios 1.5,2,3,4 --duration 5 --transient 2
//! ```
//!
//! The paper's footprint (50 × 7.5 D) holds only a handful of airborne
//! grains; `--small LX,LZ,LAYERS` or `--footprint LX,LZ` gives other boxes.

use std::io::Write;
use std::path::PathBuf;

use clap::Parser;
use rayon::prelude::*;
use saltation::bed::settled_bed;
use saltation::{RunOptions, SceneConfig, Schedule, run_scene};

#[derive(Debug, Parser)]
#[command(about = "Saturated flux against θ/θc")]
struct Args {
    /// θ/θc values, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1.5, 2.5, 4.0])]
    ratios: Vec<f64>,
    /// Simulated seconds per run (the default is a demonstration; saturated
    /// means need seconds, see docs/performance.md for the cost).
    #[arg(long, default_value_t = 0.2)]
    duration: f64,
    /// Seconds discarded at the start of each run.
    #[arg(long, default_value_t = 0.1)]
    transient: f64,
    /// ⟨ε⟩ (kg m⁻¹ s⁻³).
    #[arg(long, default_value_t = 0.02)]
    dissipation: f64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Footprint `LX,LZ` in D (paper box height and 12 layers).
    #[arg(long, value_delimiter = ',')]
    footprint: Option<Vec<f64>>,
    /// Folder of cached settled beds.
    #[arg(long)]
    bed_cache: Option<PathBuf>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let mut scene = SceneConfig::paper();
    if let Some(f) = &args.footprint {
        let [lx, lz] = f[..] else {
            return Err("--footprint takes LX,LZ".into());
        };
        scene.box_d = [lx, scene.box_d[1], lz];
    }
    scene.dissipation = args.dissipation;
    scene.transient = args.transient;
    let cache = args
        .bed_cache
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("saltation-beds"));
    settled_bed(&scene, args.seed, &cache)?;
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "box {:?} D, ⟨ε⟩ = {}, {} s per run ({} s transient)",
        scene.box_d, args.dissipation, args.duration, args.transient
    )?;
    writeln!(
        out,
        "{:>7} {:>8} {:>12} {:>10} {:>9} {:>7}",
        "θ/θc", "u* m/s", "q kg/(m s)", "Q*", "airborne", "wall s"
    )?;
    let runs: Vec<_> = args
        .ratios
        .par_iter()
        .map(|&r| {
            let mut s = scene.clone();
            s.shields_ratio = Schedule::constant(r);
            let mut o = RunOptions::new(args.duration);
            o.seed = args.seed;
            o.bed_cache = Some(cache.clone());
            (r, s.shear_velocity(r), run_scene(&s, &o))
        })
        .collect();
    for (r, u, res) in runs {
        match res {
            Ok(rep) => {
                let s = rep.summary;
                writeln!(
                    out,
                    "{r:>7} {u:>8.4} {:>12.3e} {:>10.3e} {:>9.2} {:>7.1}",
                    s.mean_flux,
                    s.mean_flux / scene.flux_scale(),
                    s.airborne_mean,
                    s.wall_s
                )?;
            }
            Err(e) => writeln!(out, "{r:>7} failed: {e}")?,
        }
    }
    Ok(())
}
