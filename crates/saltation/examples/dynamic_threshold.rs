//! The dynamic (cessation) threshold θd of the paper scene by bisection of
//! kick runs (`saltation::threshold`; saltation_physics.md §10, P3): at each
//! θ/θc held constant, transport is started by feeding grains for a moment
//! and left to itself; θd is bracketed between a θ/θc whose transport died
//! and one whose transport reached the horizon. Each seed (bed and
//! tracers) is bisected on its own, the seeds in parallel.
//!
//! ```text
//! cargo run --release --example dynamic_threshold
//! cargo run --release --example dynamic_threshold -- --low 0.85 --high 1.0 --tolerance 0.01 \
//!     --seeds 1,2 --horizon 1 --bed-cache /tmp/beds --json
//! cargo run --release --example dynamic_threshold -- --small 10,5,3 --low 0.5 --high 4
//! cargo run --release --example dynamic_threshold -- --ramp 1.2,0.1,0.3 --hold 0.5 --seeds 1,2
//! ```
//!
//! `--ramp START,RATE,END` measures the cessation threshold the tunnel's way
//! instead (P3's "from ramp-down runs"): the kick at START, `--hold` seconds
//! there, then θ/θc falls at RATE per second to END; each seed's run reports
//! the θ/θc at which its last grain landed, and the airborne count and flux
//! per θ/θc bin on the way down.
//!
//! The default is the mean wind alone (`--dissipation 0`): the model's
//! impact threshold. With tracers on, the turbulence can also entrain the
//! bed by itself, which a kick run does not tell from survival while the
//! kick's grains still fly (see the module docs of `saltation::threshold`).
//! A surviving run in the paper box costs minutes of CPU per simulated
//! second (docs/performance.md); a dying one stops at its extinction.

use std::io::Write;
use std::path::PathBuf;

use clap::Parser;
use rayon::prelude::*;
use saltation::SceneConfig;
use saltation::bed::settled_bed;
#[path = "support/scene_args.rs"]
mod scene_args;
use scene_args::SceneArgs;

use saltation::threshold::{
    Bracket, KickOutcome, KickTest, RampOutcome, RampTest, bisect, kick_run, ramp_run,
};

