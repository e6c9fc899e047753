//! `saltation simulate`: runs the paper's scene and reports the transport and
//! burst statistics.
//!
//! With `--json` it prints one JSON object with the keys `duration`,
//! `mean_flux`, `airborne_mean`, `bursts`, `mean_waiting_time`, `wall_s`,
//! `particle_steps` and `threads` (a fixed contract; more keys follow, e.g.
//! `impacts`, `ejecta_per_impact`, `rebound_ratio` (mean rebound speed over
//! mean impact speed) and `rebound_ratio_median` from the splash statistics
//! and `lineage_bed_height_difference_d`).
//! With `--out DIR` it writes the time series, profiles, hops, camera
//! activity, bursts, metadata, plots and snapshots there.
//! With `--checkpoint-every S` it also writes `DIR/checkpoint.bin` every S
//! simulated seconds and at the end (a stop included); `--resume DIR`
//! continues that run to the total `--duration`, with the scene and seed of
//! the checkpoint, and writes the files a straight run would have written;
//! with `--shields-ratio`, `--shields-schedule` or `--feed` it branches the
//! run with those schedules from the checkpoint on, with `--dissipation` or
//! `--lagrangian-time` to other turbulence (every tracer redrawn). A resumed
//! run's JSON adds `continuation` (the checkpoint's probe: `same_bits`,
//! `probe_steps`); every run's adds `legs` and `wall_s_total`.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use super::CliError;
use crate::run::{
    CHECKPOINT_FILE, ResumeChanges, RunOptions, RunSummary, resume_run_with, run_scene,
};
use crate::scene::{SceneConfig, TurbulenceMode};
use crate::schedule::Schedule;
use crate::sim::Continuation;

/// Arguments of `saltation simulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct SimulateArgs {
    /// θ/θc, the Shields number over the threshold 0.0072 [default: the
    /// scene's, 1.02 for the paper scene].
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    pub shields_ratio: Option<f64>,
    /// θ/θc as a schedule `t:v,t:v,...` (steps and ramps; overrides
    /// --shields-ratio), e.g. `0:1.02,5:1.02,5:0.94,10:0.94,10:1.0`.
    #[arg(long, value_name = "KNOTS")]
    pub shields_schedule: Option<Schedule>,
    /// Mean dissipation ⟨ε⟩ per unit volume, in the paper's unit kg m⁻¹ s⁻³
    /// [default: the scene's, 0.02 for the paper scene].
    #[arg(long, value_name = "EPS", allow_negative_numbers = true)]
    pub dissipation: Option<f64>,
    /// Simulated duration (s).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub duration: f64,
    /// Seed of the random streams (bed packing and tracers).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Feed rate in kg m⁻¹ s⁻¹ (surface grains launched above the bed); 0 =
    /// none [default: the scene's, 0 for the paper scene].
    #[arg(long, value_name = "RATE", allow_negative_numbers = true)]
    pub feed: Option<f64>,
    /// Reference Lagrangian time T_L0 (s) of the tracers: the calibration knob.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub lagrangian_time: Option<f64>,
    /// How the tracer velocity acts: relative-velocity (default), direct-force, off.
    #[arg(long, value_name = "MODE")]
    pub turbulence: Option<String>,
    /// A scene as JSON, a file or an object written inline (fields of
    /// `SceneConfig`; missing fields keep the paper's defaults). Flags given
    /// on the command line override it.
    #[arg(long, value_name = "FILE|JSON")]
    pub config: Option<PathBuf>,
    /// Folder for the outputs (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Folder where settled beds are cached per seed (default: a
    /// `saltation-beds` folder in the system temporary directory).
    #[arg(long, value_name = "DIR")]
    pub bed_cache: Option<PathBuf>,
    /// Interval of VTK snapshots in seconds (needs --out); 0 = none
    /// [default: the scene's, 0].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub snapshot_interval: Option<f64>,
    /// Splash statistics: a lift-off is an ejectum of an impact at most this
    /// long after it (s) [default: the scene's, 0.01].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub splash_window: Option<f64>,
    /// Splash statistics: ... and within this periodic horizontal distance
    /// of the impact point, in mean diameters D [default: the scene's, 5].
    #[arg(long, value_name = "D", allow_negative_numbers = true)]
    pub splash_radius: Option<f64>,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub json: bool,
    /// Show a progress bar on stderr (simulated time, speed, awake grains);
    /// shown anyway when stderr is a terminal, unless --no-progress.
    #[arg(long, conflicts_with = "no_progress")]
    pub progress: bool,
    /// Never show the progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Write the run's state to `checkpoint.bin` in --out every S simulated
    /// seconds and at the end of the run (Ctrl-C included), for --resume.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub checkpoint_every: Option<f64>,
    /// Continue the run saved in a checkpoint (its `checkpoint.bin`, or the
    /// run's output folder) until --duration, the run's **total** simulated
    /// time. The scene and the seed are the checkpoint's, so the flags that
    /// set them are refused, except --shields-ratio, --shields-schedule,
    /// --feed, --dissipation and --lagrangian-time, which branch the run:
    /// its θ/θc or feed rate follow them from the checkpoint on (schedule
    /// knots in the run's time); another ⟨ε⟩ or T_L0 redraws every tracer
    /// from the new model. The outputs (in
    /// the run's folder unless --out says otherwise; give a branch its own)
    /// cover the whole run, as a straight run's would, and end with a new
    /// checkpoint. A --duration equal to the checkpoint's time only writes
    /// the outputs of the saved state (a run killed after its checkpoint).
    #[arg(
        long,
        value_name = "FILE|DIR",
        conflicts_with_all = [
            "seed", "turbulence", "config", "bed_cache",
            "snapshot_interval", "splash_window", "splash_radius",
        ]
    )]
    pub resume: Option<PathBuf>,
    /// With --resume: refuse (exit code 2) a checkpoint that this build does
    /// not continue with the bits of the build that wrote it (its
    /// continuation probe differs, or it has none) instead of going on with
    /// this build's own rounding.
    #[arg(long, requires = "resume")]
    pub require_same_bits: bool,
}

