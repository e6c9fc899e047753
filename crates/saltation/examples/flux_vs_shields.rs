//! Saturated flux against θ/θc: runs the scene at each θ/θc from the settled
//! bed of each seed, discards the transient, and prints per run the mean flux
//! q with its standard error (block means), Q* = q / (ρs √((s−1) g D³)) and
//! θ; then, pooled over the seeds, the threshold law Q* = b (θ − θt) fitted
//! over the runs that kept transport, and per θ/θc the comparison with the
//! Aarhus tunnel fit of Creyssels et al. (2009), Q* ≈ 0.68 (θ − 0.0087),
//! with the law of Kok et al. (2012), q = C (ρa / g) ut (u*² − ut²) with
//! C ≈ 5, and the post-transient profiles' figures: the concentration's decay
//! height, the near-bed grain speed, and τa near h0 against the threshold
//! stress ρa ut² (saltation_physics.md §10, targets P5–P7, P9, P10;
//! docs/validation.md, `### Flux law and profiles`).
//!
//! ```text
//! cargo run --release --example flux_vs_shields
//! cargo run --release --example flux_vs_shields -- --small 10,5,3 --seeds 1,2,3 \
//!     --ratios 2,3,4.5,6.5,9,13 --feed 0.02,0.05 --transient 0.3 --duration 1.5 --block 0.15
//! ```
//!
//! The paper's footprint (50 × 7.5 D) holds only a handful of airborne
//! grains near the threshold and costs minutes per simulated second in
//! transport; `--small LX,LZ,LAYERS` (a 150 D tall box, the N8 validation's
//! scene family) or `--footprint LX,LZ` gives other boxes. `--json` prints
//! one JSON object with the runs, the pooled rows and the fit instead of the
//! tables; `--profiles FILE` writes every run's post-transient profiles.

use std::io::Write;
use std::path::PathBuf;

use clap::Parser;
use rayon::prelude::*;
#[path = "support/scene_args.rs"]
mod scene_args;
use saltation::Schedule;
use saltation::bed::settled_bed;
use saltation::observe::ProfileRow;
use saltation::saturation::saturated_flux;
use scene_args::SceneArgs;

#[derive(Debug, Parser)]
#[command(about = "Saturated flux against θ/θc, with the threshold-law fit")]
struct Args {
    /// θ/θc values, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1.5, 2.5, 4.0])]
    ratios: Vec<f64>,
    /// Simulated seconds averaged per run, after the transient (the default
    /// is a demonstration; saturated means need a second or more).
    #[arg(long, default_value_t = 0.2)]
    duration: f64,
    /// Seconds discarded at the start of each run.
    #[arg(long, default_value_t = 0.1)]
    transient: f64,
    /// Block length (s) of the block means that give the standard error; at
    /// least two blocks must fit in the duration.
    #[arg(long, default_value_t = 0.05)]
    block: f64,
    /// ⟨ε⟩ (kg m⁻¹ s⁻³); 0 switches the tracers off (the mean wind alone).
    #[arg(long, default_value_t = 0.02)]
    dissipation: f64,
    /// Seeds (beds and tracers), comma-separated; the fit pools them.
    #[arg(long, alias = "seed", value_delimiter = ',', default_values_t = [1])]
    seeds: Vec<u64>,
    /// Start transport with a kick `RATIO,SECONDS`: θ/θc held at RATIO for
    /// SECONDS, then stepped to the run's value (SECONDS < the transient).
    #[arg(long, value_delimiter = ',')]
    kick: Option<Vec<f64>>,
    /// Start transport by feeding `RATE,SECONDS`: grains launched at RATE
    /// (kg m⁻¹ s⁻¹, the scene's feeder) for SECONDS (< the transient). A bed
    /// whose surface grains sit so low that the wind at their centre is nil
    /// (small boxes with a flat top layer) is never entrained by the wind.
    #[arg(long, value_delimiter = ',')]
    feed: Option<Vec<f64>>,
    /// The scene (the paper's unless `--config`, `--small` or `--footprint`:
    /// the paper's box height and 12 layers on another footprint).
    #[command(flatten)]
    scene: SceneArgs,
    /// Folder of cached settled beds.
    #[arg(long)]
    bed_cache: Option<PathBuf>,
    /// Write the post-transient height profiles of every run to this CSV
    /// (one row per run and cell: seed, θ/θc, y, (y − h0)/D, concentration,
    /// grain vx, mass flux, u, τg, τa).
    #[arg(long)]
    profiles: Option<PathBuf>,
    /// Print one JSON object instead of the tables.
    #[arg(long)]
    json: bool,
}

