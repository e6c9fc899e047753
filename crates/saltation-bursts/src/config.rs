//! What a detector is asked to do: clock, activity rule, merging, filters.

use crate::{BurstError, Rational};

/// A comparison of a value against a level. Strict `>` is the default
/// everywhere (MATLAB `im2bw` semantics; the paper's "more than").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Comparison {
    /// `value > level`.
    #[default]
    Greater,
    /// `value >= level`.
    GreaterOrEqual,
}

impl Comparison {
    /// Applies the comparison. NaN never passes.
    #[inline]
    pub fn holds(self, value: f64, level: f64) -> bool {
        match self {
            Comparison::Greater => value > level,
            Comparison::GreaterOrEqual => value >= level,
        }
    }
}

/// Which frame an increment `|x_k − x_{k−1}| > θ` marks active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Attribution {
    /// The frame with the larger value: `k` for a rise, `k − 1` for a fall
    /// (the recommended reading of the paper; a lone spike marks only the
    /// spike). A zero jump (possible only with θ = 0 and `>=`) marks `k`.
    #[default]
    HighSide,
    /// Always frame `k`.
    Later,
    /// Always frame `k − 1`.
    Earlier,
    /// Both frames.
    Both,
}

/// The per-sample activity rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Activity {
    /// Active when `x > threshold` (or `>=`).
    Level {
        /// The level θ.
        threshold: f64,
        /// Strict or not.
        comparison: Comparison,
    },
    /// Schmitt trigger: becomes active when `x > high`, stays active while
    /// `x > low` (each comparison configurable); `low <= high`.
    Hysteresis {
        /// Entry level.
        high: f64,
        /// Exit level.
        low: f64,
        /// Comparison for entering.
        enter: Comparison,
        /// Comparison for staying active.
        stay: Comparison,
    },
    /// The paper's rule: a jump `|x_k − x_{k−1}| > threshold` marks a frame
    /// (see [`Attribution`]). Jumps across a missing value or a timestamp
    /// hole are not evaluated. `threshold >= 0`.
    Increment {
        /// The increment θ_Δ (the paper: 30 white pixels).
        threshold: f64,
        /// Strict or not.
        comparison: Comparison,
        /// Which frame a jump marks.
        attribution: Attribution,
    },
}

impl Activity {
    /// `Level` with strict `>`.
    pub fn level(threshold: f64) -> Activity {
        Activity::Level {
            threshold,
            comparison: Comparison::Greater,
        }
    }

    /// `Hysteresis` with strict `>` on both levels.
    pub fn hysteresis(high: f64, low: f64) -> Activity {
        Activity::Hysteresis {
            high,
            low,
            enter: Comparison::Greater,
            stay: Comparison::Greater,
        }
    }

    /// `Increment` with strict `>` and high-side attribution.
    pub fn increment(threshold: f64) -> Activity {
        Activity::Increment {
            threshold,
            comparison: Comparison::Greater,
            attribution: Attribution::HighSide,
        }
    }

    /// Level rule at the mean of the finite values of `values` (the wind
    /// events of the paper: "wind velocity larger than the average"), strict
    /// `>`. Errors when no value is finite. Crossings of a noisy signal at
    /// its mean are dominated by sampling-scale flicker: expect many
    /// one-sample events on white noise, and consider hysteresis or a
    /// minimum duration.
    ///
    /// ```
    /// use saltation_bursts::Activity;
    /// let a = Activity::level_at_mean(&[1.0, 3.0, f64::NAN]).unwrap();
    /// assert_eq!(a, Activity::level(2.0));
    /// ```
    pub fn level_at_mean(values: &[f64]) -> Result<Activity, BurstError> {
        let (sum, n) = values
            .iter()
            .filter(|v| v.is_finite())
            .fold((0.0, 0usize), |(s, n), &v| (s + v, n + 1));
        if n == 0 {
            return Err(BurstError::EmptySeries);
        }
        Ok(Activity::level(sum / n as f64))
    }

    fn validate(&self) -> Result<(), BurstError> {
        let finite = |what, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(BurstError::NonFinite { what, value: v })
            }
        };
        match *self {
            Activity::Level { threshold, .. } => finite("level threshold", threshold),
            Activity::Hysteresis { high, low, .. } => {
                finite("hysteresis high level", high)?;
                finite("hysteresis low level", low)?;
                if low > high {
                    return Err(BurstError::HysteresisOrder { low, high });
                }
                Ok(())
            }
            Activity::Increment { threshold, .. } => {
                finite("increment threshold", threshold)?;
                if threshold < 0.0 {
                    return Err(BurstError::OutOfRange {
                        what: "increment threshold",
                        why: format!("must be >= 0, got {threshold}"),
                    });
                }
                Ok(())
            }
        }
    }

    /// The level a `Baseline::Threshold` subtracts: θ, or the exit level of
    /// hysteresis; `None` for the increment rule.
    fn baseline_level(&self) -> Option<f64> {
        match *self {
            Activity::Level { threshold, .. } => Some(threshold),
            Activity::Hysteresis { low, .. } => Some(low),
            Activity::Increment { .. } => None,
        }
    }
}