#[derive(Debug, Parser)]
#[command(about = "Bracket the dynamic threshold θd/θc by kick runs")]
struct Args {
    /// Low end of the bracket (θ/θc).
    #[arg(long, default_value_t = 0.8)]
    low: f64,
    /// High end of the bracket (θ/θc).
    #[arg(long, default_value_t = 1.0)]
    high: f64,
    /// Width of the final bracket (θ/θc).
    #[arg(long, default_value_t = 0.0125)]
    tolerance: f64,
    /// Instead of bisecting: one kick run per θ/θc given here (comma-separated)
    /// and seed, all in parallel, and per θ/θc the fraction of seeds whose
    /// transport survived. Near θd survival is a matter of chance in a small
    /// box (one bed's kick can die at a θ/θc above one where it survived), so
    /// this is the measurement to trust; a bisection assumes it is not.
    #[arg(long, value_delimiter = ',', conflicts_with = "ramp")]
    ratios: Option<Vec<f64>>,
    /// Instead of bisecting: one ramp-down run per seed, `START,RATE,END`
    /// (θ/θc, θ/θc per second, θ/θc; module `saltation::threshold`,
    /// `RampTest`).
    #[arg(long, value_delimiter = ',')]
    ramp: Option<Vec<f64>>,
    /// `--ramp`: seconds at START after the kick, and at END after the ramp.
    #[arg(long, default_value_t = 0.5)]
    hold: f64,
    /// `--ramp`: width of the θ/θc bins of the profile.
    #[arg(long, default_value_t = 0.05)]
    bin: f64,
    /// ⟨ε⟩ (kg m⁻¹ s⁻³); 0 switches the tracers off (the mean wind alone).
    #[arg(long, default_value_t = 0.0)]
    dissipation: f64,
    /// Seeds (beds and tracers), comma-separated; each is bisected on its own.
    #[arg(long, alias = "seed", value_delimiter = ',', default_values_t = [1])]
    seeds: Vec<u64>,
    /// Simulated seconds a surviving run reaches.
    #[arg(long, default_value_t = 1.0)]
    horizon: f64,
    /// The kick `RATE,SECONDS`: grains fed at RATE (kg m⁻¹ s⁻¹) for SECONDS.
    #[arg(long, value_delimiter = ',', default_values_t = [0.02, 0.05])]
    kick: Vec<f64>,
    /// Seconds without an airborne grain that make the transport extinct.
    #[arg(long, default_value_t = 0.1)]
    quiet: f64,
    /// The scene (the paper's unless `--config`, `--small` or `--footprint`);
    /// the flags above set θ/θc, ⟨ε⟩ and the feed over it.
    #[command(flatten)]
    scene: SceneArgs,
    /// Folder of cached settled beds.
    #[arg(long)]
    bed_cache: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let mut scene = args.scene.scene()?;
    if !(args.dissipation.is_finite() && args.dissipation >= 0.0) {
        return Err(format!(
            "--dissipation must be finite and >= 0, got {}",
            args.dissipation
        )
        .into());
    }
    scene.dissipation = args.dissipation;
    scene.validate()?;
    let [rate, seconds] = args.kick[..] else {
        return Err("--kick takes RATE,SECONDS".into());
    };
    let test = KickTest {
        kick_rate: rate,
        kick_duration: seconds,
        horizon: args.horizon,
        quiet: args.quiet,
    };
    let cache = args
        .bed_cache
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("saltation-beds"));
    if let Some(ramp) = &args.ramp {
        let [start, rate, end] = ramp[..] else {
            return Err("--ramp takes START,RATE,END".into());
        };
        let ramp = RampTest {
            start,
            hold: args.hold,
            rate,
            end,
            bin: args.bin,
            kick: test,
        };
        return ramps(&args, &ramp, &scene, &cache);
    }
    if !args.json {
        writeln!(
            std::io::stdout().lock(),
            "dynamic threshold: box {:?} D, ⟨ε⟩ = {}, kick {} kg m⁻¹ s⁻¹ for {} s, horizon {} s, \
             extinct after {} s without an airborne grain; {}, seeds {:?}",
            scene.box_d,
            scene.dissipation,
            test.kick_rate,
            test.kick_duration,
            test.horizon,
            test.quiet,
            match &args.ratios {
                Some(r) => format!("θ/θc {r:?}"),
                None => format!(
                    "bracket [{}, {}] to {}",
                    args.low, args.high, args.tolerance
                ),
            },
            args.seeds
        )?;
    }
    let t = std::time::Instant::now();
    if let Some(ratios) = &args.ratios {
        return scan(&args, ratios, &scene, &test, &cache, t);
    }
    let results: Vec<(u64, Bracket)> = args
        .seeds
        .par_iter()
        .map(|&seed| -> Result<(u64, Bracket), String> {
            let (bed, _) = settled_bed(&scene, seed, &cache).map_err(|e| e.to_string())?;
            let b = bisect(args.low, args.high, args.tolerance, |ratio| {
                let o = kick_run(&scene, &bed, seed, ratio, &test)?;
                if !args.json {
                    let _ = writeln!(std::io::stdout().lock(), "{}", describe(seed, &o));
                }
                Ok(o)
            })
            .map_err(|e| e.to_string())?;
            Ok((seed, b))
        })
        .collect::<Result<_, _>>()?;
    let wall = t.elapsed().as_secs_f64();
    if args.json {
        let seeds: Vec<serde_json::Value> = results
            .iter()
            .map(|(seed, b)| serde_json::json!({"seed": seed, "bracket": b}))
            .collect();
        writeln!(
            std::io::stdout().lock(),
            "{}",
            serde_json::json!({
                "scene": scene,
                "test": test,
                "low": args.low,
                "high": args.high,
                "tolerance": args.tolerance,
                "seeds": seeds,
                "wall_s": wall,
            })
        )?;
        return Ok(());
    }
    writeln!(
        std::io::stdout().lock(),
        "\n| seed | θd/θc above (kick died) | θd/θc at or below (kick survived) | runs |"
    )?;
    writeln!(std::io::stdout().lock(), "|---:|---:|---:|---:|")?;
    let show = |x: Option<f64>| x.map_or("—".to_string(), |v| format!("{v:.5}"));
    for (seed, b) in &results {
        writeln!(
            std::io::stdout().lock(),
            "| {seed} | {} | {} | {} |",
            show(b.dies),
            show(b.survives),
            b.runs.len()
        )?;
    }
    writeln!(std::io::stdout().lock(), "total wall {wall:.0} s")?;
    Ok(())
}

