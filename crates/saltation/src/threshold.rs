//! The dynamic (cessation) threshold θd of a scene: the lowest θ/θc at which
//! transport, once started, keeps itself going by rebound and splash
//! (saltation_physics.md §10, targets P3 and P4; docs/validation.md, `### The
//! model's dynamic threshold`).
//!
//! A **kick run** ([`kick_run`]) holds θ/θc constant, starts transport by
//! feeding grains for a moment ([`KickTest::kick_rate`] for
//! [`KickTest::kick_duration`]; the scene's feeder launches surface grains
//! straight up to `feed_height_d` above h0, so they start slow) and then
//! leaves it to itself. The kick's
//! transport is **extinct** once no grain has been airborne (centre above
//! h0 + `airborne_height_d` D, the scene's airborne count) in any sample for
//! [`KickTest::quiet`] seconds after the feeding ended; the run then stops.
//! It **survives** if it reaches [`KickTest::horizon`] without dying.
//! [`bisect`] brackets θd between a θ/θc whose kick dies and one whose kick
//! survives, halving the bracket down to a tolerance.
//!
//! What this measures, and what it does not:
//! * survival over a finite horizon in a finite box. Near θd the transport
//!   of a handful of grains can die by chance at any time (finite-number
//!   extinction), so a longer horizon or a smaller footprint moves the
//!   bracket up, and two seeds need not agree: bracket each seed and report
//!   their spread;
//! * with tracers on (⟨ε⟩ > 0) the turbulence may entrain the bed by itself.
//!   A run stops at the kick's extinction, so a later onset is not counted,
//!   but an onset while the kick's grains still fly cannot be told from
//!   their survival;
//! * one θ/θc per run, held from the start. The tunnel's ramp-down runs
//!   (P3's "from ramp-down runs") see a θ that falls while the transport
//!   adapts: [`ramp_run`] makes those.
//!
//! A **ramp-down run** ([`ramp_run`], [`RampTest`]) starts transport by the
//! same kick at a θ/θc well above θd, holds it there while the transport
//! grows, then lowers θ/θc at a constant rate; the θ/θc at which the last
//! grain lands is the run's **cessation threshold**. It lags a held-θ
//! threshold by the time the transport takes to die times the rate, and it
//! is a draw: the transport can die by chance anywhere its few grains
//! carry it. The two measure different things: a kick run asks whether the
//! wind can turn a handful of slow launched grains into saltation, a ramp
//! whether saltation that is already going can keep itself going. In the
//! paper box the second holds far lower (docs/validation.md, `### Ramp-down
//! runs`).
//!
//! ```
//! use saltation::threshold::{bisect, KickOutcome};
//!
//! // A stand-in for kick runs: transport survives from θ/θc = 0.913 on.
//! let run = |shields_ratio: f64| {
//!     let survived = shields_ratio >= 0.913;
//!     Ok(KickOutcome { shields_ratio, survived, ..KickOutcome::default() })
//! };
//! let b = bisect(0.85, 1.0, 0.01, run).unwrap();
//! let (dies, survives) = (b.dies.unwrap(), b.survives.unwrap());
//! assert!(dies < 0.913 && 0.913 <= survives && survives - dies <= 0.01);
//! assert_eq!(b.runs.len(), 2 + 4); // both ends, then four halvings
//! ```

use std::time::Instant;

use serde::Serialize;

use crate::bed::Bed;
use crate::scene::SceneConfig;
use crate::schedule::{Schedule, ScheduleError};
use crate::sim::{SimError, Simulation};

/// How a kick run starts transport and when it calls it extinct or alive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KickTest {
    /// Feed rate of the kick, kg m⁻¹ s⁻¹ (default 0.02: in the paper box
    /// ≈ 40 grains airborne at its end).
    pub kick_rate: f64,
    /// How long the kick feeds, s (default 0.05).
    pub kick_duration: f64,
    /// Simulated time a surviving run reaches, s (default 1).
    pub horizon: f64,
    /// Time without an airborne grain that makes the transport extinct, s
    /// (default 0.1: longer than a hop near the threshold).
    pub quiet: f64,
}