/// How samples are placed in time. Times are integer ticks of
/// [`Config::time_base`] seconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// Sample `k` of the stream sits at `t0 + k·step` ticks and occupies
    /// `[t, t + step)`.
    Uniform {
        /// Ticks between samples (> 0).
        step: u64,
    },
    /// Explicit, strictly increasing timestamps. Sample `k` occupies
    /// `[t_k, t_{k+1})`; the last one of a segment, and one followed by a
    /// hole, occupies `[t_k, t_k + nominal_period)`.
    Timestamps {
        /// The nominal sampling period, ticks (> 0).
        nominal_period: u64,
        /// An interval `t_{k+1} − t_k` longer than this is a hole (dropped
        /// frames), handled by the [`MissingPolicy`]; `None`: no holes.
        max_interval: Option<u64>,
    },
}

/// How the quiet time between two active stretches is measured for merging.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GapConvention {
    /// `t_next_start − t_prev_end`, an active sample occupying `[t, t+Δt)`
    /// (on a uniform grid: the number of inactive samples × Δt). The paper's
    /// "transport stops for more than 3 s"; MiV-OS, AE hit definition time.
    #[default]
    QuietDuration,
    /// The inter-onset convention: `t_next_start − t_prev_start` of the two
    /// active samples (edgeofpy
    /// `max_iei`, Alstott `gap`): one sample longer than `QuietDuration`.
    OnsetDifference,
}

/// When two active stretches are separate bursts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Merge {
    /// The gap G, seconds. Zero: any inactive sample separates
    /// (`QuietDuration`).
    pub gap: Rational,
    /// How the quiet time is measured.
    pub convention: GapConvention,
    /// Separate iff `quiet > gap` (`Greater`, default) or `quiet >= gap`.
    pub comparison: Comparison,
}

impl Merge {
    /// No bridging: any inactive sample ends a burst.
    pub const NONE: Merge = Merge {
        gap: Rational::ZERO,
        convention: GapConvention::QuietDuration,
        comparison: Comparison::Greater,
    };

    /// Quiet-duration convention, strict: separate iff quiet time > `gap`.
    pub fn quiet_longer_than(gap: Rational) -> Merge {
        Merge {
            gap,
            convention: GapConvention::QuietDuration,
            comparison: Comparison::Greater,
        }
    }
}

/// What a NaN or infinite sample, or a timestamp hole, does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MissingPolicy {
    /// Reject it with a typed error (default).
    #[default]
    Error,
    /// End the segment there (an open burst becomes right-censored) and
    /// start a new one at the next valid sample.
    SplitSegment,
    /// The sample is inactive, contributes nothing to sizes, and increments
    /// across it are not evaluated; a hole is quiet time.
    TreatAsInactive,
}

/// What is subtracted from each sample before integrating the size.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Baseline {
    /// Size = Σ x_k Δt_k (the paper).
    #[default]
    None,
    /// Size = Σ (x_k − b) Δt_k.
    Constant(f64),
    /// Subtract the detection level (θ for `Level`, the exit level for
    /// `Hysteresis`); an error for `Increment`.
    Threshold,
}

/// What happens to bursts that touch a segment edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CensoredPolicy {
    /// Keep them, flagged (default); statistics helpers leave them out.
    #[default]
    Flag,
    /// Do not emit them.
    Drop,
}

