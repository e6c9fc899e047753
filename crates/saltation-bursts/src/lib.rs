//! Burst (avalanche) detection for any time series, after the video
//! detector of Carneiro, Rasmussen & Herrmann (2015).
//!
//! Activity definitions (level, hysteresis, increment), merging of active
//! stretches across short quiet gaps, burst sizes, durations and waiting
//! times on exact integer ticks, segments, censoring, a streaming detector,
//! and a video front end. Depends on no other crate of this workspace.
//!
//! # Pipeline
//! A [`Detector`] (streaming: push samples or chunks, closed bursts go to a
//! [`Sink`] as soon as they are known to be closed) runs three stages per
//! sample: placing it in time ([`Clock`], [`MissingPolicy`]), deciding
//! whether it is active ([`Activity`]: level, hysteresis, the paper's
//! increment rule; strict or not via [`Comparison`]), and merging active
//! samples into bursts ([`Merge`], quiet-duration or inter-onset
//! [`GapConvention`], optional lockout, minimum duration and size). Batch
//! [`detect`] is that same detector run over the whole input, so batch and
//! streaming cannot disagree. The video front end is in [`video`], ⟨S⟩(T)
//! and shape collapse in [`crackling`], a test of whether the burst rate
//! changes over a record in [`trend`]; the silences at the records' ends
//! (censored waits, [`Detection::censored_quiet_times`]) are the input,
//! beside the completed waits, of a survival estimate of the waiting
//! times (`saltation-powerlaw`'s Kaplan–Meier).
//!
//! # Time
//! Every time is an integer number of ticks of [`Config::time_base`]
//! seconds (a [`Rational`]), so that "more than 3 s" at 29.97 fps
//! (tick = 1001/30000 s) is decided exactly. A sample occupies the interval
//! `[t_k, t_{k+1})`; a burst runs from its first active sample's time to
//! the end of its last active sample's interval.
//!
//! # Censoring
//! A burst is left-censored when it is active at the first sample of its
//! segment *or* the quiet time since the segment start does not exceed the
//! merge gap (an earlier, unseen burst could have merged with it);
//! right-censored symmetrically at the segment end. With no merge gap this
//! reduces to "active at the first/last sample".
//!
//! # Degenerate input
//! Batch [`detect`] on a series without a single sample is
//! [`BurstError::EmptySeries`]. A constant series gives no burst under the
//! increment rule, and under a level rule either none (below θ) or one
//! burst censored on both sides (above θ). An all-NaN series is an error
//! under [`MissingPolicy::Error`], gives no burst and no segment under
//! `SplitSegment`, and no burst in one all-missing segment under
//! `TreatAsInactive`.
//!
//! ```
//! use saltation_bursts::{detect_series, Config, Rational};
//! // The paper's detector at 30 fps: three frames of activity.
//! let cfg = Config::carneiro2015(Rational::new(1, 30).unwrap());
//! let n = [0.0, 0.0, 500.0, 510.0, 505.0, 0.0, 0.0];
//! let d = detect_series(&cfg, &n).unwrap();
//! assert_eq!(d.bursts.len(), 1);
//! assert_eq!((d.bursts[0].first_sample, d.bursts[0].last_sample), (2, 4));
//! ```

mod config;
pub mod crackling;
mod detector;
mod error;
mod time;
pub mod trend;
pub mod video;

pub use config::{
    Activity, Attribution, Baseline, CensoredPolicy, Clock, Comparison, Config, GapConvention,
    Merge, MissingPolicy,
};
pub use detector::{
    Burst, Detection, Detector, QuietExposure, Segment, SegmentSummary, Sink, Times, Wait, detect,
    detect_series,
};
pub use error::BurstError;
pub use time::Rational;
