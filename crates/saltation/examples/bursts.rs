//! The README's main job: the paper's scene at θ/θc = 1.02 over a sweep of
//! the mean dissipation ⟨ε⟩ (kg m⁻¹ s⁻³), printing the burst statistics of
//! the virtual camera per ⟨ε⟩ (the paper's Fig. 7: no entrainment at the low
//! end, bursts with shrinking waiting times in between, near-continuous flux
//! at the top).
//!
//! ```text
//! cargo run --release --example bursts                      # short default sweep
//! cargo run --release --example bursts -- --duration 60 --eps 0.005,0.01,0.02,0.03,0.04,0.05,0.06
//! ```
//!
//! The settled bed is prepared once (cached per seed) and shared by the
//! sweep; the runs of the sweep go in parallel on the available cores.
//! Ctrl-C ends the runs early; what was simulated so far is reported.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Parser;
use rayon::prelude::*;
use saltation::bed::settled_bed;
use saltation::{RunOptions, SceneConfig, Schedule, run_scene};

#[derive(Debug, Parser)]
#[command(about = "The paper scene at θ/θc = 1.02 over a sweep of ⟨ε⟩, with burst statistics")]
struct Args {
    /// Simulated seconds per ⟨ε⟩ (the default keeps the sweep to minutes on
    /// two cores; burst statistics need far longer runs, see docs/performance.md).
    #[arg(long, default_value_t = 0.1)]
    duration: f64,
    /// The ⟨ε⟩ values (kg m⁻¹ s⁻³), comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [0.005, 0.01, 0.02, 0.06])]
    eps: Vec<f64>,
    /// θ/θc.
    #[arg(long, default_value_t = 1.02)]
    shields_ratio: f64,
    /// Reference Lagrangian time T_L0 (s) of the tracers.
    #[arg(long)]
    lagrangian_time: Option<f64>,
    /// Seed (bed and tracers).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Folder for each run's outputs (one sub-folder per ⟨ε⟩).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Folder of cached settled beds.
    #[arg(long)]
    bed_cache: Option<PathBuf>,
    /// A smaller box `LX,LZ,LAYERS` (in D) instead of the paper's 50 × 7.5 D, 12 layers.
    #[arg(long, value_delimiter = ',')]
    small: Option<Vec<f64>>,
    /// Speed knob: grains deeper than this many D below h0 never move
    /// (`SceneConfig::fixed_depth_d`); 0 keeps the whole packing mobile.
    #[arg(long, default_value_t = 0.0)]
    fixed_depth: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let mut scene = match args.small.as_deref() {
        Some([lx, lz, layers]) => SceneConfig::small(*lx, *lz, *layers),
        Some(_) => return Err("--small takes LX,LZ,LAYERS".into()),
        None => SceneConfig::paper(),
    };
    scene.shields_ratio = Schedule::constant(args.shields_ratio);
    if let Some(tl) = args.lagrangian_time {
        scene.lagrangian_time = tl;
    }
    scene.fixed_depth_d = (args.fixed_depth > 0.0).then_some(args.fixed_depth);
    let cache = args
        .bed_cache
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("saltation-beds"));
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))?;
    }
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "scene {:?} D, θ/θc = {}, T_L0 = {} s, {} s per ⟨ε⟩, seed {}{}",
        scene.box_d,
        args.shields_ratio,
        scene.lagrangian_time,
        args.duration,
        args.seed,
        match scene.fixed_depth_d {
            Some(d) => format!(", grains fixed below h0 − {d} D"),
            None => String::new(),
        }
    )?;
    let t = std::time::Instant::now();
    let (bed, cached) = settled_bed(&scene, args.seed, &cache)?;
    writeln!(
        out,
        "bed: {} grains ({}, {:.1} s)",
        bed.radius.len(),
        if cached {
            "from the cache"
        } else {
            "settled now"
        },
        t.elapsed().as_secs_f64()
    )?;
    writeln!(
        out,
        "{:>8} {:>8} {:>12} {:>9} {:>7} {:>11} {:>8}",
        "⟨ε⟩", "σu m/s", "q kg/(m s)", "airborne", "bursts", "wait s", "wall s"
    )?;
    out.flush()?;
    drop(out);
    // Each line is printed as its run ends (the runs go in parallel), then
    // the table again in the order of ⟨ε⟩ given.
    let lines: Vec<String> = args
        .eps
        .par_iter()
        .map(|&eps| {
            let mut s = scene.clone();
            s.dissipation = eps;
            let options = RunOptions {
                duration: args.duration,
                seed: args.seed,
                out_dir: args.out.as_ref().map(|d| d.join(format!("eps_{eps}"))),
                bed_cache: Some(cache.clone()),
                progress: false,
                stop: Some(Arc::clone(&stop)),
            };
            let sigma = s.tracer_sigma();
            let line = match run_scene(&s, &options) {
                Ok(r) => {
                    let s = r.summary;
                    let wait = s
                        .mean_waiting_time
                        .map_or("-".to_owned(), |w| format!("{w:.3}"));
                    format!(
                        "{eps:>8} {sigma:>8.3} {:>12.3e} {:>9.3} {:>7} {:>11} {:>8.1}",
                        s.mean_flux, s.airborne_mean, s.bursts, wait, s.wall_s
                    )
                }
                Err(e) => format!("{eps:>8} failed: {e}"),
            };
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "{line}");
            let _ = out.flush();
            line
        })
        .collect();
    if lines.len() > 1 {
        let mut out = std::io::stdout().lock();
        writeln!(out, "in the order of ⟨ε⟩ given:")?;
        for line in &lines {
            writeln!(out, "{line}")?;
        }
    }
    Ok(())
}
