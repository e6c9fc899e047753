//! Power-law fitting after Clauset, Shalizi & Newman (2009, SIAM Review 51:661).
//!
//! Continuous and exact discrete maximum-likelihood fits, xmin selection by
//! the Kolmogorov–Smirnov distance, bootstrap goodness of fit, and
//! likelihood-ratio tests against alternative heavy-tailed distributions.
//! Depends on no other crate of this workspace: it works on any data.
//!
//! ```
//! use saltation_powerlaw::{fit, FitOptions};
//! // A deterministic continuous power law with alpha = 2.5 and xmin = 1:
//! // the quantiles x_i = (1 - u_i)^(-1/(alpha - 1)).
//! let sample: Vec<f64> = (0..2000)
//!     .map(|i| (1.0 - (i as f64 + 0.5) / 2000.0).powf(-1.0 / 1.5))
//!     .collect();
//! let f = fit(&sample, &FitOptions::continuous()).unwrap();
//! assert!((f.dist.alpha - 2.5).abs() < 0.05);
//! ```
//!
//! # What is here
//!
//! * [`fit`] / [`Fitter::fit`]: continuous MLE (closed form) or exact discrete
//!   MLE (log Hurwitz zeta), optional upper cutoff `xmax` (doubly truncated,
//!   normalised), xmin by an exhaustive and exact KS scan over every distinct
//!   value leaving at least [`FitOptions::min_tail`] values; returns α, its
//!   standard error, xmin, ntail, the KS distance and the log-likelihood.
//! * [`KsConvention`]: the two-sided supremum (default) or the convention of
//!   Clauset's code and of the C library plfit.
//! * [`bootstrap_p`]: the semi-parametric bootstrap p-value (CSN §4.1), seeded,
//!   parallel, bit-identical for any thread count.
//! * [`PowerLaw::sample`] and [`stream`]: random draws from a fitted law
//!   (exact for the discrete law) and the per-item seeded streams.
//! * [`compare`] with [`Alternative`]: exponential, stretched exponential,
//!   lognormal and power law with cutoff on the same tail (continuous or
//!   discrete), with Vuong's test and the nested test, fitted within
//!   documented data-scaled [`Bounds`] ([`compare_with`], [`CompareOptions`];
//!   [`Comparison::at_bound`] flags a degenerate fit), and
//!   [`Comparison::sample`] to draw from the fitted alternative.
//! * [`censored::fit_censored`]: the continuous law above a given xmin fitted
//!   to values seen whole and right-censored ones (waits still running at a
//!   record's end), closed form; with [`censored::fit_censored_scan`] (xmin
//!   by the KS distance to the Kaplan–Meier curve),
//!   [`censored::bootstrap_censored_p`] (its p-value, the censoring drawn
//!   too) and [`censored::compare_censored`] (the alternatives fitted with
//!   the censored values).
//! * [`memoryless::record_waits`]: the waits of onsets in a finite record as
//!   a burst detector counts them (between onsets; the last silence
//!   censored), and [`memoryless::exponential_null`]: the Monte Carlo
//!   p-value of the censored comparison with the exponential under
//!   memoryless onsets at each record's rate or one pooled rate.
//! * [`survival::Survival`]: the Kaplan–Meier estimate of P(X > x) from
//!   values seen whole and right-censored ones, with Greenwood errors.
//! * [`plot`]: data for log-binned densities, CCDFs and fitted lines.
//!
//! # Exponent conventions
//!
//! Every exponent this crate reports is the **density** exponent α of
//! `p(x) ∝ x^-α` (for the discrete law, the mass `P(X = k) ∝ k^-α`). Published
//! exponents often mean something else; convert before comparing:
//!
//! * the CCDF (survival function) `P(X >= x) ∝ x^(1-α)` has log-log slope
//!   `1 - α` (so a "CCDF slope of -0.7" means α = 1.7);
//! * a histogram with **logarithmic bins** counts `N(bin) ∝ x^(1-α)` per bin
//!   (the bin width grows with x), so its raw count slope is also `1 - α`;
//!   divided by the bin width (a density, as [`plot::log_binned_density`]
//!   returns) the slope is `-α`;
//! * a histogram with linear bins has slope `-α`;
//! * a rank-frequency (Zipf) plot `x(rank) ∝ rank^(-1/(α-1))` has slope `-1/(α-1)`.
//!
//! An exponent α <= 1 only makes sense with an upper cutoff `xmax`
//! ([`FitOptions::with_xmax`]): without it the law cannot be normalised.

mod bootstrap;
pub mod censored;
mod compare;
mod error;
mod fit;
pub mod memoryless;
pub mod plot;
mod special;
pub mod survival;

pub use bootstrap::{Bootstrap, BootstrapOptions, bootstrap_p, stream};
pub use compare::{Alternative, Bounds, CompareOptions, Comparison, compare, compare_with};
pub use error::FitError;
pub use fit::{Fit, FitOptions, Fitter, KsConvention, Law, PowerLaw, fit};
