//! Typed errors of the crate.

use thiserror::Error;

/// Everything that can go wrong when building a model or stepping tracers.
///
/// No function of this crate panics or returns NaN on bad input: it returns
/// one of these instead.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TurbulenceError {
    /// An input that must be a finite, strictly positive number was not.
    #[error("{name} must be finite and strictly positive, got {value}")]
    NotPositive {
        /// Which input.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// An input that must be finite and non-negative was not.
    #[error("{name} must be finite and non-negative, got {value}")]
    Negative {
        /// Which input.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The σ_χ² law evaluated to a negative variance (very low Reynolds
    /// number); give σ_χ² explicitly with [`crate::SigmaChi2Law::Fixed`].
    #[error(
        "the sigma_chi^2 law gives {value} < 0 at T_L/tau_eta = {ratio}; use SigmaChi2Law::Fixed"
    )]
    SigmaChi2Negative {
        /// The negative variance the law gave.
        value: f64,
        /// T_L*/τ_η at which it was evaluated.
        ratio: f64,
    },
    /// A derived scale overflowed, underflowed or lost its ordering: the
    /// inputs are outside the range that f64 can represent for this model
    /// (e.g. ⟨ε⟩ = 1e300 m²/s³).
    #[error(
        "derived {name} = {value} is not a finite positive number: the inputs are out of range"
    )]
    DerivedOutOfRange {
        /// Which derived quantity.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A time step was negative, NaN or infinite.
    #[error("time step must be finite and non-negative, got {0}")]
    InvalidStep(f64),
    /// A tracer index was out of range.
    #[error("tracer index {index} out of range for a batch of {len} tracers")]
    IndexOutOfRange {
        /// The offending index.
        index: usize,
        /// The batch size.
        len: usize,
    },
    /// An index list was not strictly increasing.
    #[error("tracer indices must be strictly increasing, got {previous} then {next}")]
    IndicesNotIncreasing {
        /// The earlier index.
        previous: usize,
        /// The index that follows it.
        next: usize,
    },
    /// An output slice had the wrong length.
    #[error("slice length mismatch: expected {expected}, got {got}")]
    LengthMismatch {
        /// Required length.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// An interpolation time lay outside the current tracer interval.
    #[error("time {time} lies outside the current tracer interval [{start}, {end}]")]
    TimeOutsideInterval {
        /// The requested time.
        time: f64,
        /// Start of the interval.
        start: f64,
        /// End of the interval.
        end: f64,
    },
}

/// Returns `Ok(value)` when it is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, TurbulenceError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(TurbulenceError::NotPositive { name, value })
    }
}

/// Returns `Ok(value)` when it is finite and non-negative.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, TurbulenceError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(TurbulenceError::Negative { name, value })
    }
}

/// Returns `Ok(value)` when a derived quantity is a finite, positive, normal number.
pub(crate) fn derived(name: &'static str, value: f64) -> Result<f64, TurbulenceError> {
    if value.is_normal() && value > 0.0 {
        Ok(value)
    } else {
        Err(TurbulenceError::DerivedOutOfRange { name, value })
    }
}
