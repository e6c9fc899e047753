//! The run driver: prepares (or reuses) the settled bed, advances a
//! [`Simulation`] for a duration, shows progress, stops cleanly on request
//! (Ctrl-C), detects bursts in the virtual camera's activity and writes every
//! output.
//!
//! ```no_run
//! use saltation::run::{run_scene, RunOptions};
//! use saltation::SceneConfig;
//!
//! let mut scene = SceneConfig::paper();
//! scene.dissipation = 0.03; // kg m⁻¹ s⁻³
//! let report = run_scene(&scene, &RunOptions::new(2.0)).unwrap();
//! println!("{} bursts, mean flux {}", report.summary.bursts, report.summary.mean_flux);
//! ```

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use saltation_bursts::{
    Activity, Config as BurstConfig, Merge, QuietExposure, Rational, detect_series,
};
use serde::Serialize;

use crate::bed::{BedError, cache_path, settled_bed_or_stop};
use crate::observe::{SplashSummary, TransportSeries};
use crate::output::{self, OutputError};
use crate::scene::{ConfigError, SceneConfig};
use crate::sim::{Continuation, SimError, Simulation};

/// How to run a scene.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Simulated duration (s).
    pub duration: f64,
    /// Seed of the bed packing and the tracer streams.
    pub seed: u64,
    /// Folder for the outputs; `None` writes nothing.
    pub out_dir: Option<PathBuf>,
    /// Folder of cached settled beds; `None` = `saltation-beds` in the
    /// system temporary directory.
    pub bed_cache: Option<PathBuf>,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Set to `true` (e.g. from a Ctrl-C handler) to end the run at the next
    /// step; everything observed so far is kept and written.
    pub stop: Option<Arc<AtomicBool>>,
    /// Write the run's state to `checkpoint.bin` in `out_dir` every this
    /// many simulated seconds, and at the end of the run (also when it is
    /// stopped), so that [`resume_run`] can continue it; `None`: no
    /// checkpoints (a resumed run still writes one at its end). Needs
    /// `out_dir`.
    pub checkpoint_every: Option<f64>,
    /// For a resume ([`resume_run`]): refuse, before stepping, a checkpoint
    /// that this build does not continue with the writer's bits (its
    /// continuation probe differs or is missing), for work that must be
    /// bit for bit reproducible; `false` (the default) goes on and reports
    /// it.
    pub require_same_bits: bool,
}

impl RunOptions {
    /// Defaults: seed 1, no outputs, the default bed cache, no progress bar.
    pub fn new(duration: f64) -> Self {
        RunOptions {
            duration,
            seed: 1,
            out_dir: None,
            bed_cache: None,
            progress: false,
            stop: None,
            checkpoint_every: None,
            require_same_bits: false,
        }
    }

    fn cache_dir(&self) -> PathBuf {
        self.bed_cache
            .clone()
            .unwrap_or_else(|| std::env::temp_dir().join("saltation-beds"))
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The duration is not a positive finite number of seconds.
    #[error("duration must be finite and > 0 s, got {0}")]
    Duration(f64),
    /// Preparing or loading the bed failed.
    #[error(transparent)]
    Bed(#[from] BedError),
    /// The simulation failed (outputs up to that point were written).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Burst detection rejected the activity series.
    #[error("burst detection: {0}")]
    Bursts(String),
    /// Checkpoints were asked for without an output folder, or at an
    /// interval that is not a positive number of seconds.
    #[error("checkpoints need an output folder and an interval > 0 s (got {0} s)")]
    Checkpoint(f64),
    /// A resumed run was asked to end before its checkpoint.
    #[error(
        "the checkpoint is at t = {saved} s: a resumed run needs a duration at or beyond it (the total simulated time to reach), got {requested} s"
    )]
    ResumeDuration {
        /// Simulated time of the checkpoint (s).
        saved: f64,
        /// The duration asked for (s).
        requested: f64,
    },
    /// [`RunOptions::require_same_bits`] and a checkpoint that this build
    /// does not continue with the writer's bits.
    #[error(
        "this build does not continue the checkpoint with the bits of the build that wrote it ({0:?}); without the bit-for-bit requirement it would go on with its own rounding"
    )]
    OtherBits(Continuation),
}

/// The file name of a run's checkpoint in its output folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

impl OutputError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            OutputError::Io { path, .. }
            | OutputError::Plot { path, .. }
            | OutputError::Shape { path, .. }
            | OutputError::Format { path, .. } => path,
        }
    }
}

/// Burst statistics of the virtual camera's activity series.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct BurstStats {
    /// Number of bursts (censored ones included).
    pub count: usize,
    /// Sizes (crossings) of the uncensored bursts.
    pub sizes: Vec<f64>,
    /// Durations (s) of the uncensored bursts.
    pub durations: Vec<f64>,
    /// Quiet times (s) between consecutive bursts.
    pub waiting_times: Vec<f64>,
    /// Quiet time of the whole record (its censored ends included) and the
    /// bursts that started inside it: their ratio estimates the mean
    /// waiting time even in runs too short for two bursts, and pools over
    /// runs (`saltation_bursts::QuietExposure`): quiet time (s)...
    pub quiet_time: f64,
    /// ...and onsets.
    pub onsets: usize,
    /// The same exposure split in two
    /// (`saltation_bursts::Detection::quiet_exposure_split`): the quiet time
    /// before the record's first burst, and 1 onset if that burst started
    /// inside the record. This is the wait for a bed's first onset: in runs
    /// from rest too short for two bursts it is all the record holds.
    #[serde(serialize_with = "output::serialize_exposure")]
    pub first_onset: QuietExposure,
    /// The quiet time and onsets after the record's first burst: the wait
    /// between bursts (docs/validation.md: it can be several times longer
    /// than the wait for a first onset).
    #[serde(serialize_with = "output::serialize_exposure")]
    pub between_bursts: QuietExposure,
    /// The onsets after the record's first burst as fractions of the quiet
    /// time after it (`saltation_bursts::Detection::onset_fractions`): the
    /// input of the trend test `saltation_bursts::trend::LaplaceTrend`, which
    /// asks whether the burst rate changes over the record.
    pub onset_fractions: Vec<f64>,
    /// The silence after the record's last burst (s), when the record ended
    /// quiet: a wait still running at the end, known only to exceed this
    /// (`saltation_bursts::Detection::censored_quiet_times`; empty or one
    /// value). With `waiting_times` it gives the Kaplan–Meier estimate of
    /// the waiting-time distribution (`saltation_powerlaw::survival`).
    pub censored_waiting_times: Vec<f64>,
}

