//! The typed errors of the crate.

/// Why a detector could not be built or a sample was rejected.
///
/// A rejected sample leaves the detector exactly as it was before the call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BurstError {
    /// A duration or time base that must be positive is zero or negative.
    #[error("{what} must be positive")]
    NonPositive {
        /// The parameter.
        what: &'static str,
    },
    /// A threshold or other real parameter is NaN or infinite.
    #[error("{what} must be finite, got {value}")]
    NonFinite {
        /// The parameter.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A real parameter is outside its allowed range.
    #[error("{what}: {why}")]
    OutOfRange {
        /// The parameter.
        what: &'static str,
        /// What is wrong.
        why: String,
    },
    /// Hysteresis with a low (exit) level above the high (entry) level.
    #[error("hysteresis low level {low} is above the high level {high}")]
    HysteresisOrder {
        /// The exit level.
        low: f64,
        /// The entry level.
        high: f64,
    },
    /// A decimal or rational number could not be parsed or does not fit.
    #[error("invalid number {text:?}: {why}")]
    BadNumber {
        /// The text.
        text: String,
        /// What is wrong.
        why: &'static str,
    },
    /// Timestamps that do not strictly increase (duplicates included).
    #[error(
        "timestamp {time} at sample {index} of segment {segment} does not exceed the previous one {previous}"
    )]
    NonMonotone {
        /// Segment number (0-based, counted by the detector).
        segment: usize,
        /// Sample index within the segment.
        index: u64,
        /// The previous timestamp, ticks.
        previous: i64,
        /// The rejected timestamp, ticks.
        time: i64,
    },
    /// A NaN or infinite sample under [`MissingPolicy::Error`](crate::MissingPolicy::Error).
    #[error("missing (non-finite) value at sample {index} of segment {segment}")]
    MissingValue {
        /// Segment number.
        segment: usize,
        /// Sample index within the segment.
        index: u64,
    },
    /// A timestamp hole longer than the allowed interval under
    /// [`MissingPolicy::Error`](crate::MissingPolicy::Error).
    #[error(
        "timestamp hole of {interval} ticks before sample {index} of segment {segment} (allowed {max_interval})"
    )]
    Hole {
        /// Segment number.
        segment: usize,
        /// Sample index within the segment of the sample after the hole.
        index: u64,
        /// The interval, ticks.
        interval: i64,
        /// The largest allowed interval, ticks.
        max_interval: u64,
    },
    /// The call does not fit the detector's clock (for example `push` on a
    /// detector that expects timestamps).
    #[error("{0}")]
    WrongClock(&'static str),
    /// Slices that must have the same length do not.
    #[error("length mismatch: {what} has {got} elements, expected {expected}")]
    LengthMismatch {
        /// What was measured.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The expected length.
        expected: usize,
    },
    /// A batch detection without a single sample.
    #[error("empty series: no samples to detect bursts in")]
    EmptySeries,
    /// A frame or mask whose length does not match the frame size.
    #[error("frame size mismatch: {what} has {got} elements, expected {expected}")]
    FrameSize {
        /// What was measured.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The expected length.
        expected: usize,
    },
    /// Reading frames from disk failed (feature `image`).
    #[error("{path}: {why}")]
    Frames {
        /// The file or folder.
        path: String,
        /// What went wrong.
        why: String,
    },
    /// Time arithmetic left the range of `i64` ticks.
    #[error("time overflow: {0}")]
    Overflow(&'static str),
}