/// One line of a run's outcome.
fn describe(seed: u64, o: &KickOutcome) -> String {
    format!(
        "seed {seed} θ/θc {:.5}: {} at {:.3} s (last airborne {:.3} s), airborne {:.2} on average \
         after the kick, {:.2} and q = {:.3e} at the end; {:.0} s of wall",
        o.shields_ratio,
        if o.survived { "survived" } else { "died" },
        o.time,
        o.last_airborne,
        o.airborne_mean,
        o.airborne_end,
        o.flux_end,
        o.wall_s
    )
}

/// `--ratios`: every (θ/θc, seed) once, then the survival fraction per θ/θc.
fn scan(
    args: &Args,
    ratios: &[f64],
    scene: &SceneConfig,
    test: &KickTest,
    cache: &std::path::Path,
    t: std::time::Instant,
) -> Result<(), Box<dyn std::error::Error>> {
    // The beds first (one per seed, cached), then the runs, longest-lived
    // (highest θ/θc) first so that the parallel queue ends together.
    let beds = args
        .seeds
        .par_iter()
        .map(|&seed| settled_bed(scene, seed, cache).map(|(b, _)| (seed, b)))
        .collect::<Result<Vec<_>, _>>()?;
    let mut jobs: Vec<(f64, usize)> = ratios
        .iter()
        .flat_map(|&r| (0..beds.len()).map(move |k| (r, k)))
        .collect();
    jobs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let runs = jobs
        .par_iter()
        .map(|&(ratio, k)| {
            let (seed, bed) = &beds[k];
            let o = kick_run(scene, bed, *seed, ratio, test)?;
            if !args.json {
                let _ = writeln!(std::io::stdout().lock(), "{}", describe(*seed, &o));
            }
            Ok((*seed, o))
        })
        .collect::<Result<Vec<_>, saltation::threshold::ThresholdError>>()?;
    let wall = t.elapsed().as_secs_f64();
    if args.json {
        return print_runs_json(scene, ("test", serde_json::json!(test)), &runs, wall);
    }
    writeln!(
        std::io::stdout().lock(),
        "\n| θ/θc | survived | seeds that survived | mean airborne after the kick (survivors) |"
    )?;
    writeln!(std::io::stdout().lock(), "|---:|---:|---|---:|")?;
    for &r in ratios {
        let of: Vec<&(u64, KickOutcome)> = runs
            .iter()
            .filter(|(_, o)| o.shields_ratio.to_bits() == r.to_bits())
            .collect();
        let alive: Vec<&(u64, KickOutcome)> =
            of.iter().copied().filter(|(_, o)| o.survived).collect();
        let mean = if alive.is_empty() {
            "—".to_string()
        } else {
            format!(
                "{:.2}",
                alive.iter().map(|(_, o)| o.airborne_mean).sum::<f64>() / alive.len() as f64
            )
        };
        let seeds: Vec<String> = alive.iter().map(|(s, _)| s.to_string()).collect();
        writeln!(
            std::io::stdout().lock(),
            "| {r} | {} of {} | {} | {mean} |",
            alive.len(),
            of.len(),
            seeds.join(", ")
        )?;
    }
    writeln!(std::io::stdout().lock(), "total wall {wall:.0} s")?;
    Ok(())
}