impl SimulateArgs {
    /// The θ/θc and feed-rate schedules, ⟨ε⟩ and T_L0 the flags set
    /// (`--shields-ratio`, `--shields-schedule`, which wins, `--feed`,
    /// `--dissipation`, `--lagrangian-time`), checked; `None` where no flag
    /// sets one. A new run puts them in its scene; a resumed one branches
    /// with them.
    pub fn schedule_changes(&self) -> Result<ResumeChanges, CliError> {
        let mut changes = ResumeChanges::default();
        if let Some(r) = self.shields_ratio {
            if !r.is_finite() || r < 0.0 {
                return Err(CliError::Input(format!(
                    "--shields-ratio must be a finite number >= 0, got {r}"
                )));
            }
            changes.shields_ratio = Some(Schedule::constant(r));
        }
        if let Some(s) = &self.shields_schedule {
            changes.shields_ratio = Some(s.clone());
        }
        if let Some(f) = self.feed {
            if !f.is_finite() || f < 0.0 {
                return Err(CliError::Input(format!(
                    "--feed must be a finite rate >= 0 (kg m⁻¹ s⁻¹), got {f}"
                )));
            }
            changes.feed_rate = Some(Schedule::constant(f));
        }
        if let Some(e) = self.dissipation {
            if !e.is_finite() || e < 0.0 {
                return Err(CliError::Input(format!(
                    "--dissipation must be a finite number >= 0 (kg m⁻¹ s⁻³), got {e}"
                )));
            }
            changes.dissipation = Some(e);
        }
        if let Some(tl) = self.lagrangian_time {
            changes.lagrangian_time = Some(positive("--lagrangian-time", tl, "seconds")?);
        }
        Ok(changes)
    }