impl BurstStats {
    /// Mean waiting time (s); `None` with fewer than two bursts.
    pub fn mean_waiting_time(&self) -> Option<f64> {
        (!self.waiting_times.is_empty())
            .then(|| self.waiting_times.iter().sum::<f64>() / self.waiting_times.len() as f64)
    }
}

/// The bursts of a simulation's virtual camera so far, with its scene's
/// rule (threshold, quiescence; from rest): what a run reports at its end.
pub fn camera_bursts(sim: &Simulation) -> Result<BurstStats, RunError> {
    let scene = sim.scene();
    let counts: Vec<f64> = sim
        .observers()
        .camera
        .counts
        .iter()
        .map(|&c| c as f64)
        .collect();
    detect_bursts(
        &counts,
        scene.camera_frame,
        scene.camera_threshold,
        scene.burst_quiescence,
        true,
    )
}

/// Detects bursts in a per-frame activity series: a frame is active when its
/// count exceeds `threshold`; bursts separated by a quiet time of at most
/// `quiescence` seconds merge (the seed's 3 s rule, scaled). `from_rest`:
/// the series starts from a bed at rest (a run from a settled bed), so a
/// burst near its start is a genuine onset rather than left-censored
/// (`saltation_bursts::Config::quiet_before_start`); `false` for a record
/// that may begin mid-stream.
pub fn detect_bursts(
    counts: &[f64],
    frame: f64,
    threshold: f64,
    quiescence: f64,
    from_rest: bool,
) -> Result<BurstStats, RunError> {
    if counts.is_empty() {
        return Ok(BurstStats::default());
    }
    let err = |e: saltation_bursts::BurstError| RunError::Bursts(e.to_string());
    let dt = Rational::from_decimal_f64(frame).map_err(err)?;
    let mut cfg = BurstConfig::new(dt, Activity::level(threshold));
    cfg.merge = Merge::quiet_longer_than(Rational::from_decimal_f64(quiescence).map_err(err)?);
    cfg.quiet_before_start = from_rest;
    let d = detect_series(&cfg, counts).map_err(err)?;
    let quiet = d.quiet_exposure(dt);
    let [first_onset, between_bursts] = d.quiet_exposure_split(dt);
    Ok(BurstStats {
        count: d.bursts.len(),
        sizes: d.sizes(),
        durations: d.durations(),
        waiting_times: d.quiet_times(),
        quiet_time: quiet.quiet_seconds,
        onsets: quiet.onsets,
        first_onset,
        between_bursts,
        onset_fractions: d.onset_fractions(),
        censored_waiting_times: d.censored_quiet_times(),
    })
}

/// The headline numbers of a run (what `saltation simulate --json` prints).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Simulated time actually run (s).
    pub duration: f64,
    /// Mean flux q after the transient (kg m⁻¹ s⁻¹).
    pub mean_flux: f64,
    /// Mean number of airborne grains after the transient.
    pub airborne_mean: f64,
    /// Number of bursts in the camera activity.
    pub bursts: usize,
    /// Mean waiting time between bursts (s); `None` with fewer than two.
    pub mean_waiting_time: Option<f64>,
    /// Quiet time of the camera record (s), its censored ends included.
    pub quiet_time: f64,
    /// Bursts that started inside the record: `quiet_time / burst_onsets`
    /// estimates the mean waiting time in runs too short for two bursts
    /// (`saltation_bursts::QuietExposure`).
    pub burst_onsets: usize,
    /// That quiet time and those onsets split: before the record's first
    /// burst (the wait for a first onset)...
    #[serde(serialize_with = "output::serialize_exposure")]
    pub first_onset: QuietExposure,
    /// ...and after it (the wait between bursts); see [`BurstStats::first_onset`].
    #[serde(serialize_with = "output::serialize_exposure")]
    pub between_bursts: QuietExposure,
    /// The onsets after the first burst on the quiet-time clock, for the
    /// trend test; see [`BurstStats::onset_fractions`].
    pub onset_fractions: Vec<f64>,
    /// The quiet times between consecutive bursts (s), whose mean is
    /// `mean_waiting_time`: the waits of that clock, for the trend test's
    /// Lewis–Robinson form (`saltation_bursts::trend::LaplaceTrend::lewis_robinson`).
    pub waiting_times: Vec<f64>,
    /// The silence after the record's last burst, a censored wait; see
    /// [`BurstStats::censored_waiting_times`].
    pub censored_waiting_times: Vec<f64>,
    /// Wall time of the stepping loop (s), of this leg (this process's
    /// stepping) only; [`RunSummary::wall_s_total`] sums the legs.
    pub wall_s: f64,
    /// Wall time of every leg of the run ([`RunSummary::legs`]) together (s).
    pub wall_s_total: f64,
    /// The legs of the run, from its bed on: one per process that stepped
    /// it (this one last); the checkpoints carry them
    /// ([`Simulation::run_notes`]).
    pub legs: Vec<Leg>,
    /// Σ over steps of the number of awake particles integrated.
    pub particle_steps: u64,
    /// Rayon threads available.
    pub threads: usize,
    /// DEM steps taken.
    pub steps: u64,
    /// Grains at the end of the run.
    pub grains: usize,
    /// Whether the run was stopped before its duration.
    pub stopped_early: bool,
    /// The simulated time (s) of the checkpoint this run continued from
    /// ([`resume_run`]); `None` for a run from its bed. Every figure here
    /// covers the whole run from its bed, except `wall_s` (this leg only).
    pub resumed_from: Option<f64>,
    /// What the checkpoint's continuation probe said about this build, for a
    /// resumed run ([`Simulation::load_state_checked`]): whether it continues
    /// the saved run with the writing build's bits. `None` for a run from
    /// its bed. Serialized as [`output::continuation_json`].
    #[serde(serialize_with = "continuation_as_json")]
    pub continuation: Option<Continuation>,
    /// θ/θc at the end.
    pub shields_ratio_end: f64,
    /// ⟨ε⟩ (kg m⁻¹ s⁻³).
    pub dissipation: f64,
    /// T_L0 (s), the calibration knob.
    pub lagrangian_time: f64,
    /// Whether the settled bed came from the cache.
    pub bed_from_cache: bool,
    /// Impacts recorded by the splash statistics (ends of hops).
    pub impacts: usize,
    /// Mean number of ejecta per impact (impacts with their whole window
    /// observed); `None` without such impacts.
    pub ejecta_per_impact: Option<f64>,
    /// The splash statistics in full.
    pub splash: SplashSummary,
    /// Mean of (lineage h0 − solid-fraction h0) over the profile updates, in
    /// D (saltation_physics.md §6.3: they should agree within ≈ 0.5 D).
    pub lineage_bed_height_difference_d: Option<f64>,
    /// Fraction of the profile updates where the two h0 agree within 0.5 D.
    pub bed_heights_within_half_d: Option<f64>,
}