impl Default for KickTest {
    fn default() -> Self {
        KickTest {
            kick_rate: 0.02,
            kick_duration: 0.05,
            horizon: 1.0,
            quiet: 0.1,
        }
    }
}

impl KickTest {
    fn validate(&self) -> Result<(), ThresholdError> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !(pos(self.kick_rate) && pos(self.kick_duration) && pos(self.quiet)) {
            return Err(ThresholdError::Input(format!(
                "kick rate, kick duration and quiet time must be finite and > 0, got {}, {}, {}",
                self.kick_rate, self.kick_duration, self.quiet
            )));
        }
        if !(self.horizon.is_finite() && self.horizon >= self.kick_duration + self.quiet) {
            return Err(ThresholdError::Input(format!(
                "the horizon ({} s) must be finite and at least the kick plus the quiet time ({} s)",
                self.horizon,
                self.kick_duration + self.quiet
            )));
        }
        Ok(())
    }
}

/// What one kick run did. (`Default`: a run at θ/θc = 0 that died at once
/// and cost nothing, e.g. the base of a stand-in outcome for [`bisect`].)
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct KickOutcome {
    /// θ/θc of the run.
    pub shields_ratio: f64,
    /// Whether the kick's transport reached the horizon alive.
    pub survived: bool,
    /// Simulated time reached (the horizon, or the extinction time plus the
    /// quiet time).
    pub time: f64,
    /// Time of the last sample with a grain airborne (s).
    pub last_airborne: f64,
    /// Mean airborne count over the samples of the last `quiet` seconds.
    pub airborne_end: f64,
    /// Mean flux q over the samples of the last `quiet` seconds (kg m⁻¹ s⁻¹).
    pub flux_end: f64,
    /// Mean airborne count over the samples after the kick.
    pub airborne_mean: f64,
    /// Wall time of the stepping loop (s).
    pub wall_s: f64,
    /// Awake grain-steps of the run.
    pub particle_steps: u64,
}

/// Why a threshold measurement failed.
#[derive(Debug, thiserror::Error)]
pub enum ThresholdError {
    /// A parameter of the measurement is unusable.
    #[error("threshold measurement: {0}")]
    Input(String),
    /// The kick's schedule could not be built.
    #[error(transparent)]
    Schedule(#[from] ScheduleError),
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// Runs `scene` from `bed` (tracers and feeder seeded with `seed`) at the
/// constant θ/θc `shields_ratio` with the kick of `test` as its feed
/// schedule (the scene's own θ/θc and feed schedules are replaced), until the
/// kick's transport is extinct or the horizon is reached (module docs).
pub fn kick_run(
    scene: &SceneConfig,
    bed: &Bed,
    seed: u64,
    shields_ratio: f64,
    test: &KickTest,
) -> Result<KickOutcome, ThresholdError> {
    test.validate()?;
    if !(shields_ratio.is_finite() && shields_ratio >= 0.0) {
        return Err(ThresholdError::Input(format!(
            "θ/θc must be finite and >= 0, got {shields_ratio}"
        )));
    }
    let scene = SceneConfig {
        shields_ratio: Schedule::constant(shields_ratio),
        feed_rate: Schedule::constant(test.kick_rate).step(test.kick_duration, 0.0)?,
        ..scene.clone()
    };
    let mut sim = Simulation::new(scene, bed, seed)?;
    let run = run_until_extinct(&mut sim, test.kick_duration, test.quiet, test.horizon)?;
    let time = sim.time();
    let series = &sim.observers().series;
    let end = time - test.quiet;
    Ok(KickOutcome {
        shields_ratio,
        survived: !run.extinct,
        time,
        last_airborne: run.last_airborne,
        airborne_end: series.mean_airborne(end).unwrap_or(0.0),
        flux_end: series.mean_flux(end).unwrap_or(0.0),
        airborne_mean: series.mean_airborne(test.kick_duration).unwrap_or(0.0),
        wall_s: run.wall_s,
        particle_steps: sim.particle_steps(),
    })
}

/// A ramp-down run: transport is started by a kick at θ/θc = `start`, held
/// there for `hold` seconds, then θ/θc falls at `rate` per second to `end`
/// and stays there for `hold` seconds more (plus the quiet time of the
/// extinction rule); the run stops at the transport's extinction (as in
/// [`kick_run`]). The θ/θc at which the last
/// grain landed is the **cessation threshold** of the run (P3's "from
/// ramp-down runs").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RampTest {
    /// θ/θc of the kick and of the hold before the ramp (default 1.2).
    pub start: f64,
    /// Seconds at `start` after the kick, and at `end` after the ramp
    /// (default 0.5).
    pub hold: f64,
    /// Rate of the ramp down, θ/θc per second (default 0.1).
    pub rate: f64,
    /// θ/θc at the end of the ramp (default 0.3).
    pub end: f64,
    /// Width of the θ/θc bins of [`RampOutcome::profile`] (default 0.05).
    pub bin: f64,
    /// The kick and the extinction rule (its `horizon` is not used: the
    /// ramp sets the run's length).
    pub kick: KickTest,
}

impl Default for RampTest {
    fn default() -> Self {
        RampTest {
            start: 1.2,
            hold: 0.5,
            rate: 0.1,
            end: 0.3,
            bin: 0.05,
            kick: KickTest::default(),
        }
    }
}

impl RampTest {
    /// Time at which the ramp begins (s): the kick, then the hold.
    pub fn ramp_start(&self) -> f64 {
        self.kick.kick_duration + self.hold
    }

