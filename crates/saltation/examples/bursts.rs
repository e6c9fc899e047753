//! The README's main job: the paper's scene at θ/θc = 1.02 over a sweep of
//! the mean dissipation ⟨ε⟩ (kg m⁻¹ s⁻³), printing the burst statistics of
//! the virtual camera per ⟨ε⟩ (the paper's Fig. 7: no entrainment at the low
//! end, bursts with shrinking waiting times in between, near-continuous flux
//! at the top).
//!
//! ```text
//! cargo run --release --example bursts                      # default sweep, minutes
//! cargo run --release --example bursts -- --duration 60 --seeds 1 --eps 0.005,0.01,0.02,0.03,0.04,0.05,0.06
//! ```
//!
//! Each ⟨ε⟩ runs over several seeds (bed packings and tracer streams); the
//! runs are pooled per ⟨ε⟩. The waiting time is estimated as the camera's
//! quiet time over the number of burst onsets, pooled over the seeds
//! (`saltation_bursts::QuietExposure`): short runs rarely hold two bursts,
//! but every run adds quiet time, and every run that entrains adds an
//! onset, so the estimate is defined from the first onset on and tends to
//! the mean waiting time as the runs grow. With no onset the table shows
//! the quiet time seen as a lower bound (`> T`).
//!
//! That pooled wait mixes two waits, which the last two columns give apart
//! (`saltation_bursts::Detection::quiet_exposure_split`): `1st s`, the
//! quiet time before each run's first burst per run that entrained (the
//! wait for a bed at rest to entrain), and `between s`, the quiet time
//! after a run's first burst per later onset (the wait between bursts).
//! Short runs measure mostly the first; the 240 s records of
//! docs/validation.md found the second three times longer.
//!
//! The settled beds are prepared once (cached per seed) and shared by the
//! sweep; the runs go in parallel on the available cores. Ctrl-C ends the
//! runs early; what was simulated so far is reported.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Parser;
use rayon::prelude::*;
#[path = "support/scene_args.rs"]
mod scene_args;
use saltation::bed::settled_bed_or_stop;
use saltation::bursts::QuietExposure;
use saltation::{RunOptions, RunSummary, Schedule, run_scene};
use scene_args::SceneArgs;