/// One leg of a run: the stretch that one process stepped, from the bed or
/// from a checkpoint ([`RunSummary::legs`], `legs` in the metadata's
/// summary and in `saltation simulate --json`).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Leg {
    /// Simulated time at its start (s).
    pub from: f64,
    /// Simulated time at its end (s); for a leg that was killed, at its last
    /// checkpoint (the wall time after it was lost with the work).
    pub to: f64,
    /// Wall time of its stepping loop up to `to` (s).
    pub wall_s: f64,
    /// Rayon threads it had.
    pub threads: usize,
    /// The version of the program that ran it.
    pub version: String,
    /// Whether it started from a checkpoint.
    pub resumed: bool,
    /// For a leg from a checkpoint, the continuation probe's verdict: true,
    /// the writer's bits; false, other arithmetic; `None` without a probe
    /// (or for a leg from the bed).
    pub same_bits: Option<bool>,
    /// Whether it changed the schedules or the turbulence at its start (a
    /// branch, [`ResumeChanges`]).
    pub branch: bool,
}

/// The legs that a simulation's run notes record (none for a checkpoint of
/// format 1 or of a simulation that no run driver stepped).
pub fn legs_of(sim: &Simulation) -> Vec<Leg> {
    Notes::parse(sim.run_notes()).legs
}

/// Wall time per simulated second over `legs` (`None` for no simulated
/// time).
pub fn wall_per_simulated_second(legs: &[Leg]) -> Option<f64> {
    let simulated: f64 = legs.iter().map(|l| l.to - l.from).sum();
    let wall: f64 = legs.iter().map(|l| l.wall_s).sum();
    (simulated > 0.0).then(|| wall / simulated)
}

/// What the run driver keeps in [`Simulation::run_notes`]: the legs, and any
/// other fields found there (kept as they were).
#[derive(Debug, Default, Serialize, serde::Deserialize)]
struct Notes {
    #[serde(default)]
    legs: Vec<Leg>,
    #[serde(flatten)]
    other: serde_json::Map<String, serde_json::Value>,
}

impl Notes {
    /// The notes of a loaded simulation ([`Simulation::run_notes`]): empty
    /// for none; the fields of a JSON object that are not the driver's are
    /// kept as they are, and text that is no JSON object under `"notes"`.
    fn parse(text: &str) -> Notes {
        if text.is_empty() {
            return Notes::default();
        }
        serde_json::from_str(text).unwrap_or_else(|_| {
            let mut other = serde_json::Map::new();
            other.insert("notes".into(), text.into());
            Notes {
                legs: Vec::new(),
                other,
            }
        })
    }
}

fn continuation_as_json<S: serde::Serializer>(
    c: &Option<Continuation>,
    s: S,
) -> Result<S::Ok, S::Error> {
    c.map(output::continuation_json).serialize(s)
}

/// Everything a run measured.
#[derive(Debug)]
pub struct RunReport {
    /// The headline numbers.
    pub summary: RunSummary,
    /// The time series (flux, airborne, h0, θ/θc).
    pub series: TransportSeries,
    /// Frame start times (s) and crossings per frame of the virtual camera.
    pub camera: (Vec<f64>, Vec<u64>),
    /// Burst statistics of the camera activity.
    pub bursts: BurstStats,
    /// The simulation at the end (state, observers).
    pub simulation: Simulation,
}