    /// The scene these arguments describe, validated.
    pub fn scene(&self) -> Result<SceneConfig, CliError> {
        let mut scene = match &self.config {
            Some(path) => {
                let text = SceneConfig::json_of_arg(path).map_err(|source| CliError::Io {
                    path: path.display().to_string(),
                    source,
                })?;
                SceneConfig::from_json(&text).map_err(|e| {
                    CliError::Input(format!(
                        "{}: not a scene configuration: {e}",
                        path.display()
                    ))
                })?
            }
            None => SceneConfig::paper(),
        };
        let changes = self.schedule_changes()?;
        if let Some(s) = changes.shields_ratio {
            scene.shields_ratio = s;
        }
        if let Some(s) = changes.feed_rate {
            scene.feed_rate = s;
        }
        if let Some(e) = changes.dissipation {
            scene.dissipation = e;
        }
        if let Some(tl) = changes.lagrangian_time {
            scene.lagrangian_time = tl;
        }
        if !self.duration.is_finite() || self.duration <= 0.0 {
            return Err(CliError::Input(format!(
                "--duration must be a finite number of seconds > 0, got {}",
                self.duration
            )));
        }

        if let Some(i) = self.snapshot_interval {
            if !i.is_finite() || i < 0.0 {
                return Err(CliError::Input(format!(
                    "--snapshot-interval must be >= 0 s, got {i}"
                )));
            }
            scene.snapshot_interval = i;
        }
        if let Some(w) = self.splash_window {
            scene.splash_window = positive("--splash-window", w, "seconds")?;
        }
        if let Some(r) = self.splash_radius {
            scene.splash_radius_d = positive("--splash-radius", r, "diameters")?;
        }
        if let Some(mode) = &self.turbulence {
            scene.turbulence_mode = match mode.as_str() {
                "relative-velocity" => TurbulenceMode::RelativeVelocity,
                "direct-force" => TurbulenceMode::DirectForce,
                "off" => TurbulenceMode::Off,
                other => {
                    return Err(CliError::Input(format!(
                        "--turbulence must be relative-velocity, direct-force or off, got {other:?}"
                    )));
                }
            };
        }
        scene
            .validate()
            .map_err(|e| CliError::Input(e.to_string()))?;
        Ok(scene)
    }
}

/// The JSON object printed by `--json` (the fixed keys first).
pub fn summary_json(s: &RunSummary) -> serde_json::Value {
    serde_json::json!({
        "duration": s.duration,
        "mean_flux": s.mean_flux,
        "airborne_mean": s.airborne_mean,
        "bursts": s.bursts,
        "mean_waiting_time": s.mean_waiting_time,
        "quiet_time": s.quiet_time,
        "burst_onsets": s.burst_onsets,
        "first_onset": crate::output::exposure_json(&s.first_onset),
        "between_bursts": crate::output::exposure_json(&s.between_bursts),
        "onset_trend": crate::output::trend_json(&s.onset_fractions, &s.waiting_times),
        "waiting_survival": crate::output::waiting_survival_json(
            &s.waiting_times,
            &s.censored_waiting_times
        ),
        "wall_s": s.wall_s,
        "wall_s_total": s.wall_s_total,
        "legs": s.legs,
        "particle_steps": s.particle_steps,
        "threads": s.threads,
        "steps": s.steps,
        "grains": s.grains,
        "stopped_early": s.stopped_early,
        "resumed_from": s.resumed_from,
        "continuation": s.continuation.map(crate::output::continuation_json),
        "shields_ratio_end": s.shields_ratio_end,
        "dissipation": s.dissipation,
        "lagrangian_time": s.lagrangian_time,
        "bed_from_cache": s.bed_from_cache,
        "impacts": s.impacts,
        "ejecta_per_impact": s.ejecta_per_impact,
        "impact_speed_mean": s.splash.impact_speed_mean,
        "impact_angle_mean": s.splash.impact_angle_mean,
        "rebound_ratio": s.splash.rebound_ratio_mean,
        "rebound_ratio_median": s.splash.rebound_ratio_median,
        "lineage_bed_height_difference_d": s.lineage_bed_height_difference_d,
    })
}

