//! Saturated flux against θ/θc: runs the scene at each θ/θc from one settled
//! bed, discards the transient, and prints the mean flux q with its standard
//! error (block means), Q* = q / (ρs √((s−1) g D³)) and θ; then fits the
//! threshold law Q* = b (θ − θt) over the runs with transport and compares
//! every run with the Aarhus tunnel fit of Creyssels et al. (2009),
//! Q* ≈ 0.68 (θ − 0.0087), and with the law of Kok et al. (2012),
//! q = C (ρa / g) ut (u*² − ut²) with C ≈ 5 (saltation_physics.md §10,
//! targets P5–P7).
//!
//! ```text
//! cargo run --release --example flux_vs_shields
//! cargo run --release --example flux_vs_shields -- --small 10,5,3 --dissipation 0 \
//!     --ratios 2,3,4.5,6.5,9,13 --transient 0.3 --duration 1.5 --block 0.15
//! ```
//!
//! The paper's footprint (50 × 7.5 D) holds only a handful of airborne
//! grains near the threshold and costs minutes per simulated second in
//! transport; `--small LX,LZ,LAYERS` (a 150 D tall box, the N8 validation's
//! scene family) or `--footprint LX,LZ` gives other boxes. `--json` prints
//! one JSON object with the rows and the fits instead of the table.

use std::io::Write;
use std::path::PathBuf;

use clap::Parser;
use rayon::prelude::*;
use saltation::bed::settled_bed;
use saltation::observe::ProfileRow;
use saltation::saturation::saturated_flux;
use saltation::{SceneConfig, Schedule};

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
    /// Start transport with a kick `RATIO,SECONDS`: θ/θc held at RATIO for
    /// SECONDS, then stepped to the run's value (the transient must be longer).
    /// A bed at rest under the mean wind alone needs θ/θc ≫ 1 to entrain; the
    /// saturated flux below that (down to the impact threshold) is only
    /// reached from transport.
    #[arg(long, value_delimiter = ',')]
    kick: Option<Vec<f64>>,
    /// ⟨ε⟩ (kg m⁻¹ s⁻³); 0 switches the tracers off (the mean wind alone).
    #[arg(long, default_value_t = 0.02)]
    dissipation: f64,
    /// Seed of the bed and of the tracers.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Footprint `LX,LZ` in D (the paper's box height and 12 layers).
    #[arg(long, value_delimiter = ',', conflicts_with = "small")]
    footprint: Option<Vec<f64>>,
    /// A small box `LX,LZ,LAYERS` (footprint in D, bed layers), 150 D tall.
    #[arg(long, value_delimiter = ',')]
    small: Option<Vec<f64>>,
    /// Folder of cached settled beds.
    #[arg(long)]
    bed_cache: Option<PathBuf>,
    /// Write the post-transient height profiles of every run to this CSV
    /// (one row per run and cell: θ/θc, y, (y − h0)/D, concentration, grain
    /// vx, mass flux, u, τg, τa).
    #[arg(long)]
    profiles: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

/// One run's figures.
struct Row {
    ratio: f64,
    theta: f64,
    u_star: f64,
    q: f64,
    q_se: f64,
    q_star: f64,
    airborne: f64,
    wall_s: f64,
    /// Decay height (in D) of the grain concentration above h0 + 2 D.
    decay_d: Option<f64>,
    /// Mass-weighted grain vx between h0 + 1 D and h0 + 3 D (m/s).
    near_bed_speed: Option<f64>,
    /// τa at h0 (Pa).
    air_stress_at_bed: f64,
    /// Mean h0 (m) after the transient.
    bed_height: f64,
    /// The post-transient profiles.
    profile_rows: Vec<ProfileRow>,
}