/// Everything a detector needs. Build one with [`Config::new`] and adjust
/// the public fields.
///
/// ```
/// use saltation_bursts::{Activity, Config, Merge, Rational};
/// let mut cfg = Config::new(Rational::new(1, 30).unwrap(), Activity::increment(30.0));
/// cfg.merge = Merge::quiet_longer_than(Rational::integer(3));
/// assert!(cfg.validate().is_ok());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Seconds per tick (> 0).
    pub time_base: Rational,
    /// How samples are placed in time.
    pub clock: Clock,
    /// The activity rule.
    pub activity: Activity,
    /// Merging of active stretches.
    pub merge: Merge,
    /// NaN / hole policy.
    pub missing: MissingPolicy,
    /// Size baseline.
    pub baseline: Baseline,
    /// Bursts shorter than this (seconds) are dropped; their time becomes
    /// quiet time. Applied after merging.
    pub min_duration: Option<Rational>,
    /// Bursts with a smaller size are dropped (after merging).
    pub min_size: Option<f64>,
    /// Censored bursts: flag or drop.
    pub censored: CensoredPolicy,
    /// Dead time after a burst closes (acoustic-emission HLT, seconds):
    /// an active sample starting less than this after the end of the last
    /// closed burst of the segment neither starts nor extends a burst; such
    /// samples are counted in [`SegmentSummary::n_locked_out`](crate::SegmentSummary).
    /// Only a lockout longer than the merge gap has an effect.
    pub lockout: Option<Rational>,
    /// Keep each burst's profile (the values over its window).
    pub keep_profile: bool,
    /// The signal is known to be quiet before the first sample of the
    /// first segment (a simulation or an experiment started from rest):
    /// a burst there is a genuine onset, not left-censored, however soon
    /// after the start it comes. Default `false`: a record that begins
    /// mid-stream cannot tell whether activity came just before it.
    pub quiet_before_start: bool,
}

impl Config {
    /// A uniform grid with period `dt` seconds (one tick per sample), no
    /// merging, [`MissingPolicy::Error`], no baseline, no filters.
    pub fn new(dt: Rational, activity: Activity) -> Config {
        Config {
            time_base: dt,
            clock: Clock::Uniform { step: 1 },
            activity,
            merge: Merge::NONE,
            missing: MissingPolicy::Error,
            baseline: Baseline::None,
            min_duration: None,
            min_size: None,
            censored: CensoredPolicy::Flag,
            lockout: None,
            keep_profile: false,
            quiet_before_start: false,
        }
    }

    /// Explicit timestamps in ticks of `time_base` seconds, with the
    /// nominal period (ticks) used for the last sample of a segment.
    pub fn with_timestamps(time_base: Rational, nominal_period: u64, activity: Activity) -> Config {
        Config {
            clock: Clock::Timestamps {
                nominal_period,
                max_interval: None,
            },
            ..Config::new(time_base, activity)
        }
    }

    /// The paper's detector (Carneiro, Rasmussen & Herrmann 2015) on white
    /// pixel counts at frame period `dt`: increment `> 30`, high-side
    /// attribution, separate bursts iff transport stops for `> 3 s`
    /// (quiet-duration convention), size = Σ N_k Δt.
    pub fn carneiro2015(dt: Rational) -> Config {
        let mut c = Config::new(dt, Activity::increment(30.0));
        c.merge = Merge::quiet_longer_than(Rational::integer(3));
        c
    }

    /// Checks every parameter; [`Detector::new`](crate::Detector::new) calls it.
    pub fn validate(&self) -> Result<(), BurstError> {
        if self.time_base.is_zero() {
            return Err(BurstError::NonPositive { what: "time base" });
        }
        match self.clock {
            Clock::Uniform { step: 0 } => {
                return Err(BurstError::NonPositive {
                    what: "sample step",
                });
            }
            Clock::Timestamps {
                nominal_period: 0, ..
            } => {
                return Err(BurstError::NonPositive {
                    what: "nominal period",
                });
            }
            Clock::Timestamps {
                max_interval: Some(0),
                ..
            } => {
                return Err(BurstError::NonPositive {
                    what: "maximum interval",
                });
            }
            _ => {}
        }
        self.activity.validate()?;
        match self.baseline {
            Baseline::Constant(b) if !b.is_finite() => {
                return Err(BurstError::NonFinite {
                    what: "baseline",
                    value: b,
                });
            }
            Baseline::Threshold if self.activity.baseline_level().is_none() => {
                return Err(BurstError::OutOfRange {
                    what: "baseline",
                    why: "Baseline::Threshold needs a level or hysteresis rule".to_owned(),
                });
            }
            _ => {}
        }
        if let Some(s) = self.min_size
            && !s.is_finite()
        {
            return Err(BurstError::NonFinite {
                what: "minimum size",
                value: s,
            });
        }
        Ok(())
    }

    /// The baseline value subtracted from each sample.
    pub(crate) fn baseline_value(&self) -> f64 {
        match self.baseline {
            Baseline::None => 0.0,
            Baseline::Constant(b) => b,
            Baseline::Threshold => self.activity.baseline_level().unwrap_or(0.0),
        }
    }

    /// "separate iff q > limit" in ticks, for the merge gap.
    pub(crate) fn gap_limit(&self) -> i64 {
        match self.merge.comparison {
            Comparison::Greater => self.merge.gap.floor_ticks(self.time_base),
            Comparison::GreaterOrEqual => self.merge.gap.ceil_ticks(self.time_base) - 1,
        }
    }
}