/// `--ramp`: one ramp-down run per seed, then the cessation θ/θc of each and
/// the mean airborne count per θ/θc bin over the seeds.
fn ramps(
    args: &Args,
    ramp: &RampTest,
    scene: &SceneConfig,
    cache: &std::path::Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let t = std::time::Instant::now();
    ramp.schedule()?;
    if !args.json {
        writeln!(
            std::io::stdout().lock(),
            "ramp-down: box {:?} D, ⟨ε⟩ = {}, kick {} kg m⁻¹ s⁻¹ for {} s at θ/θc = {}, held {} s, \
             then {} θc per s down to {} (reached at {:.3} s), extinct after {} s without an \
             airborne grain; seeds {:?}",
            scene.box_d,
            scene.dissipation,
            ramp.kick.kick_rate,
            ramp.kick.kick_duration,
            ramp.start,
            ramp.hold,
            ramp.rate,
            ramp.end,
            ramp.ramp_end(),
            ramp.kick.quiet,
            args.seeds
        )?;
    }
    let runs = args
        .seeds
        .par_iter()
        .map(|&seed| -> Result<(u64, RampOutcome), String> {
            let (bed, _) = settled_bed(scene, seed, cache).map_err(|e| e.to_string())?;
            let o = ramp_run(scene, &bed, seed, ramp).map_err(|e| e.to_string())?;
            if !args.json {
                let _ = writeln!(
                    std::io::stdout().lock(),
                    "seed {seed}: {} ({:.2} airborne at the ramp's start); last airborne at {:.3} s; \
                     {:.0} s of wall",
                    match (o.cessation, o.died_before_ramp) {
                        (Some(c), _) => format!("ceased at θ/θc = {c:.4}"),
                        (None, true) => "died before the ramp".to_string(),
                        (None, false) => "survived the ramp".to_string(),
                    },
                    o.airborne_at_ramp_start,
                    o.last_airborne,
                    o.wall_s
                );
            }
            Ok((seed, o))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let wall = t.elapsed().as_secs_f64();
    if args.json {
        return print_runs_json(scene, ("ramp", serde_json::json!(ramp)), &runs, wall);
    }
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "\n| seed | cessation θ/θc | airborne at the ramp's start |"
    )?;
    writeln!(out, "|---:|---:|---:|")?;
    for (seed, o) in &runs {
        let c = match (o.cessation, o.died_before_ramp) {
            (Some(c), _) => format!("{c:.4}"),
            (None, true) => "died before the ramp".to_string(),
            (None, false) => format!("below {} (survived)", ramp.end),
        };
        writeln!(out, "| {seed} | {c} | {:.2} |", o.airborne_at_ramp_start)?;
    }
    writeln!(
        out,
        "\n| θ/θc bin | runs in the bin | mean airborne | mean q (kg m⁻¹ s⁻¹) |"
    )?;
    writeln!(out, "|---:|---:|---:|---:|")?;
    let mut centres: Vec<f64> = runs
        .iter()
        .flat_map(|(_, o)| o.profile.iter().map(|b| b.shields_ratio))
        .collect();
    centres.sort_by(|a, b| b.total_cmp(a));
    centres.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    for c in centres {
        let bins: Vec<_> = runs
            .iter()
            .filter_map(|(_, o)| {
                o.profile
                    .iter()
                    .find(|b| (b.shields_ratio - c).abs() < 1e-9)
            })
            .collect();
        let n = bins.len() as f64;
        writeln!(
            out,
            "| {c:.3} | {} | {:.2} | {:.3e} |",
            bins.len(),
            bins.iter().map(|b| b.airborne).sum::<f64>() / n,
            bins.iter().map(|b| b.flux).sum::<f64>() / n
        )?;
    }
    writeln!(out, "total wall {wall:.0} s")?;
    Ok(())
}

/// The `--json` object of `--ratios` and `--ramp`: the scene, the test
/// (`(key, value)`), one `{"seed", "outcome"}` per run, and the wall time.
fn print_runs_json<O: serde::Serialize>(
    scene: &SceneConfig,
    (key, test): (&str, serde_json::Value),
    runs: &[(u64, O)],
    wall: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    let rows: Vec<serde_json::Value> = runs
        .iter()
        .map(|(seed, o)| serde_json::json!({"seed": seed, "outcome": o}))
        .collect();
    let mut obj = serde_json::json!({"scene": scene, "runs": rows, "wall_s": wall});
    obj[key] = test;
    writeln!(std::io::stdout().lock(), "{obj}")?;
    Ok(())
}
