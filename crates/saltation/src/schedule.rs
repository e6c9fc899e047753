//! Schedules: a control value (θ/θc, the feed rate, …) as a function of time,
//! made of holds, steps and linear ramps.
//!
//! A schedule is a list of knots `(t, v)` sorted by time. Between two knots the
//! value is interpolated linearly; two knots at the same time make a step (the
//! later knot wins from that instant on). Before the first knot the value is the
//! first knot's, after the last knot the last knot's.
//!
//! ```
//! use saltation::Schedule;
//!
//! // θ/θc = 1.02, dropped to 0.94 at t = 5 s, raised back to 1.0 at t = 10 s
//! // (the paper's Fig. 5), then ramped down to 0.7 between 12 s and 20 s.
//! let s = Schedule::constant(1.02)
//!     .step(5.0, 0.94)
//!     .unwrap()
//!     .step(10.0, 1.0)
//!     .unwrap()
//!     .ramp(12.0, 20.0, 0.7)
//!     .unwrap();
//! assert_eq!(s.value(4.9), 1.02);
//! assert_eq!(s.value(5.0), 0.94);
//! assert_eq!(s.value(11.0), 1.0);
//! assert!((s.value(16.0) - 0.85).abs() < 1e-12);
//! assert_eq!(s.value(30.0), 0.7);
//!
//! // The same from the command-line syntax `t:v,t:v,...`.
//! let p: Schedule = "0:1.02,5:1.02,5:0.94".parse().unwrap();
//! assert_eq!(p.value(6.0), 0.94);
//! ```

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Why a schedule was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScheduleError {
    /// A time or a value is not finite.
    #[error("schedule knot ({time}, {value}) is not finite")]
    NotFinite {
        /// The knot's time.
        time: f64,
        /// The knot's value.
        value: f64,
    },
    /// Knots must come in non-decreasing time order.
    #[error("schedule knot at t = {time} s comes before the previous knot at t = {previous} s")]
    OutOfOrder {
        /// The offending knot's time.
        time: f64,
        /// The previous knot's time.
        previous: f64,
    },
    /// A schedule needs at least one knot.
    #[error("a schedule needs at least one knot")]
    Empty,
    /// The text form could not be parsed.
    #[error("cannot parse schedule {text:?}: expected `t:v[,t:v...]` (seconds:value)")]
    Syntax {
        /// The text given.
        text: String,
    },
}

/// A piecewise-linear control value of time (see the module documentation).
///
/// In JSON it is `{"knots": [[t, v], ...]}`, read through
/// [`Schedule::from_knots`], so a file with no knots, knots out of time
/// order or an unknown key is an error, not a schedule:
///
/// ```
/// use saltation::Schedule;
///
/// let s: Schedule = serde_json::from_str(r#"{"knots": [[0, 1.02], [2, 0.94]]}"#).unwrap();
/// assert_eq!(s.value(1.0), 0.98);
/// assert!(serde_json::from_str::<Schedule>(r#"{"knots": []}"#).is_err());
/// assert!(serde_json::from_str::<Schedule>(r#"{"knots": [[1, 1.0], [0, 2.0]]}"#).is_err());
/// assert!(serde_json::from_str::<Schedule>(r#"{"knot": [[0, 1.0]]}"#).is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Knots")]
pub struct Schedule {
    knots: Vec<(f64, f64)>,
}

/// The JSON form of a [`Schedule`], checked by [`Schedule::from_knots`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Knots {
    knots: Vec<(f64, f64)>,
}

impl TryFrom<Knots> for Schedule {
    type Error = ScheduleError;
    fn try_from(k: Knots) -> Result<Self, ScheduleError> {
        Schedule::from_knots(k.knots)
    }
}

impl Schedule {
    /// A schedule that holds `value` forever.
    pub fn constant(value: f64) -> Self {
        Schedule {
            knots: vec![(0.0, value)],
        }
    }

    /// A schedule from explicit knots `(time [s], value)`, in non-decreasing
    /// time order.
    pub fn from_knots(knots: Vec<(f64, f64)>) -> Result<Self, ScheduleError> {
        if knots.is_empty() {
            return Err(ScheduleError::Empty);
        }
        for (i, &(t, v)) in knots.iter().enumerate() {
            if !t.is_finite() || !v.is_finite() {
                return Err(ScheduleError::NotFinite { time: t, value: v });
            }
            if i > 0 && t < knots[i - 1].0 {
                return Err(ScheduleError::OutOfOrder {
                    time: t,
                    previous: knots[i - 1].0,
                });
            }
        }
        Ok(Schedule { knots })
    }