/// Runs `scene` for `options.duration` seconds (see the module docs).
pub fn run_scene(scene: &SceneConfig, options: &RunOptions) -> Result<RunReport, RunError> {
    scene.validate()?;
    if !(options.duration.is_finite() && options.duration > 0.0) {
        return Err(RunError::Duration(options.duration));
    }
    check_checkpoints(options)?;
    if let Some(dir) = &options.out_dir {
        prepare_out_dir(dir)?;
        write_metadata(dir, scene, options, options.seed, None, None)?;
    }
    let cache = options.cache_dir();
    // The bed's preparation (≈ 1–2 min when it is not cached) stops at the
    // flag too: Ctrl-C then ends the run with `BedError::Interrupted`, and
    // what was written (the metadata) stays.
    let spinner =
        (options.progress && !cache_path(scene, options.seed, &cache)?.exists()).then(|| {
            let s = indicatif::ProgressBar::new_spinner();
            s.set_message(format!(
                "preparing the bed of seed {} (cached in {} for later runs)",
                options.seed,
                cache.display()
            ));
            s.enable_steady_tick(std::time::Duration::from_millis(200));
            s
        });
    let never = AtomicBool::new(false);
    let stop = options.stop.as_deref().unwrap_or(&never);
    let prepared = settled_bed_or_stop(scene, options.seed, &cache, stop);
    if let Some(s) = spinner {
        s.finish_and_clear();
    }
    let (bed, from_cache) = prepared?;
    let sim = Simulation::new(scene.clone(), &bed, options.seed)?;
    drive(sim, options, from_cache, None)
}

/// Where a resumed run came from (its metadata records it).
#[derive(Debug, Clone)]
struct Resumed {
    checkpoint: PathBuf,
    time: f64,
    steps: u64,
    /// The probe's verdict on this build, taken before any change.
    continuation: Continuation,
    /// What the branch changed ([`ResumeChanges`]).
    changes: ResumeChanges,
}

/// What a resumed run changes from its checkpoint ([`resume_run_with`]):
/// `None` keeps the saved schedule. A run changed this way is a branch of
/// the saved one (its outputs are no longer those of a straight run), and
/// its metadata says so.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ResumeChanges {
    /// A new θ/θc schedule, in the run's simulated time.
    pub shields_ratio: Option<crate::Schedule>,
    /// A new feed-rate schedule, in the run's simulated time.
    pub feed_rate: Option<crate::Schedule>,
    /// A new mean dissipation ⟨ε⟩ (kg m⁻¹ s⁻³): every tracer is redrawn
    /// from the new model ([`Simulation::set_turbulence`]).
    pub dissipation: Option<f64>,
    /// A new T_L0 (s), the same way.
    pub lagrangian_time: Option<f64>,
}

impl ResumeChanges {
    /// Whether anything changes (a branch, not a straight continuation).
    pub fn is_branch(&self) -> bool {
        self.shields_ratio.is_some()
            || self.feed_rate.is_some()
            || self.dissipation.is_some()
            || self.lagrangian_time.is_some()
    }
}

/// Continues the run whose state [`run_scene`] (or an earlier resume) wrote
/// to `checkpoint` until its simulated time reaches `options.duration` (the
/// run's **total** duration, beyond the checkpoint's time). The scene and
/// the seed are the checkpoint's (`options.seed` and `options.bed_cache`
/// are not used); the outputs written to `options.out_dir` cover the whole
/// run from its bed, as if it had never stopped: they are the files a
/// straight run writes, with the same bytes (the metadata's wall time
/// aside), and a checkpoint at the end for the next resume. A duration
/// equal to the checkpoint's time steps nothing and writes the outputs of
/// the saved state: the way to the records of a run killed (`kill -9`, a
/// lost machine) after its last checkpoint.
///
/// The bits are a straight run's where this build's arithmetic is the
/// writer's: [`RunSummary::continuation`] and the metadata's
/// `resumed_from.same_bits` give the verdict of the checkpoint's
/// continuation probe ([`Simulation::load_state_checked`]); with another
/// build the run goes on with the same model and its own rounding.
///
/// ```no_run
/// use saltation::run::{resume_run, run_scene, RunOptions, CHECKPOINT_FILE};
/// use saltation::SceneConfig;
///
/// let out = std::path::PathBuf::from("out");
/// let mut options = RunOptions::new(600.0);
/// options.out_dir = Some(out.clone());
/// options.checkpoint_every = Some(60.0);
/// run_scene(&SceneConfig::paper(), &options).unwrap(); // killed at, say, 400 s
/// options.duration = 1200.0; // then the whole run to 20 min
/// let report = resume_run(&out.join(CHECKPOINT_FILE), &options).unwrap();
/// assert!(report.summary.resumed_from.is_some());
/// ```
pub fn resume_run(checkpoint: &Path, options: &RunOptions) -> Result<RunReport, RunError> {
    resume_run_with(checkpoint, options, &ResumeChanges::default())
}

/// [`resume_run`] with new θ/θc and feed-rate schedules, or another ⟨ε⟩ or
/// T_L0, from the checkpoint's time on: a branch of the saved run, e.g.
/// several drops of θ/θc from one saturated state (the paper's Fig. 5, the
/// hysteresis runs), or several ⟨ε⟩ from one bed (paired runs). An invalid
/// change is an error before anything runs.
pub fn resume_run_with(
    checkpoint: &Path,
    options: &RunOptions,
    changes: &ResumeChanges,
) -> Result<RunReport, RunError> {
    check_checkpoints(options)?;
    // The probe runs on the saved schedules, before a branch changes them.
    let (mut sim, continuation) = Simulation::load_state_path_checked(checkpoint)?;
    if options.require_same_bits && continuation.same_bits() != Some(true) {
        return Err(RunError::OtherBits(continuation));
    }
    if let Some(s) = &changes.shields_ratio {
        sim.set_shields_schedule(s.clone())?;
    }
    if let Some(s) = &changes.feed_rate {
        sim.set_feed_schedule(s.clone())?;
    }
    if changes.dissipation.is_some() || changes.lagrangian_time.is_some() {
        let scene = sim.scene();
        let (eps, tl) = (
            changes.dissipation.unwrap_or(scene.dissipation),
            changes.lagrangian_time.unwrap_or(scene.lagrangian_time),
        );
        sim.set_turbulence(eps, tl)?;
    }
    if !(options.duration.is_finite() && options.duration > 0.0) {
        return Err(RunError::Duration(options.duration));
    }
    let scene = sim.scene();
    check_resume_duration(scene, options.duration, sim.steps(), sim.time())?;
    if let Some(dir) = &options.out_dir {
        prepare_out_dir(dir)?;
        // A fresh folder gets its metadata now (and an unwritable one fails
        // now); the run's own folder keeps what it has until the end.
        if !dir.join("metadata.json").exists() {
            write_metadata(dir, scene, options, sim.seed(), None, None)?;
        }
    }
    let resumed = Resumed {
        checkpoint: checkpoint.to_owned(),
        time: sim.time(),
        steps: sim.steps(),
        continuation,
        changes: changes.clone(),
    };
    drive(sim, options, false, Some(resumed))
}

