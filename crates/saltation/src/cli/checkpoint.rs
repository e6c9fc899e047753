//! `saltation checkpoint`: what a run's checkpoint holds, and whether this
//! build continues it with the bits of the build that wrote it.
//!
//! Reads `checkpoint.bin` (or a run folder holding one), written by
//! `saltation simulate --checkpoint-every`, and reports where the run
//! stands: its simulated time and steps, seed, θ/θc, feed rate and ⟨ε⟩ at
//! that time, the grains awake and airborne, the records so far (series
//! samples, camera frames, hops, impacts, and the bursts that the camera's
//! frames give with the scene's rule, the last partial frame left out),
//! and the run's legs (one per process that stepped it, with their wall
//! time). Unless `--no-check`, it also runs the checkpoint's continuation
//! probe (`saltation::Simulation::load_state_checked`: a copy stepped as
//! far as the writer stepped its own), so that a user knows before a
//! resume whether this build continues the run bit for bit. With `--json`
//! one object: `checkpoint`, `size_bytes`, `format`, `time`, `steps`,
//! `seed`, `grains`, `awake`, `airborne`, `flux`, `shields_ratio`,
//! `feed_rate`, `dissipation`, `lagrangian_time`, `series_samples`,
//! `camera_frames`, `hops`, `impacts`, `bursts`, `legs`, `wall_s_total`,
//! `continuation` (`same_bits`, `probe_steps`; `null` with `--no-check`).

use std::io::Write;
use std::path::PathBuf;

use serde_json::json;

use super::CliError;
use crate::run::{CHECKPOINT_FILE, camera_bursts, legs_of, wall_per_simulated_second};
use crate::{Simulation, output};

/// Arguments of `saltation checkpoint`.
#[derive(Debug, clap::Args)]
pub struct CheckpointArgs {
    /// A checkpoint, or the run folder that holds `checkpoint.bin`.
    #[arg(value_name = "FILE|DIR")]
    pub checkpoint: PathBuf,
    /// Do not run the continuation probe (it steps a copy of the state as
    /// far as the writer did: 1 000 steps in the paper scene).
    #[arg(long)]
    pub no_check: bool,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub json: bool,
}

/// Runs `saltation checkpoint`.
pub fn run(args: &CheckpointArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let file = if args.checkpoint.is_dir() {
        args.checkpoint.join(CHECKPOINT_FILE)
    } else {
        args.checkpoint.clone()
    };
    let path = file.display().to_string();
    let bytes = std::fs::read(&file).map_err(|source| CliError::Io {
        path: path.clone(),
        source,
    })?;
    let unreadable = |e: crate::SimError| CliError::Input(format!("{path}: {e}"));
    let (sim, check) = if args.no_check {
        (
            Simulation::load_state(bytes.as_slice()).map_err(unreadable)?,
            None,
        )
    } else {
        let (sim, check) = Simulation::load_state_checked(bytes.as_slice()).map_err(unreadable)?;
        (sim, Some(check))
    };
    // A file that loaded has the magic and a version it reads.
    let format = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    let legs = legs_of(&sim);
    let wall_s_total: f64 = legs.iter().map(|l| l.wall_s).sum();
    let scene = sim.scene();
    let obs = sim.observers();
    let bursts = camera_bursts(&sim).map_err(|e| CliError::Library(Box::new(e)))?;
    let airborne = obs.series.airborne.last().copied().unwrap_or(0);
    let t = sim.time();
    let (ratio, feed) = (scene.shields_ratio.value(t), scene.feed_rate.value(t));
    if args.json {
        let v = json!({
            "checkpoint": path,
            "size_bytes": bytes.len(),
            "format": format,
            "time": t,
            "steps": sim.steps(),
            "seed": sim.seed(),
            "grains": sim.grain_count(),
            "awake": sim.awake_count(),
            "airborne": airborne,
            "flux": sim.flux(),
            "shields_ratio": ratio,
            "feed_rate": feed,
            "dissipation": scene.dissipation,
            "lagrangian_time": scene.lagrangian_time,
            "series_samples": obs.series.time.len(),
            "camera_frames": obs.camera.counts.len(),
            "hops": obs.hops.hops.len(),
            "impacts": obs.splash.impacts.len(),
            "bursts": bursts.count,
            "legs": legs,
            "wall_s_total": wall_s_total,
            "continuation": check.map(output::continuation_json),
        });
        writeln!(out, "{v}").map_err(|e| io_err(e, "-"))?;
        return Ok(());
    }
    let w = |out: &mut dyn Write, line: String| writeln!(out, "{line}").map_err(|e| io_err(e, "-"));
    w(
        out,
        format!(
            "checkpoint       {path} ({:.2} MB, format {format})",
            bytes.len() as f64 / 1e6
        ),
    )?;
    w(
        out,
        format!(
            "simulated        t = {t:.3} s, {} steps, seed {}",
            sim.steps(),
            sim.seed()
        ),
    )?;
    w(
        out,
        format!(
            "scene            {} grains, θ/θc = {ratio} and feed {feed} kg m⁻¹ s⁻¹ now, ⟨ε⟩ = {} kg m⁻¹ s⁻³, T_L0 = {} s",
            sim.grain_count(),
            scene.dissipation,
            scene.lagrangian_time
        ),
    )?;
    w(
        out,
        format!(
            "now              {} awake, {airborne} airborne, flux {:.4e} kg m⁻¹ s⁻¹",
            sim.awake_count(),
            sim.flux()
        ),
    )?;
    w(
        out,
        format!(
            "records          {} series samples, {} camera frames, {} hops, {} impacts; bursts so far: {}",
            obs.series.time.len(),
            obs.camera.counts.len(),
            obs.hops.hops.len(),
            obs.splash.impacts.len(),
            bursts.count
        ),
    )?;
    if legs.is_empty() {
        w(
            out,
            "legs             not recorded (a checkpoint of format 1 or of a library run)".into(),
        )?;
    } else {
        w(
            out,
            format!(
                "legs             {}, {wall_s_total:.1} s of wall ({:.2} s per simulated second)",
                legs.len(),
                wall_per_simulated_second(&legs).unwrap_or(0.0)
            ),
        )?;
        for l in &legs {
            w(
                out,
                format!(
                    "  {:>10.3} s → {:>10.3} s  {:>9.1} s of wall, {} thread{}, version {}{}{}",
                    l.from,
                    l.to,
                    l.wall_s,
                    l.threads,
                    if l.threads == 1 { "" } else { "s" },
                    l.version,
                    match (l.resumed, l.same_bits) {
                        (false, _) => ", from the bed",
                        (true, Some(true)) => ", resumed with the writer's bits",
                        (true, Some(false)) => ", resumed with other bits",
                        (true, None) => ", resumed (not checked)",
                    },
                    if l.branch { ", a branch" } else { "" }
                ),
            )?;
        }
    }
    let verdict = check.map_or(
        "not checked (--no-check)".to_owned(),
        output::continuation_text,
    );
    w(out, format!("continues with   {verdict}"))?;
    // The state's records as files, without stepping: a resume to its own time.
    w(
        out,
        format!(
            "records so far   saltation simulate --resume {path} --duration {t} --out DIR \
             (steps nothing, writes them)"
        ),
    )
}

fn io_err(source: std::io::Error, path: &str) -> CliError {
    CliError::Io {
        path: path.to_owned(),
        source,
    }
}