    /// Holds the current last value until `time`, then jumps to `value`.
    pub fn step(self, time: f64, value: f64) -> Result<Self, ScheduleError> {
        let last = self.last_value();
        let mut knots = self.knots;
        knots.push((time, last));
        knots.push((time, value));
        Schedule::from_knots(knots)
    }

    /// Holds the current last value until `start`, then moves linearly to
    /// `value` at `end`.
    pub fn ramp(self, start: f64, end: f64, value: f64) -> Result<Self, ScheduleError> {
        let last = self.last_value();
        let mut knots = self.knots;
        knots.push((start, last));
        knots.push((end, value));
        Schedule::from_knots(knots)
    }

    /// The knots `(time, value)`.
    pub fn knots(&self) -> &[(f64, f64)] {
        &self.knots
    }

    /// The value at time `t` (seconds).
    pub fn value(&self, t: f64) -> f64 {
        let k = &self.knots;
        // Index of the last knot with time <= t (steps: the later knot wins).
        let i = k.partition_point(|&(tk, _)| tk <= t);
        if i == 0 {
            return k[0].1;
        }
        if i == k.len() {
            return k[k.len() - 1].1;
        }
        let (t0, v0) = k[i - 1];
        let (t1, v1) = k[i];
        let span = t1 - t0;
        if span <= 0.0 {
            return v1;
        }
        v0 + (v1 - v0) * ((t - t0) / span)
    }

    /// The smallest and largest value the schedule takes.
    pub fn range(&self) -> (f64, f64) {
        self.knots
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, v)| {
                (lo.min(v), hi.max(v))
            })
    }

    /// Whether the schedule holds one value for all times.
    pub fn is_constant(&self) -> bool {
        let (lo, hi) = self.range();
        hi - lo <= 0.0
    }

    fn last_value(&self) -> f64 {
        self.knots.last().map_or(0.0, |k| k.1)
    }
}

impl fmt::Display for Schedule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, (t, v)) in self.knots.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            write!(f, "{t}:{v}")?;
        }
        Ok(())
    }
}

impl FromStr for Schedule {
    type Err = ScheduleError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let syntax = || ScheduleError::Syntax { text: s.to_owned() };
        let mut knots = Vec::new();
        for part in s.split(',') {
            let (t, v) = part.trim().split_once(':').ok_or_else(syntax)?;
            let t: f64 = t.trim().parse().map_err(|_| syntax())?;
            let v: f64 = v.trim().parse().map_err(|_| syntax())?;
            knots.push((t, v));
        }
        Schedule::from_knots(knots)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn constant_schedule_holds_its_value() {
        let s = Schedule::constant(0.5);
        assert_relative_eq!(s.value(-1.0), 0.5);
        assert_relative_eq!(s.value(1e9), 0.5);
        assert!(s.is_constant());
    }

    #[test]
    fn step_takes_the_new_value_at_the_step_instant() {
        let s = Schedule::constant(1.0).step(2.0, 3.0).unwrap();
        assert_relative_eq!(s.value(1.999_999), 1.0);
        assert_relative_eq!(s.value(2.0), 3.0);
        assert_relative_eq!(s.value(5.0), 3.0);
        assert!(!s.is_constant());
    }

    #[test]
    fn ramp_interpolates_linearly() {
        let s = Schedule::constant(1.0).ramp(1.0, 3.0, 0.0).unwrap();
        assert_relative_eq!(s.value(0.5), 1.0);
        assert_relative_eq!(s.value(2.0), 0.5);
        assert_relative_eq!(s.value(2.5), 0.25);
        assert_relative_eq!(s.value(4.0), 0.0);
    }

    #[test]
    fn out_of_order_and_non_finite_knots_are_rejected() {
        assert!(matches!(
            Schedule::from_knots(vec![(1.0, 0.0), (0.5, 1.0)]),
            Err(ScheduleError::OutOfOrder { .. })
        ));
        assert!(matches!(
            Schedule::from_knots(vec![(0.0, f64::NAN)]),
            Err(ScheduleError::NotFinite { .. })
        ));
        assert!(matches!(
            Schedule::from_knots(vec![]),
            Err(ScheduleError::Empty)
        ));
    }

    #[test]
    fn text_form_round_trips_and_rejects_garbage() {
        let s: Schedule = "0:1.02, 5:1.02, 5:0.94".parse().unwrap();
        let back: Schedule = s.to_string().parse().unwrap();
        assert_eq!(s, back);
        assert!("1.0".parse::<Schedule>().is_err());
        assert!("a:b".parse::<Schedule>().is_err());
        assert!("1:nan".parse::<Schedule>().is_err());
    }
}