fn check_checkpoints(options: &RunOptions) -> Result<(), RunError> {
    match options.checkpoint_every {
        Some(s) if !(s.is_finite() && s > 0.0 && options.out_dir.is_some()) => {
            Err(RunError::Checkpoint(s))
        }
        _ => Ok(()),
    }
}

/// Whether a resume of a checkpoint at `steps` (simulated time `time`, the
/// sum of the steps' dt) may run to `duration`: at or beyond the checkpoint
/// in steps, or at or beyond its time. The time can fall short of
/// `steps · dt` by more than half a step in a long run (it is summed step by
/// step), so the checkpoint's own time, as `saltation checkpoint` prints it,
/// may round to fewer steps; it steps nothing.
fn check_resume_duration(
    scene: &SceneConfig,
    duration: f64,
    steps: u64,
    time: f64,
) -> Result<(), RunError> {
    if scene.steps_in(duration) < steps && duration < time {
        return Err(RunError::ResumeDuration {
            saved: time,
            requested: duration,
        });
    }
    Ok(())
}

/// Steps `sim` until `options.duration`, writing snapshots and checkpoints
/// on their intervals, then detects the bursts and writes every output.
fn drive(
    mut sim: Simulation,
    options: &RunOptions,
    from_cache: bool,
    resumed: Option<Resumed>,
) -> Result<RunReport, RunError> {
    let scene = sim.scene().clone();
    let scene = &scene;
    let target = scene.steps_in(options.duration);
    let bar = options.progress.then(|| {
        let bar = indicatif::ProgressBar::new(target);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {percent:>3}% {msg} [{elapsed_precise} < {eta_precise}]",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_position(sim.steps());
        if let Some(Continuation::Differs { steps }) = resumed.as_ref().map(|r| r.continuation) {
            bar.println(format!(
                "warning: this build steps the checkpoint to other bits than the build that wrote it \
                 (a probe of {steps} steps): the run goes on with the same model and its own rounding"
            ));
        }
        bar
    });
    let snapshot_every = (scene.snapshot_interval > 0.0 && options.out_dir.is_some())
        .then(|| scene.steps_in(scene.snapshot_interval));
    // A resumed run always leaves a checkpoint for the next resume.
    let checkpoint = options.out_dir.as_ref().and_then(|dir| {
        (options.checkpoint_every.is_some() || resumed.is_some()).then(|| dir.join(CHECKPOINT_FILE))
    });
    let checkpoint_every = options.checkpoint_every.map(|s| scene.steps_in(s));
    // The run's legs: the checkpoint's, and this one, which every checkpoint
    // records up to its own time.
    let mut notes = Notes::parse(sim.run_notes());
    let leg = |sim: &Simulation, wall_s: f64| Leg {
        from: resumed.as_ref().map_or(0.0, |r| r.time),
        to: sim.time(),
        wall_s,
        threads: rayon::current_num_threads(),
        version: env!("CARGO_PKG_VERSION").to_owned(),
        resumed: resumed.is_some(),
        same_bits: resumed.as_ref().and_then(|r| r.continuation.same_bits()),
        branch: resumed.as_ref().is_some_and(|r| r.changes.is_branch()),
    };
    let save = |sim: &mut Simulation, notes: &mut Notes, wall_s: f64, path: &Path| {
        notes.legs.push(leg(sim, wall_s));
        let text = serde_json::to_string(&*notes);
        notes.legs.pop();
        sim.set_run_notes(text.unwrap_or_default());
        sim.save_state_path(path).map_err(|e| {
            RunError::Output(OutputError::Io {
                path: path.to_owned(),
                source: std::io::Error::other(e.to_string()),
            })
        })
    };
    let wall = Instant::now();
    let mut stopped_early = false;
    let mut failure: Option<RunError> = None;
    while sim.steps() < target {
        if let Some(stop) = &options.stop
            && stop.load(Ordering::Relaxed)
        {
            stopped_early = true;
            break;
        }
        if let Err(e) = sim.step() {
            failure = Some(e.into());
            break;
        }
        let k = sim.steps();
        if let (Some(every), Some(dir)) = (snapshot_every, &options.out_dir)
            && k.is_multiple_of(every)
        {
            let path = dir
                .join("snapshots")
                .join(format!("particles_{:05}.vtk", k / every - 1));
            if let Err(e) = sim.write_vtk(&path) {
                failure = Some(e.into());
                break;
            }
        }
        if let (Some(every), Some(path)) = (checkpoint_every, &checkpoint)
            && k.is_multiple_of(every)
            && k < target
            && let Err(e) = save(&mut sim, &mut notes, wall.elapsed().as_secs_f64(), path)
        {
            failure = Some(e);
            break;
        }
        if let Some(bar) = &bar
            && k.is_multiple_of(1000)
        {
            bar.set_position(k);
            let speed = (sim.time() - resumed.as_ref().map_or(0.0, |r| r.time))
                / wall.elapsed().as_secs_f64().max(1e-9);
            bar.set_message(format!(
                "t = {:.3} s, {:.3} sim-s/wall-s, {} awake",
                sim.time(),
                speed,
                sim.awake_count()
            ));
        }
    }
    let wall_s = wall.elapsed().as_secs_f64();
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    // The state at the end, before the observers close their partial
    // frames; not after a failed step (the last good checkpoint stays).
    if let Some(path) = &checkpoint
        && !matches!(failure, Some(RunError::Sim(_)))
        && let Err(e) = save(&mut sim, &mut notes, wall_s, path)
    {
        failure.get_or_insert(e);
    }
    sim.finish_observers();
    // The simulation handed back carries the whole run's legs too.
    notes.legs.push(leg(&sim, wall_s));
    sim.set_run_notes(serde_json::to_string(&notes).unwrap_or_default());
    let legs = notes.legs;

    let obs = sim.observers();
    let series = obs.series.clone();
    let splash = obs.splash.summary();
    let d = scene.diameter;
    let bursts = camera_bursts(&sim)?;
    let summary = RunSummary {
        duration: sim.time(),
        mean_flux: series.mean_flux(scene.transient).unwrap_or(0.0),
        airborne_mean: series.mean_airborne(scene.transient).unwrap_or(0.0),
        bursts: bursts.count,
        mean_waiting_time: bursts.mean_waiting_time(),
        quiet_time: bursts.quiet_time,
        burst_onsets: bursts.onsets,
        first_onset: bursts.first_onset,
        between_bursts: bursts.between_bursts,
        onset_fractions: bursts.onset_fractions.clone(),
        waiting_times: bursts.waiting_times.clone(),
        censored_waiting_times: bursts.censored_waiting_times.clone(),
        wall_s,
        wall_s_total: legs.iter().map(|l| l.wall_s).sum(),
        legs,
        particle_steps: sim.particle_steps(),
        threads: rayon::current_num_threads(),
        steps: sim.steps(),
        grains: sim.grain_count(),
        stopped_early,
        resumed_from: resumed.as_ref().map(|r| r.time),
        continuation: resumed.as_ref().map(|r| r.continuation),
        shields_ratio_end: scene.shields_ratio.value(sim.time()),
        dissipation: scene.dissipation,
        lagrangian_time: scene.lagrangian_time,
        bed_from_cache: from_cache,
        impacts: splash.impacts,
        ejecta_per_impact: splash.ejecta_per_impact,
        splash,
        lineage_bed_height_difference_d: obs.bed_rules.mean_difference().map(|m| m / d),
        bed_heights_within_half_d: obs.bed_rules.fraction_within_half_d(),
    };
    let report = RunReport {
        summary,
        series,
        camera: (obs.camera.frame_time.clone(), obs.camera.counts.clone()),
        bursts,
        simulation: sim,
    };
    if let Some(dir) = &options.out_dir {
        write_outputs(dir, scene, options, &report, resumed.as_ref())?;
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(report),
    }
}