    /// Time at which the ramp reaches `end` (s).
    pub fn ramp_end(&self) -> f64 {
        self.ramp_start() + (self.start - self.end) / self.rate
    }

    /// The θ/θc schedule of the run.
    pub fn schedule(&self) -> Result<Schedule, ThresholdError> {
        self.validate()?;
        Ok(Schedule::constant(self.start).ramp(self.ramp_start(), self.ramp_end(), self.end)?)
    }

    fn validate(&self) -> Result<(), ThresholdError> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !(pos(self.hold) && pos(self.rate) && pos(self.bin)) {
            return Err(ThresholdError::Input(format!(
                "hold, rate and bin must be finite and > 0, got {}, {}, {}",
                self.hold, self.rate, self.bin
            )));
        }
        if !(self.end.is_finite() && self.start.is_finite() && 0.0 <= self.end)
            || self.end >= self.start
        {
            return Err(ThresholdError::Input(format!(
                "the ramp needs 0 <= end < start, got start {} and end {}",
                self.start, self.end
            )));
        }
        KickTest {
            horizon: self.kick.kick_duration + self.kick.quiet,
            ..self.kick
        }
        .validate()
    }
}

/// Mean airborne count and flux over the ramp's samples in one θ/θc bin.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RampBin {
    /// Centre of the bin (θ/θc).
    pub shields_ratio: f64,
    /// Samples in the bin.
    pub samples: usize,
    /// Mean airborne count.
    pub airborne: f64,
    /// Mean flux q (kg m⁻¹ s⁻¹).
    pub flux: f64,
}

/// What one ramp-down run did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RampOutcome {
    /// θ/θc when the last grain was airborne, if the transport died on the
    /// ramp or at its end (`None`: it survived the run, or it died during
    /// the first hold, see `died_before_ramp`).
    pub cessation: Option<f64>,
    /// Whether the kick's transport died before the ramp began.
    pub died_before_ramp: bool,
    /// Time of the last sample with a grain airborne (s).
    pub last_airborne: f64,
    /// Simulated time reached (s).
    pub time: f64,
    /// Mean airborne count over the last `kick.quiet` seconds before the
    /// ramp began: how much transport the ramp started from.
    pub airborne_at_ramp_start: f64,
    /// Mean airborne count and flux per θ/θc bin, from the ramp's start to
    /// the end of the run, highest θ/θc first.
    pub profile: Vec<RampBin>,
    /// Wall time of the stepping loop (s).
    pub wall_s: f64,
    /// Awake grain-steps of the run.
    pub particle_steps: u64,
}

