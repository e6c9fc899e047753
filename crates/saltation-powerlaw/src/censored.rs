//! The continuous power law fitted to a tail in which some values are
//! right-censored: known only to exceed what was seen.
//!
//! Waiting times of finite records are the usual case: each record ends in
//! a wait that was still running, and dropping those waits (the longest,
//! often) makes a fitted tail too steep. With `d` values seen whole,
//! `x_i ≥ xmin`, and censored values `c_k ≥ xmin`, the likelihood of
//! `p(x) = (α − 1)/xmin · (x/xmin)^−α` is
//! `Π p(x_i) · Π S(c_k)` with `S(c) = (c/xmin)^(1−α)`, and its maximum has a
//! closed form (the censored analogue of CSN eq. 3.1):
//!
//! `α̂ = 1 + d / (Σ ln(x_i/xmin) + Σ ln(c_k/xmin))`,
//!
//! with standard error `(α̂ − 1)/√d` from the Fisher information: a
//! censored value adds to the exposure, not to the count. A censored value
//! below `xmin` says nothing about the tail and is left out (it may or may
//! not have reached it). `xmin` is the caller's: choosing it by the
//! Kolmogorov–Smirnov distance would need the distance to the Kaplan–Meier
//! curve, which is not implemented; taking the xmin of [`fit`](crate::fit)
//! on the values seen whole is the simple choice.
//!
//! ```
//! use saltation_powerlaw::censored::fit_censored;
//! // values seen whole, and two censored at 40 and 90
//! let seen = [1.0, 1.3, 1.8, 2.5, 4.0, 7.0, 12.0, 30.0];
//! let with = fit_censored(&seen, &[40.0, 90.0], 1.0).unwrap();
//! let without = fit_censored(&seen, &[], 1.0).unwrap();
//! assert_eq!((with.completed, with.censored), (8, 2));
//! assert!(with.alpha < without.alpha); // the censored tail is heavier
//! ```

use crate::FitError;

/// A continuous power law fitted above a given `xmin` to values seen whole
/// and right-censored ones ([`fit_censored`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CensoredFit {
    /// The lower end of the tail, as given.
    pub xmin: f64,
    /// The density exponent α of `p(x) ∝ x^−α`.
    pub alpha: f64,
    /// Its standard error, `(α − 1)/√completed`.
    pub sigma: f64,
    /// Values seen whole in the tail (≥ xmin).
    pub completed: usize,
    /// Censored values in the tail (≥ xmin).
    pub censored: usize,
    /// The log-likelihood at α.
    pub loglik: f64,
}

/// The maximum-likelihood power law above `xmin` of `completed` values and
/// right-censored `censored` ones (see the [module](self) documentation).
/// A value that is not finite or not positive, an `xmin` that is not, no
/// value seen whole at or above `xmin`, or a tail with no spread above it
/// (every value equal to `xmin`) is an error.
///
/// ```
/// use saltation_powerlaw::censored::fit_censored;
/// use saltation_powerlaw::FitError;
/// assert!(matches!(fit_censored(&[2.0, f64::NAN], &[], 1.0), Err(FitError::NonFinite { .. })));
/// assert!(matches!(fit_censored(&[0.5], &[9.0], 1.0), Err(FitError::TailTooSmall { .. })));
/// ```
pub fn fit_censored(
    completed: &[f64],
    censored: &[f64],
    xmin: f64,
) -> Result<CensoredFit, FitError> {
    if !(xmin.is_finite() && xmin > 0.0) {
        return Err(FitError::InvalidOption(format!(
            "xmin = {xmin} must be finite and positive"
        )));
    }
    for (index, &value) in completed.iter().chain(censored).enumerate() {
        if !value.is_finite() {
            return Err(FitError::NonFinite { index, value });
        }
        if value <= 0.0 {
            return Err(FitError::NonPositive {
                index,
                value,
                law: "continuous",
                bound: "> 0",
            });
        }
    }
    let tail = |v: &[f64]| -> (usize, f64) {
        v.iter()
            .filter(|&&x| x >= xmin)
            .fold((0, 0.0), |(n, s), &x| (n + 1, s + (x / xmin).ln()))
    };
    let (d, seen_logs) = tail(completed);
    let (c, censored_logs) = tail(censored);
    if d == 0 {
        return Err(FitError::TailTooSmall {
            ntail: 0,
            min_tail: 1,
        });
    }
    let exposure = seen_logs + censored_logs;
    if exposure <= 0.0 {
        return Err(FitError::AllEqual {
            n: d + c,
            value: xmin,
        });
    }
    let alpha = 1.0 + d as f64 / exposure;
    let loglik =
        d as f64 * ((alpha - 1.0) / xmin).ln() - alpha * seen_logs + (1.0 - alpha) * censored_logs;
    Ok(CensoredFit {
        xmin,
        alpha,
        sigma: (alpha - 1.0) / (d as f64).sqrt(),
        completed: d,
        censored: c,
        loglik,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn without_censoring_it_is_the_fixed_xmin_fit() {
        let sample: Vec<f64> = (0..500)
            .map(|i| (1.0 - (i as f64 + 0.5) / 500.0).powf(-1.0 / 1.5))
            .collect();
        let plain = crate::fit(&sample, &crate::FitOptions::continuous().with_xmin(1.0)).unwrap();
        let c = fit_censored(&sample, &[], 1.0).unwrap();
        assert!((c.alpha - plain.dist.alpha).abs() < 1e-12);
        assert!((c.sigma - plain.sigma).abs() < 1e-12);
        assert!((c.loglik - plain.loglik).abs() < 1e-9 * plain.loglik.abs());
    }

    #[test]
    fn the_exponent_is_recovered_under_censoring_and_dropping_the_censored_steepens_it() {
        // Power-law waits (α = 1.7, xmin = 1), each watched for a random
        // span: those longer than their span are censored at it.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        let (mut seen, mut cut) = (Vec::new(), Vec::new());
        for _ in 0..20_000 {
            let x = (1.0 - rng.random::<f64>()).powf(-1.0 / 0.7);
            let span = 1.0 + 200.0 * rng.random::<f64>();
            if x > span {
                cut.push(span);
            } else {
                seen.push(x);
            }
        }
        let with = fit_censored(&seen, &cut, 1.0).unwrap();
        let without = fit_censored(&seen, &[], 1.0).unwrap();
        assert!(with.censored > 1000, "{with:?}");
        assert!((with.alpha - 1.7).abs() < 3.0 * with.sigma, "{with:?}");
        assert!(without.alpha > 1.7 + 10.0 * without.sigma, "{without:?}");
    }

    #[test]
    fn censored_values_below_xmin_are_left_out() {
        let seen = [2.0, 3.0, 5.0, 8.0];
        let a = fit_censored(&seen, &[1.5], 2.0).unwrap();
        let b = fit_censored(&seen, &[], 2.0).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn a_tail_with_no_spread_is_an_error_not_an_infinite_exponent() {
        assert!(matches!(
            fit_censored(&[1.0, 1.0], &[1.0], 1.0),
            Err(FitError::AllEqual { .. })
        ));
        assert!(matches!(
            fit_censored(&[1.0], &[], 0.0),
            Err(FitError::InvalidOption(_))
        ));
    }
}