fn prepare_out_dir(dir: &Path) -> Result<(), RunError> {
    let io = |source| {
        RunError::Output(OutputError::Io {
            path: dir.to_owned(),
            source,
        })
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    std::fs::create_dir_all(dir.join("snapshots")).map_err(io)?;
    Ok(())
}

fn write_metadata(
    dir: &Path,
    scene: &SceneConfig,
    options: &RunOptions,
    seed: u64,
    report: Option<&RunReport>,
    resumed: Option<&Resumed>,
) -> Result<(), RunError> {
    let path = dir.join("metadata.json");
    let u_star = scene.shear_velocity(scene.shields_ratio.value(0.0));
    let meta = serde_json::json!({
        "program": "saltation",
        "version": env!("CARGO_PKG_VERSION"),
        "model": "Carneiro, Rasmussen & Herrmann 2015 paper scene (saltation_physics.md defaults)",
        "seed": seed,
        "duration_requested": options.duration,
        "checkpoint_every": options.checkpoint_every,
        "resumed_from": resumed.map(|r| serde_json::json!({
            "checkpoint": r.checkpoint.display().to_string(),
            "time": r.time,
            "steps": r.steps,
            // The continuation probe: true, the writer's bits; false, other
            // arithmetic (the same model); null, no probe in the checkpoint.
            "same_bits": output::continuation_json(r.continuation)["same_bits"],
            "probe_steps": output::continuation_json(r.continuation)["probe_steps"],
            // A branch: the schedules it replaced (the scene above has the new ones).
            "changed_shields_ratio": r.changes.shields_ratio.is_some(),
            "changed_feed_rate": r.changes.feed_rate.is_some(),
            "changed_dissipation": r.changes.dissipation.is_some(),
            "changed_lagrangian_time": r.changes.lagrangian_time.is_some(),
        })),
        "scene": scene,
        "derived": {
            "box_m": scene.box_size(),
            "footprint_m2": scene.footprint(),
            "shear_velocity_at_start": u_star,
            "flux_scale": scene.flux_scale(),
            "dissipation_per_mass": scene.dissipation_per_mass(),
            "tracer_sigma_u": scene.tracer_sigma(),
            "chi_time": scene.chi_time(),
        },
        "summary": report.map(|r| &r.summary),
        "engine": report.map(|r| {
            let dem = r.simulation.dem();
            serde_json::json!({
                "dt": dem.dt(),
                "skin": dem.skin(),
                "reference_contact_time": dem.contact_time(),
                "contact_time_over_dt": dem.contact_time() / dem.dt(),
                // The two lightest grains of the bed: their contacts are the
                // least resolved (docs/validation.md, saltation-dem).
                "smallest_pair_contact_time": dem.min_contact_time(),
                "smallest_pair_contact_time_over_dt": dem.min_contact_time() / dem.dt(),
                "pair_list_rebuilds": dem.rebuild_count(),
                "sleep": dem.sleep_config().map(|c| serde_json::json!({
                    "speed": c.speed,
                    "acceleration": c.acceleration,
                    "steps": c.steps,
                    "wake_speed": c.wake_speed,
                    "wake_acceleration": c.wake_acceleration,
                })),
                "drag_law": "Cheng 1997",
                "fluid_force_on_asleep_grains": "on the tracer clock (every tracer_every steps)",
                "tracer_velocity_between_tracer_steps": "held",
                "feed_launched_grains": r.simulation.forcing().feed.launched(),
            })
        }),
        "bed_height_rules": report.map(|r| {
            let c = &r.simulation.observers().bed_rules;
            let d = scene.diameter;
            serde_json::json!({
                "solid_fraction": "h0 where the solid fraction drops below bed_fraction_drop x bulk (the h0 the run uses)",
                "lineage": "lowest face where the wind over one cell with the window's air stress exceeds 0.1 u* (series.csv lineage_bed_height)",
                "updates": c.updates,
                "mean_difference_m": c.mean_difference(),
                "mean_difference_d": c.mean_difference().map(|m| m / d),
                "mean_abs_difference_d": c.mean_abs_difference().map(|m| m / d),
                "fraction_within_half_d": c.fraction_within_half_d(),
            })
        }),
        "splash": report.map(|r| serde_json::json!({
            "window_s": scene.splash_window,
            "radius_d": scene.splash_radius_d,
            "ejectum_rule": "a lift-off of another grain within the window after and the radius of an impact; counted for the most recent such impact (ties: nearest, then first); the impactor's own lift-off is its rebound",
            "summary": r.summary.splash,
        })),
        "bursts": report.map(|r| serde_json::json!({
            "count": r.bursts.count,
            "mean_waiting_time": r.bursts.mean_waiting_time(),
            "quiet_time": r.bursts.quiet_time,
            "onsets": r.bursts.onsets,
            "first_onset": output::exposure_json(&r.bursts.first_onset),
            "between_bursts": output::exposure_json(&r.bursts.between_bursts),
            "sizes": r.bursts.sizes,
            "waiting_times": r.bursts.waiting_times,
            "censored_waiting_times": r.bursts.censored_waiting_times,
        })),
        "files": {
            "series": "series.csv",
            "camera": "camera.csv",
            "bursts": "bursts.csv",
            "profiles": "profiles.csv",
            "hops": "hops.csv",
            "splash": "splash.csv",
            "plots": ["flux.svg", "airborne.svg", "burst_sizes.svg", "waiting_times.svg"],
            "snapshots": "snapshots/particles_NNNNN.vtk",
            "checkpoint": (options.checkpoint_every.is_some() || resumed.is_some())
                .then_some(CHECKPOINT_FILE),
        },
    });
    let text = serde_json::to_string_pretty(&meta).map_err(|e| {
        RunError::Output(OutputError::Io {
            path: path.clone(),
            source: std::io::Error::other(e),
        })
    })?;
    std::fs::write(&path, text).map_err(|source| RunError::Output(OutputError::Io { path, source }))
}

/// The power-law fit drawn over a CCDF: the CSN fit when the sample allows it.
fn write_outputs(
    dir: &Path,
    scene: &SceneConfig,
    options: &RunOptions,
    r: &RunReport,
    resumed: Option<&Resumed>,
) -> Result<(), RunError> {
    let s = &r.series;
    let scale = scene.flux_scale();
    let q_star: Vec<f64> = s.flux.iter().map(|q| q / scale).collect();
    let airborne: Vec<f64> = s.airborne.iter().map(|&a| a as f64).collect();
    // NaN before the first profile update
    let lineage: Vec<f64> = s
        .lineage_bed_height
        .iter()
        .map(|h| h.unwrap_or(f64::NAN))
        .collect();
    output::write_columns_csv(
        &dir.join("series.csv"),
        &[
            "time",
            "shields_ratio",
            "flux",
            "q_star",
            "airborne",
            "bed_height",
            "lineage_bed_height",
        ],
        &[
            &s.time,
            &s.shields_ratio,
            &s.flux,
            &q_star,
            &airborne,
            &s.bed_height,
            &lineage,
        ],
    )?;
    let counts: Vec<f64> = r.camera.1.iter().map(|&c| c as f64).collect();
    output::write_columns_csv(
        &dir.join("camera.csv"),
        &["time", "crossings"],
        &[&r.camera.0, &counts],
    )?;
    output::write_columns_csv(
        &dir.join("bursts.csv"),
        &["size", "duration"],
        &[&r.bursts.sizes, &r.bursts.durations],
    )?;
    output::write_columns_csv(
        &dir.join("waiting_times.csv"),
        &["waiting_time"],
        &[&r.bursts.waiting_times],
    )?;
    let obs = r.simulation.observers();
    output::write_profiles_csv(&dir.join("profiles.csv"), &obs.profiles.rows())?;
    output::write_hops_csv(&dir.join("hops.csv"), &obs.hops.hops)?;
    output::write_splash_csv(&dir.join("splash.csv"), &obs.splash.impacts)?;
    output::plot_series_svg(
        &dir.join("flux.svg"),
        "flux q(t)",
        "q (kg/(m s))",
        &s.time,
        &s.flux,
    )?;
    output::plot_series_svg(
        &dir.join("airborne.svg"),
        "airborne grains",
        "grains above h0 + 2D",
        &s.time,
        &airborne,
    )?;
    output::plot_burst_ccdfs(
        dir,
        "size (crossings)",
        &r.bursts.sizes,
        &r.bursts.waiting_times,
        &r.bursts.censored_waiting_times,
    )?;
    write_metadata(dir, scene, options, r.simulation.seed(), Some(r), resumed)
}

#[cfg(test)]
mod tests {

    use super::*;

    #[test]
    fn a_resume_to_the_checkpoints_own_time_is_accepted_when_the_summed_time_rounds_to_fewer_steps()
    {
        // Regression: seed 7's 960 s checkpoint (dt = 1e-6 s) had t =
        // 959.9999976682496 s after 960 000 000 steps of summed dt, which
        // rounds to 959 999 998 steps; `saltation checkpoint` printed that t
        // as the duration that writes the records so far, and the resume
        // refused it ("a resumed run needs a duration at or beyond it").
        let scene = SceneConfig::paper();
        let (steps, time) = (960_000_000, 959.999_997_668_249_6);
        assert!(scene.steps_in(time) < steps);
        assert!(check_resume_duration(&scene, time, steps, time).is_ok());
        assert!(check_resume_duration(&scene, 960.0, steps, time).is_ok());
        assert!(matches!(
            check_resume_duration(&scene, 959.9, steps, time),
            Err(RunError::ResumeDuration { .. })
        ));
        // A summed time above steps · dt: the steps decide, as before.
        let (steps, time) = (1_560_000_000, 1_560.000_057_089_54);
        assert!(check_resume_duration(&scene, 1_560.0, steps, time).is_ok());
        assert!(check_resume_duration(&scene, 1_559.999_999, steps, time).is_err());
    }

    #[test]
    fn require_same_bits_refuses_a_checkpoint_with_another_or_no_probe() {
        use crate::sim::tests::{test_beds, windy_tiny_scene, with_trailer};
        let dir = std::env::temp_dir().join(format!("saltation-same-bits-{}", std::process::id()));
        let mut options = RunOptions::new(0.002);
        options.out_dir = Some(dir.clone());
        options.bed_cache = Some(test_beds());
        options.checkpoint_every = Some(0.001);
        run_scene(&windy_tiny_scene(), &options).unwrap();
        let file = dir.join(CHECKPOINT_FILE);
        let saved = std::fs::read(&file).unwrap();
        let inner = &saved[12..saved.len() - 16];
        let mut other = inner.to_vec();
        other[inner.len() - 1] ^= 1; // the probe's hash, as another build's
        // No probe (a writer that could not step the state).
        let mut none = inner[..inner.len() - 16].to_vec();
        none.extend([0u8; 16]);
        options.duration = 0.003;
        options.require_same_bits = true;
        for (bytes, expected) in [
            (with_trailer(2, &other), Some(false)),
            (with_trailer(2, &none), None),
        ] {
            let path = dir.join("other.bin");
            std::fs::write(&path, bytes).unwrap();
            match resume_run(&path, &options) {
                Err(RunError::OtherBits(c)) => {
                    assert_eq!(c.same_bits(), expected);
                }
                other => panic!("not refused: {:?}", other.map(|r| r.summary.continuation)),
            }
            // Without the requirement it goes on, and says so.
            options.require_same_bits = false;
            let report = resume_run(&path, &options).unwrap();
            assert_eq!(
                report.summary.continuation.and_then(|c| c.same_bits()),
                expected
            );
            options.require_same_bits = true;
        }
        // This build's own checkpoint passes.
        assert!(resume_run(&file, &options).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn run_notes_that_are_not_the_drivers_are_kept_beside_its_legs() {
        assert!(Notes::parse("").legs.is_empty());
        let leg = Leg {
            from: 0.0,
            to: 1.5,
            wall_s: 3.0,
            threads: 2,
            version: "0.1.0".into(),
            resumed: false,
            same_bits: None,
            branch: false,
        };
        for (text, key) in [
            (r#"{"operator": "run 7"}"#, "operator"),
            ("tunnel run 7", "notes"),
        ] {
            let mut notes = Notes::parse(text);
            assert!(notes.legs.is_empty());
            notes.legs.push(leg.clone());
            let again = Notes::parse(&serde_json::to_string(&notes).unwrap());
            assert_eq!(again.legs, std::slice::from_ref(&leg));
            assert!(again.other.contains_key(key), "{text}: {:?}", again.other);
        }
    }

    #[test]
    fn detected_quiet_time_is_split_at_the_first_burst_and_the_halves_add_up_to_it() {
        // Frames of 10 ms: quiet 3 frames, a burst of 2, quiet 6, a burst
        // of 1, quiet 2; bursts merge across at most 20 ms of quiet.
        let counts = [0., 0., 0., 5., 5., 0., 0., 0., 0., 0., 0., 3., 0., 0.];
        let b = detect_bursts(&counts, 0.01, 0.0, 0.02, true).unwrap();
        assert_eq!(b.count, 2);
        assert_eq!(b.onsets, 2);
        assert_eq!(b.first_onset.onsets, 1);
        assert_eq!(b.between_bursts.onsets, 1);
        approx::assert_relative_eq!(b.first_onset.quiet_seconds, 0.03, max_relative = 1e-12);
        approx::assert_relative_eq!(b.between_bursts.quiet_seconds, 0.08, max_relative = 1e-12);
        approx::assert_relative_eq!(
            b.first_onset.quiet_seconds + b.between_bursts.quiet_seconds,
            b.quiet_time,
            max_relative = 1e-12
        );
        // The second onset came 6 frames into the 8 of quiet after the first.
        assert_eq!(b.onset_fractions.len(), 1);
        approx::assert_relative_eq!(b.onset_fractions[0], 0.75, max_relative = 1e-12);
        // Without a burst the whole record waits for a first onset.
        let b = detect_bursts(&[0.0; 5], 0.01, 0.0, 0.02, true).unwrap();
        approx::assert_relative_eq!(b.first_onset.quiet_seconds, 0.05, max_relative = 1e-12);
        assert_eq!((b.first_onset.onsets, b.between_bursts.onsets), (0, 0));
        assert_eq!(b.between_bursts.quiet_seconds.to_bits(), 0f64.to_bits());
    }
}