/// Decay height (in D) of the concentration from a least-squares fit of its
/// logarithm over h0 + 2 D … h0 + 40 D (cells with grains only), the
/// near-bed grain speed, and τa at the bed (saltation_physics.md §10, P9–P10).
fn profile_figures(
    rows: &[ProfileRow],
    h0: f64,
    d: f64,
    rho_s: f64,
) -> (Option<f64>, Option<f64>, f64) {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.y >= h0 + 2.0 * d && r.y <= h0 + 40.0 * d && r.concentration > 0.0)
        .map(|r| (r.y, r.concentration.ln()))
        .collect();
    let decay = (pts.len() >= 3)
        .then(|| {
            let n = pts.len() as f64;
            let (mx, my) = pts
                .iter()
                .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
            let sxx: f64 = pts.iter().map(|(x, _)| (x - mx).powi(2)).sum();
            let sxy: f64 = pts.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
            sxy / sxx
        })
        .filter(|slope| *slope < 0.0)
        .map(|slope| -1.0 / slope / d);
    let near: Vec<&ProfileRow> = rows
        .iter()
        .filter(|r| r.y >= h0 + d && r.y <= h0 + 3.0 * d)
        .collect();
    let (flux, conc) = near.iter().fold((0.0, 0.0), |(f, c), r| {
        (f + r.mass_flux, c + r.concentration)
    });
    let speed = (conc > 0.0).then(|| flux / (rho_s * conc));
    let tau_bed = rows
        .iter()
        .min_by(|a, b| (a.y - h0).abs().total_cmp(&(b.y - h0).abs()))
        .map_or(0.0, |r| r.air_stress);
    (decay, speed, tau_bed)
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
    let x0 = mx - my / b;
    Some((b, x0, sxy * sxy / (sxx * syy)))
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
    if let Some(f) = &args.small {
        let [lx, lz, layers] = f[..] else {
            return Err("--small takes LX,LZ,LAYERS".into());
        };
        scene = SceneConfig::small(lx, lz, layers);
    }
    if args.ratios.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(format!("--ratios must be positive, got {:?}", args.ratios).into());
    }
    scene.dissipation = args.dissipation;
    scene.validate()?;
    let kick = match args.kick.as_deref() {
        None => None,
        Some(&[r, t]) if r.is_finite() && r > 0.0 && t > 0.0 && t < args.transient => Some((r, t)),
        Some(k) => {
            return Err(format!(
                "--kick takes RATIO,SECONDS with 0 < SECONDS < --transient, got {k:?}"
            )
            .into());
        }
    };
    let cache = args
        .bed_cache
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("saltation-beds"));
    let (bed, _) = settled_bed(&scene, args.seed, &cache)?;
    let s = scene.grain_density / scene.air_density;
    let schedules = args
        .ratios
        .iter()
        .map(|&r| match kick {
            None => Ok((r, Schedule::constant(r))),
            Some((k, t)) => Schedule::constant(k).step(t, r).map(|s| (r, s)),
        })
        .collect::<Result<Vec<_>, _>>()?;
    let runs: Vec<_> = schedules
        .into_par_iter()
        .map(|(r, schedule)| {
            let mut sc = scene.clone();
            sc.shields_ratio = schedule;
            saturated_flux(
                &sc,
                &bed,
                args.seed,
                args.transient,
                args.duration,
                args.block,
            )
            .map(|run| {
                let profile_rows = run.profiles.rows();
                let (decay_d, near_bed_speed, air_stress_at_bed) = profile_figures(
                    &profile_rows,
                    run.bed_height,
                    scene.diameter,
                    scene.grain_density,
                );
                Row {
                    ratio: r,
                    theta: r * scene.shields_threshold,
                    u_star: scene.shear_velocity(r),
                    q: run.flux.mean,
                    q_se: run.flux.standard_error,
                    q_star: run.flux.mean / scene.flux_scale(),
                    airborne: run.airborne,
                    wall_s: run.wall_s,
                    decay_d,
                    near_bed_speed,
                    air_stress_at_bed,
                    bed_height: run.bed_height,
                    profile_rows,
                }
            })
        })
        .collect::<Result<_, _>>()?;
    let rows: Vec<Row> = runs;
    // The threshold law over the runs that carried transport.
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.airborne > 0.5 && r.q > 0.0)
        .map(|r| (r.theta, r.q_star))
        .collect();
    let fit = threshold_fit(&pts);
    // Kok et al. (2012): q = C (ρa/g) ut (u*² − ut²), ut the fitted threshold.
    let u_t =
        fit.map(|(_, th, _)| (th.max(0.0) * (s - 1.0) * scene.gravity * scene.diameter).sqrt());
    // Owen's hypothesis: τa at the bed near the threshold stress ρa ut².
    let tau_t = u_t.map(|ut| scene.air_density * ut * ut);
    let creyssels = |theta: f64| 0.68 * (theta - 0.0087);
    let kok_c = |r: &Row| {
        u_t.filter(|ut| r.u_star > *ut)
            .map(|ut| r.q / (scene.air_density / scene.gravity * ut * (r.u_star.powi(2) - ut * ut)))
    };
    if let Some(path) = &args.profiles {
        let mut w = csv::Writer::from_path(path)?;
        w.write_record([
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
        for r in &rows {
            for p in &r.profile_rows {
                w.write_record(
                    [
                        r.ratio,
                        p.y,
                        (p.y - r.bed_height) / scene.diameter,
                        p.concentration,
                        p.velocity,
                        p.mass_flux,
                        p.wind_speed,
                        p.grain_stress,
                        p.air_stress,
                    ]
                    .map(|v| v.to_string()),
                )?;
            }
        }
        w.flush()?;
    }
    let mut out = std::io::stdout().lock();
    if args.json {
        let rows_json: Vec<_> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "shields_ratio": r.ratio, "theta": r.theta, "u_star": r.u_star,
                    "mean_flux": r.q, "mean_flux_se": r.q_se, "q_star": r.q_star,
                    "q_star_over_creyssels": r.q_star / creyssels(r.theta),
                    "kok_c": kok_c(r), "airborne_mean": r.airborne, "wall_s": r.wall_s,
                    "concentration_decay_d": r.decay_d, "near_bed_grain_speed": r.near_bed_speed,
                    "air_stress_at_bed": r.air_stress_at_bed,
                    "air_stress_at_bed_over_threshold": tau_t.map(|t| r.air_stress_at_bed / t),
                })
            })
            .collect();
        let j = serde_json::json!({
            "box_d": scene.box_d, "bed_layers": scene.bed_layers,
            "dissipation": args.dissipation, "seed": args.seed,
            "transient": args.transient, "duration": args.duration, "block": args.block,
            "kick": kick.map(|(r, t)| [r, t]),
            "rows": rows_json,
            "fit": fit.map(|(b, th, r2)| serde_json::json!({
                "slope_b": b, "theta_t": th, "theta_t_over_theta_c": th / scene.shields_threshold,
                "u_t": u_t, "r_squared": r2, "points": pts.len(),
            })),
        });
        writeln!(out, "{j}")?;
        return Ok(());
    }
    writeln!(
        out,
        "box {:?} D, {} layers, ⟨ε⟩ = {}, seed {}, {} s averaged per run after {} s (blocks of {} s){}",
        scene.box_d,
        scene.bed_layers,
        args.dissipation,
        args.seed,
        args.duration,
        args.transient,
        args.block,
        kick.map_or(String::new(), |(r, t)| format!(
            ", kick θ/θc = {r} for {t} s"
        ))
    )?;
    writeln!(
        out,
        "{:>6} {:>7} {:>7} {:>11} {:>9} {:>9} {:>8} {:>6} {:>9} {:>8} {:>8} {:>8} {:>7}",
        "θ/θc",
        "θ",
        "u* m/s",
        "q kg/(m s)",
        "± se",
        "Q*",
        "/Creys.",
        "Kok C",
        "airborne",
        "decay D",
        "v0 m/s",
        "τa0/τt",
        "wall s"
    )?;
    let opt = |v: Option<f64>, p: usize| v.map_or_else(|| "—".to_string(), |v| format!("{v:.p$}"));
    for r in &rows {
        writeln!(
            out,
            "{:>6} {:>7.4} {:>7.4} {:>11.3e} {:>9.1e} {:>9.3e} {:>8.2} {:>6} {:>9.2} {:>8} {:>8} {:>8} {:>7.1}",
            r.ratio,
            r.theta,
            r.u_star,
            r.q,
            r.q_se,
            r.q_star,
            r.q_star / creyssels(r.theta),
            opt(kok_c(r), 2),
            r.airborne,
            opt(r.decay_d, 1),
            opt(r.near_bed_speed, 2),
            opt(tau_t.map(|t| r.air_stress_at_bed / t), 2),
            r.wall_s
        )?;
    }
    match fit.zip(u_t) {
        Some(((b, th, r2), ut)) => writeln!(
            out,
            "fit over {} runs: Q* = {b:.3} (θ − {th:.4}), θt/θc = {:.2}, ut = {:.3} m/s, R² = {r2:.3} \
             (Creyssels et al. 2009: Q* ≈ 0.68 (θ − 0.0087); Kok et al. 2012: C ≈ 5)",
            pts.len(),
            th / scene.shields_threshold,
            ut
        )?,
        None => writeln!(out, "fewer than two runs with transport: no fit")?,
    }
    Ok(())
}