#[derive(Debug, Parser)]
#[command(about = "The paper scene at θ/θc = 1.02 over a sweep of ⟨ε⟩, with burst statistics")]
struct Args {
    /// Simulated seconds per run (the default keeps the sweep to minutes on
    /// two cores; burst size statistics need far longer runs, see
    /// docs/performance.md).
    #[arg(long, default_value_t = 0.2)]
    duration: f64,
    /// The ⟨ε⟩ values (kg m⁻¹ s⁻³), comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [0.005, 0.01, 0.02, 0.04, 0.06])]
    eps: Vec<f64>,
    /// θ/θc.
    #[arg(long, default_value_t = 1.02)]
    shields_ratio: f64,
    /// Reference Lagrangian time T_L0 (s) of the tracers.
    #[arg(long)]
    lagrangian_time: Option<f64>,
    /// Seeds (bed and tracers), comma-separated: every ⟨ε⟩ runs once per seed.
    #[arg(long, value_delimiter = ',', default_values_t = [1, 2, 3, 4])]
    seeds: Vec<u64>,
    /// Folder for each run's outputs (one sub-folder per ⟨ε⟩ and seed).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Folder of cached settled beds.
    #[arg(long)]
    bed_cache: Option<PathBuf>,
    /// The scene (the paper's unless `--config`, `--small` (a smaller box
    /// `LX,LZ,LAYERS` in D, 150 D tall) or `--footprint LX,LZ`); the flags
    /// above are set over it.
    #[command(flatten)]
    scene: SceneArgs,
    /// Speed knob: a frozen floor this many D below h0: grains asleep below
    /// it are never woken (`SceneConfig::frozen_depth_d`, which follows h0;
    /// until 2026-12-22 this flag fixed the grains below the initial h0);
    /// 0 keeps the whole packing mobile. Not recommended for the 12-layer
    /// bed (docs/speed-vs-error.md, `## Frozen floor`).
    #[arg(long, alias = "frozen-depth", default_value_t = 0.0)]
    fixed_depth: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let mut scene = args.scene.scene()?;
    scene.shields_ratio = Schedule::constant(args.shields_ratio);
    if let Some(tl) = args.lagrangian_time {
        scene.lagrangian_time = tl;
    }
    scene.frozen_depth_d = (args.fixed_depth > 0.0).then_some(args.fixed_depth);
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
        "scene {:?} D, θ/θc = {}, T_L0 = {} s, {} s per run, seeds {:?}{}",
        scene.box_d,
        args.shields_ratio,
        scene.lagrangian_time,
        args.duration,
        args.seeds,
        match scene.frozen_depth_d {
            Some(d) => format!(", a frozen floor at h0 − {d} D"),
            None => String::new(),
        }
    )?;
    out.flush()?;
    drop(out);
    let t = std::time::Instant::now();
    let cached: Vec<bool> = args
        .seeds
        .par_iter()
        .map(|&seed| settled_bed_or_stop(&scene, seed, &cache, &stop).map(|(_, c)| c))
        .collect::<Result<_, _>>()?;
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "beds: {} of {} from the cache ({:.1} s)",
        cached.iter().filter(|c| **c).count(),
        cached.len(),
        t.elapsed().as_secs_f64()
    )?;
    writeln!(
        out,
        "{:>8} {:>5} {:>12} {:>9} {:>7} {:>8} {:>7} {:>8}",
        "⟨ε⟩", "seed", "q kg/(m s)", "airborne", "bursts", "quiet s", "onsets", "wall s"
    )?;
    out.flush()?;
    drop(out);
    // Every (⟨ε⟩, seed) run in parallel; each line is printed as its run
    // ends, then the pooled table in the order of ⟨ε⟩ given.
    let jobs: Vec<(f64, u64)> = args
        .eps
        .iter()
        .flat_map(|&e| args.seeds.iter().map(move |&s| (e, s)))
        .collect();
    let results: Vec<(f64, Option<RunSummary>)> = jobs
        .par_iter()
        .map(|&(eps, seed)| {
            let mut s = scene.clone();
            s.dissipation = eps;
            let options = RunOptions {
                duration: args.duration,
                seed,
                out_dir: args
                    .out
                    .as_ref()
                    .map(|d| d.join(format!("eps_{eps}_seed_{seed}"))),
                bed_cache: Some(cache.clone()),
                stop: Some(Arc::clone(&stop)),
                ..RunOptions::new(args.duration)
            };
            let (line, summary) = match run_scene(&s, &options) {
                Ok(r) => {
                    let s = r.summary;
                    (
                        format!(
                            "{eps:>8} {seed:>5} {:>12.3e} {:>9.3} {:>7} {:>8.3} {:>7} {:>8.1}",
                            s.mean_flux,
                            s.airborne_mean,
                            s.bursts,
                            s.quiet_time,
                            s.burst_onsets,
                            s.wall_s
                        ),
                        Some(s),
                    )
                }
                Err(e) => (format!("{eps:>8} {seed:>5} failed: {e}"), None),
            };
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "{line}");
            let _ = out.flush();
            (eps, summary)
        })
        .collect();
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "\npooled over the seeds (entrained: runs with grains airborne or a burst; wait: quiet time / onsets; 1st: before each run's first burst; between: after it):"
    )?;
    writeln!(
        out,
        "{:>8} {:>8} {:>10} {:>12} {:>9} {:>7} {:>10} {:>8} {:>10} {:>10}",
        "⟨ε⟩",
        "σu m/s",
        "entrained",
        "q kg/(m s)",
        "airborne",
        "onsets",
        "wait s",
        "wall s",
        "1st s",
        "between s"
    )?;
    // Quiet time per onset, or the quiet time seen as a lower bound.
    let wait = |q: &QuietExposure| match q.mean_wait() {
        Some(w) => format!("{w:.3}"),
        None => format!("> {:.2}", q.quiet_seconds),
    };
    for &eps in &args.eps {
        let runs: Vec<&RunSummary> = results
            .iter()
            .filter(|(e, _)| e.to_bits() == eps.to_bits())
            .filter_map(|(_, s)| s.as_ref())
            .collect();
        if runs.is_empty() {
            writeln!(out, "{eps:>8} no run finished")?;
            continue;
        }
        let n = runs.len() as f64;
        let entrained = runs
            .iter()
            .filter(|s| s.airborne_mean > 0.0 || s.bursts > 0)
            .count();
        let mut pooled = [QuietExposure::default(); 3];
        for s in &runs {
            pooled[0] += QuietExposure {
                quiet_seconds: s.quiet_time,
                onsets: s.burst_onsets,
            };
            pooled[1] += s.first_onset;
            pooled[2] += s.between_bursts;
        }
        let onsets = pooled[0].onsets;
        let mut s = scene.clone();
        s.dissipation = eps;
        writeln!(
            out,
            "{eps:>8} {:>8.3} {:>10} {:>12.3e} {:>9.3} {onsets:>7} {:>10} {:>8.1} {:>10} {:>10}",
            s.tracer_sigma(),
            format!("{entrained}/{}", runs.len()),
            runs.iter().map(|s| s.mean_flux).sum::<f64>() / n,
            runs.iter().map(|s| s.airborne_mean).sum::<f64>() / n,
            wait(&pooled[0]),
            runs.iter().map(|s| s.wall_s).sum::<f64>(),
            wait(&pooled[1]),
            wait(&pooled[2]),
        )?;
    }
    Ok(())
}