/// A run keeps transport if on average more than this many grains are
/// airborne after the transient.
const KEPT_AIRBORNE: f64 = 0.5;

/// One run's figures.
struct Run {
    seed: u64,
    /// Index of the θ/θc in `--ratios`.
    which: usize,
    ratio: f64,
    theta: f64,
    u_star: f64,
    q: f64,
    q_se: f64,
    q_star: f64,
    airborne: f64,
    wall_s: f64,
    /// Mean h0 (m) after the transient.
    bed_height: f64,
    /// Decay height (in D) of the grain concentration above h0 + 2 D.
    decay_d: Option<f64>,
    /// Mass-weighted grain vx between h0 + 1 D and h0 + 3 D (m/s).
    near_bed_speed: Option<f64>,
    profile: Vec<ProfileRow>,
}

impl Run {
    fn kept(&self) -> bool {
        self.airborne > KEPT_AIRBORNE && self.q > 0.0
    }

    /// τa in the first cell at or above h0, and the height above h0 (in D)
    /// of the first cell where τa reaches `tau`.
    fn air_stress_near_bed(&self, d: f64, tau: f64) -> (f64, Option<f64>) {
        let above: Vec<&ProfileRow> = self
            .profile
            .iter()
            .filter(|r| r.y >= self.bed_height)
            .collect();
        let at_bed = above.first().map_or(0.0, |r| r.air_stress);
        let reach = above
            .iter()
            .find(|r| r.air_stress >= tau)
            .map(|r| (r.y - self.bed_height) / d);
        (at_bed, reach)
    }
}

/// Least-squares line y = b (x − x0) through the points, with R².
fn threshold_fit(pts: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxx: f64 = pts.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let syy: f64 = pts.iter().map(|(_, y)| (y - my).powi(2)).sum();
    if sxx <= 0.0 || syy <= 0.0 {
        return None;
    }
    let b = sxy / sxx;
    Some((b, mx - my / b, sxy * sxy / (sxx * syy)))
}

/// Decay height (in D) of the concentration from a least-squares fit of its
/// logarithm over h0 + 2 D … h0 + 40 D (cells with grains only), and the
/// mass-weighted grain vx over h0 + 1 D … h0 + 3 D.
fn profile_figures(rows: &[ProfileRow], h0: f64, d: f64, rho_s: f64) -> (Option<f64>, Option<f64>) {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.y >= h0 + 2.0 * d && r.y <= h0 + 40.0 * d && r.concentration > 0.0)
        .map(|r| (r.y, r.concentration.ln()))
        .collect();
    let decay = threshold_fit(&pts)
        .map(|(slope, _, _)| slope)
        .filter(|slope| *slope < 0.0)
        .map(|slope| -1.0 / slope / d);
    let (flux, conc) = rows
        .iter()
        .filter(|r| r.y >= h0 + d && r.y <= h0 + 3.0 * d)
        .fold((0.0, 0.0), |(f, c), r| {
            (f + r.mass_flux, c + r.concentration)
        });
    (decay, (conc > 0.0).then(|| flux / (rho_s * conc)))
}

/// `RATIO,SECONDS`-style pair with both positive and SECONDS below `before`.
fn timed_pair(v: Option<&[f64]>, flag: &str, before: f64) -> Result<Option<(f64, f64)>, String> {
    match v {
        None => Ok(None),
        Some(&[a, t]) if a.is_finite() && a > 0.0 && t > 0.0 && t < before => Ok(Some((a, t))),
        Some(v) => Err(format!(
            "{flag} takes VALUE,SECONDS with VALUE > 0 and 0 < SECONDS < --transient, got {v:?}"
        )),
    }
}

