//! The dynamic (cessation) threshold θd of a scene: the lowest θ/θc at which
//! transport, once started, keeps itself going by rebound and splash
//! (saltation_physics.md §10, targets P3 and P4; docs/validation.md, `### The
//! model's dynamic threshold`).
//!
//! A **kick run** ([`kick_run`]) holds θ/θc constant, starts transport by
//! feeding grains for a moment ([`KickTest::kick_rate`] for
//! [`KickTest::kick_duration`]) and then leaves it to itself. The kick's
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
//! * one θ/θc per run, held from the start: the tunnel's ramp-down runs
//!   (P3's "from ramp-down runs") see a θ that falls while the transport
//!   adapts, so they need not give the same value (not compared here).
//!
//! ```
//! use saltation::threshold::{bisect, KickOutcome};
//!
//! // A stand-in for kick runs: transport survives from θ/θc = 0.913 on.
//! let run = |ratio: f64| Ok(KickOutcome::stand_in(ratio, ratio >= 0.913));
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

/// What one kick run did.
#[derive(Debug, Clone, PartialEq, Serialize)]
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

impl KickOutcome {
    /// An outcome with only `shields_ratio` and `survived` set, for tests
    /// and examples of [`bisect`].
    pub fn stand_in(shields_ratio: f64, survived: bool) -> Self {
        KickOutcome {
            shields_ratio,
            survived,
            time: 0.0,
            last_airborne: 0.0,
            airborne_end: 0.0,
            flux_end: 0.0,
            airborne_mean: 0.0,
            wall_s: 0.0,
            particle_steps: 0,
        }
    }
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
    let mut sim = Simulation::new(scene.clone(), bed, seed)?;
    let steps = scene.steps_in(test.horizon);
    let every = scene.steps_in(scene.sample_interval);
    let kick_end = test.kick_duration;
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
        if t >= kick_end + test.quiet && t - last_airborne.max(kick_end) >= test.quiet {
            extinct = true;
            break;
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    sim.finish_observers();
    let time = sim.time();
    let series = &sim.observers().series;
    let end = time - test.quiet;
    Ok(KickOutcome {
        shields_ratio,
        survived: !extinct,
        time,
        last_airborne,
        airborne_end: series.mean_airborne(end).unwrap_or(0.0),
        flux_end: series.mean_flux(end).unwrap_or(0.0),
        airborne_mean: series.mean_airborne(kick_end).unwrap_or(0.0),
        wall_s,
        particle_steps: sim.particle_steps(),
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

    #[test]
    fn bisect_reports_a_threshold_outside_the_bracket_and_refuses_a_bad_one() {
        let above = bisect(0.5, 0.8, 0.01, |r| Ok(KickOutcome::stand_in(r, r >= 0.9))).unwrap();
        assert_eq!(
            (above.dies, above.survives, above.runs.len()),
            (Some(0.8), None, 1)
        );
        let below = bisect(0.5, 0.8, 0.01, |r| Ok(KickOutcome::stand_in(r, r >= 0.2))).unwrap();
        assert_eq!(
            (below.dies, below.survives, below.runs.len()),
            (None, Some(0.5), 2)
        );
        let never = |r| Ok(KickOutcome::stand_in(r, true));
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

    #[test]
    fn a_kick_dies_far_below_the_threshold_and_survives_far_above_it() {
        // The N4/N8 box family (≈ 160 grains), the mean wind alone.
        let scene = SceneConfig {
            dissipation: 0.0,
            ..SceneConfig::small(10.0, 5.0, 3.0)
        };
        let cache = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../target"))
            .join("saltation-test-beds");
        let (bed, _) = crate::bed::settled_bed(&scene, 1, &cache).unwrap();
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
}