/// Runs `scene` from `bed` (tracers and feeder seeded with `seed`) with the
/// kick and the θ/θc ramp of `test` (the scene's own θ/θc and feed
/// schedules are replaced), until the transport is extinct or the ramp and
/// the hold after it are done.
pub fn ramp_run(
    scene: &SceneConfig,
    bed: &Bed,
    seed: u64,
    test: &RampTest,
) -> Result<RampOutcome, ThresholdError> {
    let kick = &test.kick;
    let scene = SceneConfig {
        shields_ratio: test.schedule()?,
        feed_rate: Schedule::constant(kick.kick_rate).step(kick.kick_duration, 0.0)?,
        ..scene.clone()
    };
    let mut sim = Simulation::new(scene, bed, seed)?;
    let horizon = test.ramp_end() + test.hold + kick.quiet;
    let run = run_until_extinct(&mut sim, kick.kick_duration, kick.quiet, horizon)?;
    let series = &sim.observers().series;
    let ramp_start = test.ramp_start();
    let died_before_ramp = run.extinct && run.last_airborne < ramp_start;
    let cessation = (run.extinct && !died_before_ramp).then(|| {
        let i = series.time.partition_point(|&t| t < run.last_airborne);
        series.shields_ratio.get(i).copied().unwrap_or(test.end)
    });
    let before = series
        .time
        .iter()
        .zip(&series.airborne)
        .filter(|(t, _)| (ramp_start - kick.quiet..ramp_start).contains(*t))
        .fold((0.0, 0usize), |(s, n), (_, &a)| (s + a as f64, n + 1));
    let airborne_at_ramp_start = if before.1 > 0 {
        before.0 / before.1 as f64
    } else {
        0.0
    };
    Ok(RampOutcome {
        cessation,
        died_before_ramp,
        last_airborne: run.last_airborne,
        time: sim.time(),
        airborne_at_ramp_start,
        profile: ramp_profile(&sim.observers().series, ramp_start, test),
        wall_s: run.wall_s,
        particle_steps: sim.particle_steps(),
    })
}

/// The samples from `from` on, binned by θ/θc (bins of `test.bin` centred
/// on `test.end + k bin`), highest θ/θc first; empty bins are left out.
fn ramp_profile(
    series: &crate::observe::TransportSeries,
    from: f64,
    test: &RampTest,
) -> Vec<RampBin> {
    let nbins = ((test.start - test.end) / test.bin).round() as usize + 1;
    let mut acc = vec![(0usize, 0.0, 0.0); nbins];
    for ((&t, &r), (&a, &q)) in series
        .time
        .iter()
        .zip(&series.shields_ratio)
        .zip(series.airborne.iter().zip(&series.flux))
    {
        if t < from {
            continue;
        }
        let k = (((r - test.end) / test.bin).round().max(0.0) as usize).min(nbins - 1);
        acc[k].0 += 1;
        acc[k].1 += a as f64;
        acc[k].2 += q;
    }
    acc.iter()
        .enumerate()
        .rev()
        .filter(|(_, b)| b.0 > 0)
        .map(|(k, &(n, a, q))| RampBin {
            shields_ratio: test.end + k as f64 * test.bin,
            samples: n,
            airborne: a / n as f64,
            flux: q / n as f64,
        })
        .collect()
}

/// How [`run_until_extinct`] ended.
struct Extinction {
    extinct: bool,
    last_airborne: f64,
    wall_s: f64,
}