fn mean(xs: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let mut scene = args.scene.scene()?;
    if args.ratios.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(format!("--ratios must be positive, got {:?}", args.ratios).into());
    }
    if args.seeds.is_empty() {
        return Err("--seeds needs at least one seed".into());
    }
    scene.dissipation = args.dissipation;
    let kick = timed_pair(args.kick.as_deref(), "--kick", args.transient)?;
    let feed = timed_pair(args.feed.as_deref(), "--feed", args.transient)?;
    if let Some((q, t)) = feed {
        scene.feed_rate = Schedule::constant(q).step(t, 0.0)?;
    }
    scene.validate()?;
    let cache = args
        .bed_cache
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("saltation-beds"));
    let mut jobs = Vec::new();
    for &seed in &args.seeds {
        let (bed, _) = settled_bed(&scene, seed, &cache)?;
        let bed = std::sync::Arc::new(bed);
        for (which, &r) in args.ratios.iter().enumerate() {
            let schedule = match kick {
                None => Schedule::constant(r),
                Some((k, t)) => Schedule::constant(k).step(t, r)?,
            };
            jobs.push((seed, which, r, schedule, bed.clone()));
        }
    }
    let d = scene.diameter;
    let runs: Vec<Run> = jobs
        .into_par_iter()
        .map(|(seed, which, ratio, schedule, bed)| {
            let mut sc = scene.clone();
            sc.shields_ratio = schedule;
            let run = saturated_flux(&sc, &bed, seed, args.transient, args.duration, args.block)?;
            let profile = run.profiles.rows();
            let (decay_d, near_bed_speed) =
                profile_figures(&profile, run.bed_height, d, scene.grain_density);
            Ok(Run {
                seed,
                which,
                ratio,
                theta: ratio * scene.shields_threshold,
                u_star: scene.shear_velocity(ratio),
                q: run.flux.mean,
                q_se: run.flux.standard_error,
                q_star: run.flux.mean / scene.flux_scale(),
                airborne: run.airborne,
                wall_s: run.wall_s,
                bed_height: run.bed_height,
                decay_d,
                near_bed_speed,
                profile,
            })
        })
        .collect::<Result<_, saltation::saturation::SaturationError>>()?;

    // The threshold law over the runs that kept transport, all seeds pooled.
    let pts: Vec<(f64, f64)> = runs
        .iter()
        .filter(|r| r.kept())
        .map(|r| (r.theta, r.q_star))
        .collect();
    let fit = threshold_fit(&pts);
    let s = scene.grain_density / scene.air_density;
    let u_t = fit.map(|(_, th, _)| (th.max(0.0) * (s - 1.0) * scene.gravity * d).sqrt());
    // Owen's hypothesis: τa at the bed near the threshold stress ρa ut².
    let tau_t = u_t.map(|ut| scene.air_density * ut * ut);
    let creyssels = |theta: f64| 0.68 * (theta - 0.0087);
    // Kok et al. (2012): q = C (ρa/g) ut (u*² − ut²), ut the fitted threshold.
    let kok_c = |q: f64, u_star: f64| {
        u_t.filter(|ut| u_star > *ut)
            .map(|ut| q / (scene.air_density / scene.gravity * ut * (u_star.powi(2) - ut * ut)))
    };

    // Per θ/θc over the seeds, the runs that kept transport.
    struct Pooled {
        ratio: f64,
        kept: usize,
        runs: usize,
        q: Option<f64>,
        q_star: Option<f64>,
        airborne: Option<f64>,
        decay_d: Option<f64>,
        near_bed_speed: Option<f64>,
        tau_bed: Option<(f64, f64)>,
        reach_d: Option<(f64, f64)>,
    }
    let range = |v: Vec<f64>| {
        (!v.is_empty()).then(|| {
            v.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(*x), hi.max(*x))
                })
        })
    };
    let pooled: Vec<Pooled> = args
        .ratios
        .iter()
        .enumerate()
        .map(|(which, &ratio)| {
            let all: Vec<&Run> = runs.iter().filter(|r| r.which == which).collect();
            let kept: Vec<&Run> = all.iter().copied().filter(|r| r.kept()).collect();
            let near: Vec<(f64, Option<f64>)> = match tau_t {
                Some(t) => kept.iter().map(|r| r.air_stress_near_bed(d, t)).collect(),
                None => Vec::new(),
            };
            Pooled {
                ratio,
                kept: kept.len(),
                runs: all.len(),
                q: mean(kept.iter().map(|r| r.q)),
                q_star: mean(kept.iter().map(|r| r.q_star)),
                airborne: mean(kept.iter().map(|r| r.airborne)),
                decay_d: mean(kept.iter().filter_map(|r| r.decay_d)),
                near_bed_speed: mean(kept.iter().filter_map(|r| r.near_bed_speed)),
                tau_bed: tau_t.and_then(|t| range(near.iter().map(|(a, _)| a / t).collect())),
                reach_d: range(near.iter().filter_map(|(_, y)| *y).collect()),
            }
        })
        .collect();

    if let Some(path) = &args.profiles {
        let mut w = csv::Writer::from_path(path)?;
        w.write_record([
            "seed",
            "shields_ratio",
            "y",
            "y_above_h0_d",
            "concentration",
            "grain_vx",
            "mass_flux",
            "wind_speed",
            "grain_stress",
            "air_stress",
        ])?;
        for r in &runs {
            for p in &r.profile {
                let v = [
                    r.ratio,
                    p.y,
                    (p.y - r.bed_height) / d,
                    p.concentration,
                    p.velocity,
                    p.mass_flux,
                    p.wind_speed,
                    p.grain_stress,
                    p.air_stress,
                ];
                w.write_record(
                    std::iter::once(r.seed.to_string()).chain(v.map(|v| v.to_string())),
                )?;
            }
        }
        w.flush()?;
    }

    let mut out = std::io::stdout().lock();
    let pair = |p: Option<(f64, f64)>| p.map(|(a, b)| [a, b]);
    if args.json {
        let runs_json: Vec<_> = runs
            .iter()
            .map(|r| {
                serde_json::json!({
                    "seed": r.seed, "shields_ratio": r.ratio, "theta": r.theta, "u_star": r.u_star,
                    "mean_flux": r.q, "mean_flux_se": r.q_se, "q_star": r.q_star,
                    "airborne_mean": r.airborne, "kept_transport": r.kept(), "bed_height": r.bed_height,
                    "concentration_decay_d": r.decay_d, "near_bed_grain_speed": r.near_bed_speed,
                    "wall_s": r.wall_s,
                })
            })
            .collect();
        let pooled_json: Vec<_> = pooled
            .iter()
            .map(|p| {
                serde_json::json!({
                    "shields_ratio": p.ratio, "kept": p.kept, "runs": p.runs,
                    "mean_flux": p.q, "q_star": p.q_star,
                    "q_star_over_creyssels": p.q_star.map(|q| q / creyssels(p.ratio * scene.shields_threshold)),
                    "kok_c": p.q.and_then(|q| kok_c(q, scene.shear_velocity(p.ratio))),
                    "airborne_mean": p.airborne, "concentration_decay_d": p.decay_d,
                    "near_bed_grain_speed": p.near_bed_speed,
                    "air_stress_at_bed_over_threshold": pair(p.tau_bed),
                    "threshold_stress_height_d": pair(p.reach_d),
                })
            })
            .collect();
        let j = serde_json::json!({
            "box_d": scene.box_d, "bed_layers": scene.bed_layers,
            "dissipation": args.dissipation, "seeds": args.seeds,
            "transient": args.transient, "duration": args.duration, "block": args.block,
            "kick": pair(kick), "feed": pair(feed),
            "runs": runs_json, "pooled": pooled_json,
            "fit": fit.map(|(b, th, r2)| serde_json::json!({
                "slope_b": b, "theta_t": th, "theta_t_over_theta_c": th / scene.shields_threshold,
                "u_t": u_t, "threshold_stress": tau_t, "r_squared": r2, "points": pts.len(),
            })),
        });
        writeln!(out, "{j}")?;
        return Ok(());
    }
    let opt = |v: Option<f64>, p: usize| v.map_or_else(|| "—".to_string(), |v| format!("{v:.p$}"));
    let span = |v: Option<(f64, f64)>, p: usize| {
        v.map_or_else(|| "—".to_string(), |(a, b)| format!("{a:.p$}–{b:.p$}"))
    };
    writeln!(
        out,
        "box {:?} D, {} layers, ⟨ε⟩ = {}, seeds {:?}, {} s averaged per run after {} s (blocks of {} s){}{}",
        scene.box_d,
        scene.bed_layers,
        args.dissipation,
        args.seeds,
        args.duration,
        args.transient,
        args.block,
        kick.map_or(String::new(), |(r, t)| format!(
            ", kick θ/θc = {r} for {t} s"
        )),
        feed.map_or(String::new(), |(q, t)| format!(
            ", fed {q} kg/(m s) for {t} s"
        ))
    )?;
    writeln!(
        out,
        "{:>5} {:>6} {:>7} {:>7} {:>11} {:>9} {:>9} {:>9} {:>8} {:>8} {:>7}",
        "seed",
        "θ/θc",
        "θ",
        "u* m/s",
        "q kg/(m s)",
        "± se",
        "Q*",
        "airborne",
        "decay D",
        "v0 m/s",
        "wall s"
    )?;
    for r in &runs {
        writeln!(
            out,
            "{:>5} {:>6} {:>7.4} {:>7.4} {:>11.3e} {:>9.1e} {:>9.3e} {:>9.2} {:>8} {:>8} {:>7.1}",
            r.seed,
            r.ratio,
            r.theta,
            r.u_star,
            r.q,
            r.q_se,
            r.q_star,
            r.airborne,
            opt(r.decay_d, 1),
            opt(r.near_bed_speed, 3),
            r.wall_s
        )?;
    }
    writeln!(
        out,
        "\npooled over the seeds, runs that kept transport (> {KEPT_AIRBORNE} airborne on average):"
    )?;
    writeln!(
        out,
        "{:>6} {:>5} {:>11} {:>9} {:>8} {:>6} {:>9} {:>8} {:>8} {:>11} {:>11}",
        "θ/θc",
        "kept",
        "q kg/(m s)",
        "Q*",
        "/Creys.",
        "Kok C",
        "airborne",
        "decay D",
        "v0 m/s",
        "τa(h0)/τt",
        "τa=τt at D"
    )?;
    for p in &pooled {
        writeln!(
            out,
            "{:>6} {:>5} {:>11} {:>9} {:>8} {:>6} {:>9} {:>8} {:>8} {:>11} {:>11}",
            p.ratio,
            format!("{}/{}", p.kept, p.runs),
            p.q.map_or_else(|| "—".to_string(), |q| format!("{q:.3e}")),
            p.q_star
                .map_or_else(|| "—".to_string(), |q| format!("{q:.3e}")),
            opt(
                p.q_star
                    .map(|q| q / creyssels(p.ratio * scene.shields_threshold)),
                2
            ),
            opt(p.q.and_then(|q| kok_c(q, scene.shear_velocity(p.ratio))), 1),
            opt(p.airborne, 1),
            opt(p.decay_d, 1),
            opt(p.near_bed_speed, 3),
            span(p.tau_bed, 2),
            span(p.reach_d, 1)
        )?;
    }
    match fit.zip(u_t) {
        Some(((b, th, r2), ut)) => writeln!(
            out,
            "fit over {} runs: Q* = {b:.3} (θ − {th:.4}), θt/θc = {:.2}, ut = {ut:.3} m/s, R² = {r2:.3} \
             (Creyssels et al. 2009: Q* ≈ 0.68 (θ − 0.0087); Kok et al. 2012: C ≈ 5)",
            pts.len(),
            th / scene.shields_threshold,
        )?,
        None => writeln!(out, "fewer than two runs with transport: no fit")?,
    }
    Ok(())
}