/// Runs `saltation simulate`.
pub fn run(args: &SimulateArgs, out: &mut dyn Write) -> Result<(), CliError> {
    // A resumed run takes its scene from the checkpoint; a new one from the flags.
    let start = match &args.resume {
        Some(path) => {
            if !args.duration.is_finite() || args.duration <= 0.0 {
                return Err(CliError::Input(format!(
                    "--duration must be a finite number of seconds > 0, got {}",
                    args.duration
                )));
            }
            let file = if path.is_dir() {
                path.join(CHECKPOINT_FILE)
            } else {
                path.clone()
            };
            Start::Checkpoint(file)
        }
        None => Start::Scene(Box::new(args.scene()?)),
    };
    let checkpoint = match &start {
        Start::Checkpoint(file) => Some(file.as_path()),
        Start::Scene(_) => None,
    };
    if let Some(s) = args.checkpoint_every
        && !(s.is_finite() && s > 0.0 && (args.out.is_some() || args.resume.is_some()))
    {
        return Err(CliError::Input(format!(
            "--checkpoint-every needs --out and a finite number of seconds > 0, got {s}"
        )));
    }
    // The resumed run writes into its own folder unless told otherwise.
    let out_dir = args
        .out
        .clone()
        .or_else(|| checkpoint.map(|f| f.parent().map(|p| p.to_owned()).unwrap_or_default()));
    let stop = Arc::new(AtomicBool::new(false));
    {
        // Ctrl-C ends the run cleanly: the loop sees the flag, stops at the
        // next step and everything is written. A second handler (tests
        // calling `run` twice in one process) is not an error.
        let stop = Arc::clone(&stop);
        let _ = ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::SeqCst));
    }
    let options = RunOptions {
        duration: args.duration,
        seed: args.seed,
        out_dir: out_dir.clone(),
        bed_cache: args.bed_cache.clone(),
        progress: !args.no_progress
            && (args.progress || std::io::IsTerminal::is_terminal(&std::io::stderr())),
        stop: Some(stop),
        checkpoint_every: args.checkpoint_every,
        require_same_bits: args.require_same_bits,
    };
    let report = match &start {
        Start::Scene(scene) => run_scene(scene, &options),
        Start::Checkpoint(file) => resume_run_with(file, &options, &args.schedule_changes()?),
    };
    let report = report.map_err(|e| match e {
        crate::run::RunError::Output(o) => CliError::Io {
            path: o.path().display().to_string(),
            source: std::io::Error::other(o.to_string()),
        },
        crate::run::RunError::Bed(b @ crate::bed::BedError::Interrupted { .. }) => {
            CliError::Interrupted(format!(
                "{b}; no simulation ran and that bed was not cached{}",
                match &out_dir {
                    Some(dir) => format!(" (the run's metadata is in {})", dir.display()),
                    None => String::new(),
                }
            ))
        }
        e @ (crate::run::RunError::ResumeDuration { .. }
        | crate::run::RunError::Checkpoint(_)
        | crate::run::RunError::OtherBits(_)) => CliError::Input(e.to_string()),
        other => CliError::Library(Box::new(other)),
    })?;
    let s = &report.summary;
    if let Some(Continuation::Differs { steps }) = s.continuation {
        // On stderr too, where a script printing --json still shows it.
        eprintln!(
            "saltation: warning: this build stepped the checkpoint {steps} steps to other bits than \
             the build that wrote it: the resumed run has the same model, not the writer's bits"
        );
    }
    let scene = report.simulation.scene();
    let io = |source| CliError::Io {
        path: "-".to_owned(),
        source,
    };
    if args.json {
        writeln!(out, "{}", summary_json(s)).map_err(io)?;
    } else {
        writeln!(
            out,
            "simulated {:.3} s of the scene ({} grains, θ/θc = {}, ⟨ε⟩ = {} kg m⁻¹ s⁻³){}",
            s.duration,
            s.grains,
            if scene.shields_ratio.is_constant() {
                scene.shields_ratio.value(0.0).to_string()
            } else {
                scene.shields_ratio.to_string()
            },
            scene.dissipation,
            if s.stopped_early {
                ", stopped early"
            } else {
                ""
            }
        )
        .map_err(io)?;
        if let Some(t) = s.resumed_from {
            writeln!(
                out,
                "resumed from     t = {t:.3} s ({}){}",
                checkpoint.map_or(String::new(), |f| f.display().to_string()),
                if s.legs.last().is_some_and(|l| l.branch) {
                    ", and branched there (see the metadata's resumed_from)"
                } else {
                    ""
                }
            )
            .map_err(io)?;
            let verdict =
                crate::output::continuation_text(s.continuation.unwrap_or(Continuation::Unknown));
            writeln!(out, "continues with   {verdict}").map_err(io)?;
        }
        writeln!(out, "mean flux        {:.4e} kg m⁻¹ s⁻¹", s.mean_flux).map_err(io)?;
        writeln!(out, "mean airborne    {:.3} grains", s.airborne_mean).map_err(io)?;
        writeln!(out, "bursts           {}", s.bursts).map_err(io)?;
        match s.ejecta_per_impact {
            Some(e) => {
                writeln!(out, "impacts          {} ({e:.2} ejecta each)", s.impacts).map_err(io)?
            }
            None => writeln!(out, "impacts          {}", s.impacts).map_err(io)?,
        }
        match s.mean_waiting_time {
            Some(w) => writeln!(out, "mean waiting     {w:.3} s").map_err(io)?,
            None => writeln!(out, "mean waiting     - (fewer than two bursts)").map_err(io)?,
        }
        let quiet = saltation_bursts::QuietExposure {
            quiet_seconds: s.quiet_time,
            onsets: s.burst_onsets,
        };
        writeln!(
            out,
            "quiet time       {}",
            crate::output::exposure_text(&quiet, 3)
        )
        .map_err(io)?;
        writeln!(
            out,
            "  split          before the first burst {}; after it {}",
            crate::output::exposure_text(&s.first_onset, 3),
            crate::output::exposure_text(&s.between_bursts, 3)
        )
        .map_err(io)?;
        writeln!(
            out,
            "onset trend      {}",
            crate::output::trend_text(&s.onset_fractions, &s.waiting_times)
        )
        .map_err(io)?;
        writeln!(
            out,
            "waits            {}",
            crate::output::waits_text(&s.waiting_times, &s.censored_waiting_times)
        )
        .map_err(io)?;
        writeln!(
            out,
            "wall             {:.2} s ({:.2} s per simulated second{}, {} threads)",
            s.wall_s,
            // A resumed run's wall time is its own leg's.
            s.wall_s / (s.duration - s.resumed_from.unwrap_or(0.0)).max(1e-12),
            if s.resumed_from.is_some() {
                " of this leg"
            } else {
                ""
            },
            s.threads
        )
        .map_err(io)?;
        if s.legs.len() > 1 {
            writeln!(
                out,
                "wall, all legs   {:.2} s over {} legs ({:.2} s per simulated second)",
                s.wall_s_total,
                s.legs.len(),
                crate::run::wall_per_simulated_second(&s.legs).unwrap_or(0.0)
            )
            .map_err(io)?;
        }
        if let Some(dir) = &out_dir {
            writeln!(out, "outputs in       {}", dir.display()).map_err(io)?;
        }
    }
    Ok(())
}

/// What a run starts from.
enum Start {
    /// A new run of this scene from its settled bed.
    Scene(Box<SceneConfig>),
    /// A run continued from this checkpoint file.
    Checkpoint(PathBuf),
}

/// `value` if it is a finite number > 0, else the input error that names `flag`.
fn positive(flag: &str, value: f64, unit: &str) -> Result<f64, CliError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(CliError::Input(format!(
            "{flag} must be a finite number of {unit} > 0, got {value}"
        )))
    }
}