/// Steps `sim` until `horizon`, or until no grain has been airborne in any
/// sample for `quiet` seconds after `kick_end` (then `extinct`); the
/// observers are finished either way.
fn run_until_extinct(
    sim: &mut Simulation,
    kick_end: f64,
    quiet: f64,
    horizon: f64,
) -> Result<Extinction, SimError> {
    let steps = sim.scene().steps_in(horizon);
    let every = sim.scene().steps_in(sim.scene().sample_interval);
    let mut last_airborne = 0.0;
    let t0 = Instant::now();
    let mut extinct = false;
    for k in 1..=steps {
        sim.step()?;
        if k % every != 0 {
            continue;
        }
        let series = &sim.observers().series;
        let (Some(&t), Some(&a)) = (series.time.last(), series.airborne.last()) else {
            continue;
        };
        if a > 0 {
            last_airborne = t;
        }
        if t >= kick_end + quiet && t - last_airborne.max(kick_end) >= quiet {
            extinct = true;
            break;
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    sim.finish_observers();
    Ok(Extinction {
        extinct,
        last_airborne,
        wall_s,
    })
}

/// A bracket of the dynamic threshold from [`bisect`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bracket {
    /// The highest θ/θc whose kick died (`None`: even the low end survived).
    pub dies: Option<f64>,
    /// The lowest θ/θc whose kick survived (`None`: even the high end died).
    pub survives: Option<f64>,
    /// Every run, in the order made.
    pub runs: Vec<KickOutcome>,
}

/// Brackets θd between `low` and `high` to within `tolerance`: runs `high`
/// first (if its kick dies, θd lies above it: the bracket has no
/// `survives`), then `low` (if its kick survives, θd lies below it: no
/// `dies`), then halves the bracket, keeping a dying lower end and a
/// surviving upper end, until it is at most `tolerance` wide. `run` makes
/// one kick run at a θ/θc (e.g. [`kick_run`] of a scene, bed and seed). The
/// outcome of a run near θd is random (module docs): the bracket assumes
/// that survival grows with θ/θc, and its runs show where it did not.
pub fn bisect(
    low: f64,
    high: f64,
    tolerance: f64,
    mut run: impl FnMut(f64) -> Result<KickOutcome, ThresholdError>,
) -> Result<Bracket, ThresholdError> {
    if !(low.is_finite() && high.is_finite() && low >= 0.0 && low < high) {
        return Err(ThresholdError::Input(format!(
            "need 0 <= low < high, got {low} and {high}"
        )));
    }
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(ThresholdError::Input(format!(
            "the tolerance must be finite and > 0, got {tolerance}"
        )));
    }
    let mut runs = Vec::new();
    let mut go = |ratio: f64, runs: &mut Vec<KickOutcome>| -> Result<bool, ThresholdError> {
        let o = run(ratio)?;
        let survived = o.survived;
        runs.push(o);
        Ok(survived)
    };
    if !go(high, &mut runs)? {
        return Ok(Bracket {
            dies: Some(high),
            survives: None,
            runs,
        });
    }
    if go(low, &mut runs)? {
        return Ok(Bracket {
            dies: None,
            survives: Some(low),
            runs,
        });
    }
    let (mut lo, mut hi) = (low, high);
    while hi - lo > tolerance {
        let mid = 0.5 * (lo + hi);
        if go(mid, &mut runs)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(Bracket {
        dies: Some(lo),
        survives: Some(hi),
        runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A kick run's outcome at `shields_ratio`, nothing else set.
    fn stand_in(shields_ratio: f64, survived: bool) -> Result<KickOutcome, ThresholdError> {
        Ok(KickOutcome {
            shields_ratio,
            survived,
            ..KickOutcome::default()
        })
    }

    #[test]
    fn bisect_reports_a_threshold_outside_the_bracket_and_refuses_a_bad_one() {
        let above = bisect(0.5, 0.8, 0.01, |r| stand_in(r, r >= 0.9)).unwrap();
        assert_eq!(
            (above.dies, above.survives, above.runs.len()),
            (Some(0.8), None, 1)
        );
        let below = bisect(0.5, 0.8, 0.01, |r| stand_in(r, r >= 0.2)).unwrap();
        assert_eq!(
            (below.dies, below.survives, below.runs.len()),
            (None, Some(0.5), 2)
        );
        let never = |r| stand_in(r, true);
        assert!(bisect(0.8, 0.5, 0.01, never).is_err());
        assert!(bisect(0.5, 0.8, 0.0, never).is_err());
        assert!(bisect(f64::NAN, 0.8, 0.01, never).is_err());
    }

    #[test]
    fn kick_run_refuses_bad_parameters_before_running() {
        let scene = SceneConfig::small(10.0, 5.0, 3.0);
        let bed = Bed {
            position: Vec::new(),
            radius: Vec::new(),
            status: None,
            settled: true,
            settling_time: 0.0,
            state: None,
        };
        let short = KickTest {
            horizon: 0.1,
            ..KickTest::default()
        };
        assert!(matches!(
            kick_run(&scene, &bed, 1, 1.0, &short),
            Err(ThresholdError::Input(_))
        ));
        let ok = KickTest::default();
        assert!(matches!(
            kick_run(&scene, &bed, 1, f64::NAN, &ok),
            Err(ThresholdError::Input(_))
        ));
    }

    /// The N4/N8 box family (≈ 160 grains) with the mean wind alone, and
    /// its cached bed of seed 1.
    fn small_box_without_tracers() -> (SceneConfig, Bed) {
        let scene = SceneConfig {
            dissipation: 0.0,
            ..SceneConfig::small(10.0, 5.0, 3.0)
        };
        let cache = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../target"))
            .join("saltation-test-beds");
        let (bed, _) = crate::bed::settled_bed(&scene, 1, &cache).unwrap();
        (scene, bed)
    }

    #[test]
    fn a_kick_dies_far_below_the_threshold_and_survives_far_above_it() {
        let (scene, bed) = small_box_without_tracers();
        let test = KickTest {
            horizon: 0.25,
            ..KickTest::default()
        };
        let low = kick_run(&scene, &bed, 1, 0.3, &test).unwrap();
        assert!(!low.survived, "{low:?}");
        assert!(
            low.time < test.horizon && low.airborne_end == 0.0,
            "{low:?}"
        );
        assert!(
            low.last_airborne >= test.kick_duration,
            "the fed grains flew: {low:?}"
        );
        let high = kick_run(&scene, &bed, 1, 6.0, &test).unwrap();
        eprintln!("θ/θc 0.3: {low:?}\nθ/θc 6: {high:?}");
        assert!(high.survived, "{high:?}");
        assert!((high.time - test.horizon).abs() < 1e-9, "{high:?}");
        assert!(high.airborne_end > 0.0 && high.flux_end > 0.0, "{high:?}");
    }

    #[test]
    fn ramp_test_refuses_a_ramp_that_does_not_go_down_and_places_its_schedule() {
        let up = RampTest {
            start: 0.5,
            end: 0.9,
            ..RampTest::default()
        };
        assert!(matches!(up.schedule(), Err(ThresholdError::Input(_))));
        let flat = RampTest {
            rate: 0.0,
            ..RampTest::default()
        };
        assert!(matches!(flat.schedule(), Err(ThresholdError::Input(_))));
        let t = RampTest::default();
        let s = t.schedule().unwrap();
        // kick 0.05 s + hold 0.5 s at 1.2, then 0.1 per second down to 0.3
        assert!((t.ramp_start() - 0.55).abs() < 1e-12);
        assert!((t.ramp_end() - 9.55).abs() < 1e-9);
        assert!((s.value(0.3) - 1.2).abs() < 1e-12);
        assert!((s.value(1.55) - 1.1).abs() < 1e-12);
        assert!((s.value(20.0) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn transport_on_a_fast_ramp_down_ceases_between_its_ends_with_less_flux_near_the_end() {
        // The N4/N8 box family (≈ 160 grains), the mean wind alone: a kick
        // survives at 6 θc (test above); the ramp ends in still air, where
        // nothing keeps a grain flying (transport can outlast a fast ramp
        // to 0.3 θc by more than 0.2 s in this box, and the grains of a
        // strong one bounce for 0.27 s in still air).
        let (scene, bed) = small_box_without_tracers();
        let test = RampTest {
            start: 3.0,
            hold: 0.3,
            rate: 30.0,
            end: 0.0,
            bin: 0.5,
            kick: KickTest::default(),
        };
        let o = ramp_run(&scene, &bed, 1, &test).unwrap();
        eprintln!("{o:?}");
        assert!(
            !o.died_before_ramp && o.airborne_at_ramp_start > 0.0,
            "{o:?}"
        );
        let c = o
            .cessation
            .expect("the transport dies by the end of the ramp");
        assert!((0.0..3.0).contains(&c), "{o:?}");
        assert!(o.last_airborne > test.ramp_start(), "{o:?}");
        // the profile runs from the top of the ramp down, and the flux at
        // its top exceeds the flux of its last bin
        let (top, last) = (&o.profile[0], &o.profile[o.profile.len() - 1]);
        assert!((top.shields_ratio - 3.0).abs() < 0.26, "{o:?}");
        assert!(
            top.flux > last.flux && top.airborne > last.airborne,
            "{o:?}"
        );
        assert!(
            o.profile
                .windows(2)
                .all(|w| w[0].shields_ratio > w[1].shields_ratio)
        );
    }
}
