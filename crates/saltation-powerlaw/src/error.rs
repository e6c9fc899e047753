//! The typed errors of this crate.

/// Why a fit, a test or a draw was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// The sample has no values.
    #[error("the sample is empty")]
    EmptySample,
    /// A value is NaN or infinite.
    #[error("value {index} is not finite ({value})")]
    NonFinite {
        /// Position in the sample.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A value is zero or negative (the continuous law lives on x > 0,
    /// the discrete law on x >= 1).
    #[error("value {index} is {value}, but the {law} power law needs values {bound}")]
    NonPositive {
        /// Position in the sample.
        index: usize,
        /// The value.
        value: f64,
        /// `"continuous"` or `"discrete"`.
        law: &'static str,
        /// `"> 0"` or `">= 1"`.
        bound: &'static str,
    },
    /// A time (a wait, completed or censored) is negative.
    #[error("value {index} is {value}, but times must be >= 0")]
    Negative {
        /// Position in the sample.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A value of a sample fitted with the discrete law is not an integer.
    #[error("value {index} is {value}, not an integer, but the discrete law was asked for")]
    NotInteger {
        /// Position in the sample.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Every value of the sample (or of the tail) is the same: no exponent
    /// can be estimated.
    #[error("all {n} values of the tail are equal to {value}: no exponent can be estimated")]
    AllEqual {
        /// How many values.
        n: usize,
        /// The value they all take.
        value: f64,
    },
    /// Fewer values than the minimum tail size lie in `[xmin, xmax]`.
    #[error("only {ntail} values lie in the tail, fewer than the minimum of {min_tail}")]
    TailTooSmall {
        /// Values in the tail (the best candidate offered).
        ntail: usize,
        /// The minimum asked for.
        min_tail: usize,
    },
    /// `xmax` is not above `xmin`.
    #[error("xmax = {xmax} must be larger than xmin = {xmin}")]
    XmaxNotAboveXmin {
        /// The lower end.
        xmin: f64,
        /// The upper end.
        xmax: f64,
    },
    /// An option is out of its range; the message names it.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// A numerical solve did not reach a finite optimum; the message says which.
    #[error("no finite maximum-likelihood estimate: {0}")]
    NoEstimate(String),
}
