//! The typed errors of this crate.

/// Everything that can go wrong when building or driving a wind profile.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum WindError {
    /// A quantity that must be strictly positive and finite was not.
    #[error("{name} must be positive and finite, got {value}")]
    NotPositive {
        /// Which input.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A quantity that must be finite (and, where stated, non-negative) was not.
    #[error("{name} must be finite (and non-negative where stated), got {value}")]
    NotFinite {
        /// Which input.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The relaxation factor must lie in (0, 1].
    #[error("relaxation factor must lie in (0, 1], got {0}")]
    BadRelaxation(f64),
    /// A fraction parameter (bed-height rule) must lie in (0, 1).
    #[error("{name} must lie in (0, 1), got {value}")]
    BadFraction {
        /// Which input.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The feedback window must hold at least one step.
    #[error("the feedback window must hold at least one step")]
    EmptyWindow,
    /// The vertical grid must have at least one cell.
    #[error("the vertical grid must have at least one cell")]
    EmptyGrid,
    /// The grain is not denser than the air, so it does not settle.
    #[error("grain density {grain} must exceed the air density {air} for the grain to settle")]
    GrainNotDenser {
        /// Grain density (kg/m³).
        grain: f64,
        /// Air density (kg/m³).
        air: f64,
    },
    /// A binning buffer was built for a different grid than the profile it is given to.
    #[error("the binning buffer was built for a different grid")]
    GridMismatch,
    /// A force or volume is too large for the fixed-point accumulator.
    #[error("{name} {value} exceeds the accumulator range (|value| <= {limit})")]
    OutOfRange {
        /// Which input.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The largest magnitude accepted.
        limit: f64,
    },
    /// `update` was called before any step of the window was recorded.
    #[error("no DEM step was recorded in the feedback window")]
    NoStepsRecorded,
    /// The settling-speed solver could not bracket a root (the drag law is not monotone).
    #[error("the settling-speed solver found no root: the drag law's Cd·Re·Re is not increasing")]
    NoSettlingSpeed,
}

pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, WindError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(WindError::NotPositive { name, value })
    }
}

pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, WindError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(WindError::NotFinite { name, value })
    }
}

pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, WindError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(WindError::NotFinite { name, value })
    }
}
